"""Checkpoint files that load without unpickling: tensors in safetensors, the rest in JSON.

A `.pt` file is a pickle: `torch.load` of one from someone else can run the code it holds
(`weights_only=True` narrows what may be unpickled, but still unpickles). So the files that
`run`, `eval`, `load_policy` and `attach` read are a safetensors file (raw tensor bytes and a
JSON header) and a JSON file beside it. The old `.pt` checkpoints are read only when the
caller opts in (`allow_pickle=True`, the `allow_legacy_pickle=true` config key), and then
with `torch.load(weights_only=True)`; `python -m switchvla.policies.convert DIR` rewrites them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from switchvla.errors import UserError
from switchvla.io_utils import atomic_path

#: The config key (and the `allow_pickle` argument) that lets the old `.pt` files load.
OPT_IN_KEY = "allow_legacy_pickle"
CONVERT_COMMAND = "python -m switchvla.policies.convert"


class CheckpointError(UserError, ValueError):
    """A checkpoint that cannot be used; the message starts with the file's path."""

    def __init__(self, path: str | Path, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = Path(path)


def write_tensors_and_json(
    weights: Path, config: Path, tensors: dict[str, torch.Tensor], payload: dict[str, Any]
) -> None:
    """Each file via a temp file and a rename; the weights first, as the JSON names the
    checkpoint's step and is what a reader opens first."""
    # safetensors refuses tensors that share memory; a copy each keeps every name.
    plain = {k: v.detach().cpu().contiguous().clone() for k, v in tensors.items()}
    with atomic_path(weights) as tmp:
        save_file(plain, str(tmp), metadata={"format": "pt", "config": config.name})
    with atomic_path(config) as tmp:
        tmp.write_text(json.dumps(payload, indent=2, sort_keys=True) + "\n")


def read_tensors_and_json(weights: Path, config: Path) -> tuple[dict[str, torch.Tensor], dict]:
    """The tensors and the JSON dict of a pair; a `CheckpointError` names the bad file."""
    for file in (config, weights):
        if not file.is_file():
            raise CheckpointError(file, "missing (its checkpoint needs both files)")
    try:
        payload = json.loads(config.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CheckpointError(config, f"unreadable or corrupt ({error})") from None
    if not isinstance(payload, dict):
        raise CheckpointError(config, f"holds a {type(payload).__name__}, not a JSON object")
    try:
        tensors = load_file(str(weights), device="cpu")
    except (SafetensorError, OSError, ValueError) as error:
        raise CheckpointError(
            weights, f"unreadable or corrupt ({type(error).__name__}: {error})"
        ) from None
    return tensors, payload


def read_legacy(file: Path, *, allow_pickle: bool) -> Any:
    """An old `.pt` checkpoint's dict, only when the caller opted in; even then unpickled
    with `weights_only=True`, which refuses anything but tensors and plain containers."""
    if not file.is_file():
        raise CheckpointError(file, "no such file")
    if not allow_pickle:
        raise CheckpointError(
            file,
            "a pickle file (the old checkpoint format): loading it could run code it holds, "
            f"so it is not read. Convert its folder ({CONVERT_COMMAND} {file.parent}), or, for "
            f"a file you trust, opt in with {OPT_IN_KEY}=true (allow_pickle=True in Python)",
        )
    try:
        return torch.load(file, map_location="cpu", weights_only=True)
    except Exception as error:  # truncated zip, wrong file type, unpickling refused
        raise CheckpointError(
            file, f"unreadable or corrupt ({type(error).__name__}: {error})"
        ) from None


def opted_in(overrides: list[str] | tuple[str, ...]) -> bool:
    """Whether config overrides set `allow_legacy_pickle` true (the last one wins)."""
    allowed = False
    for item in overrides:
        key, _, value = item.partition("=")
        if key.lstrip("+~") == OPT_IN_KEY:
            allowed = value.strip().lower() in ("true", "1", "yes")
    return allowed
