"""How far apart the tasks lie in the frozen encoder's sentence space, for held-out phrasings.

    python -m experiments.phrasing_probe [--scene workstation1] [--json]

Each held-out phrasing (`configs/phrasing`, `switchvla.tasks.phrasing`) is assigned the task of
its nearest neighbour by cosine similarity of pooled MiniLM features (the masked token mean the
policies' FiLM and DP condition read), among (a) the tasks' canonical instructions only, what a
policy trained on the canonical instructions has seen, and (b) every training phrasing, what a
policy trained with `policy.paraphrase_probability` sees. A nearest-neighbour rule is not the
policy, but a phrasing whose nearest training sentence belongs to another task has little hope
of being read as its own: (a) says how much the encoder alone carries, (b) what paraphrase
training can add before the policy learns anything beyond the encoder.
"""

from __future__ import annotations

import json

import torch

from switchvla import cli
from switchvla.config import load_config
from switchvla.policies.common.language import InstructionEncoder, pooled_features
from switchvla.policies.switchvla.configuration_switchvla import make_config
from switchvla.tasks.phrasing import Phrasebook


def nearest_task_accuracy(
    queries: list[str], query_tasks: list[int], keys: list[str], key_tasks: list[int]
) -> tuple[float, list[float]]:
    """Overall and per-task share of `queries` whose nearest key (cosine, pooled) is of their
    own task."""
    encoder = InstructionEncoder(make_config("tiny"))
    q = torch.nn.functional.normalize(pooled_features(encoder(queries)), dim=-1)
    k = torch.nn.functional.normalize(pooled_features(encoder(keys)), dim=-1)
    nearest = (q @ k.T).argmax(dim=-1)
    hits = torch.tensor([key_tasks[int(i)] == t for i, t in zip(nearest, query_tasks, strict=True)])
    tasks = torch.tensor(query_tasks)
    per_task = [float(hits[tasks == t].float().mean()) for t in sorted(set(query_tasks))]
    return float(hits.float().mean()), per_task


def probe(scene: str) -> dict:
    config = load_config([f"scene={scene}"])
    book = Phrasebook.from_dict(config.raw["phrasing"])
    tasks = config.tasks
    held, held_tasks, train, train_tasks = [], [], [], []
    for index, task in enumerate(tasks):
        phrases = book.phrasings(task, "held_out")
        held += phrases
        held_tasks += [index] * len(phrases)
        phrases = [task.instruction, *book.phrasings(task, "train")]
        train += phrases
        train_tasks += [index] * len(phrases)
    canonical = [t.instruction for t in tasks]
    by_canonical, canonical_per_task = nearest_task_accuracy(
        held, held_tasks, canonical, list(range(len(tasks)))
    )
    by_training, training_per_task = nearest_task_accuracy(held, held_tasks, train, train_tasks)
    return {
        "scene": scene,
        "held_out_phrasings": len(held),
        "training_phrasings": len(train),
        "nearest_canonical": {
            "all": by_canonical,
            "per_task": dict(zip([t.name for t in tasks], canonical_per_task, strict=True)),
        },
        "nearest_training_phrasing": {
            "all": by_training,
            "per_task": dict(zip([t.name for t in tasks], training_per_task, strict=True)),
        },
    }


@cli.entry_point
def main(argv: list[str]) -> int:
    parser = cli.ArgumentParser(
        prog="python -m experiments.phrasing_probe", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--scene", action="append", help="workstation1 and workstation2 if not given"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    results = [probe(scene) for scene in args.scene or ["workstation1", "workstation2"]]
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    for r in results:
        print(f"{r['scene']}: {r['held_out_phrasings']} held-out phrasings; nearest task right")
        for key in ("nearest_canonical", "nearest_training_phrasing"):
            cells = ", ".join(f"{k} {100 * v:.0f} %" for k, v in r[key]["per_task"].items())
            print(f"  {key}: {100 * r[key]['all']:.1f} % ({cells})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
