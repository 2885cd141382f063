"""The localization job: both encoders train on start-of-episode frames and report in cm."""

from __future__ import annotations

import math

import pytest

from experiments.localization import LocalizationSettings, main, run


@pytest.mark.parametrize("encoder", ["davit", "spatial_softmax"])
def test_each_encoder_regresses_the_placements(dataset_dir, tmp_path, encoder):
    settings = LocalizationSettings(encoder=encoder, preset="tiny", steps=3, frames_per_episode=4)
    result = run(str(dataset_dir), tmp_path / "cache", settings)
    assert set(result["objects"]) == {"lemon", "plate"}
    assert result["train_samples"] > 0 and result["held_out_samples"] > 0
    for row in result["objects"].values():
        assert math.isfinite(row["rmse_cm"]) and row["mean_placement_rmse_cm"] >= 0.0


def test_bad_arguments_are_refused(dataset_dir, tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(["--dataset", str(dataset_dir), "--steps", "0"])
    assert refused.value.code == 2
    assert "--steps and --frames-per-episode must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=r"^error: .*none"):
        main(["--dataset", str(tmp_path / "none"), "--cache-dir", str(tmp_path / "c")])
