"""Named recipes: one command that makes a shipped checkpoint from nothing.

`python -m switchvla.train recipe=workstation1` reads `configs/recipe/workstation1.yaml` and runs
its stages in order (collect, train, fine-tune, ship, attach), each a project command in a
subprocess. The recipe file is the record of how a checkpoint was made: its model card names it.

Resuming: a finished stage is written to `<work_dir>/recipe-state.json` with a fingerprint of
its command, and skipped on the next run while the command is unchanged. A stage killed half-way
is run again with the same command, and every command resumes itself (collect from its episodes,
training from `last.pt`, the estimator from `estimator_last.pt`), so nothing is redone.

Overrides are dotted keys under `recipe.`, e.g. `recipe.params.state_steps=20
recipe.work_dir=/tmp/w1`; `recipe.dry_run=true` prints the commands without running them.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from switchvla import cli
from switchvla.errors import UserError
from switchvla.io_utils import write_json

RECIPE_DIR = Path(__file__).resolve().parents[2] / "configs" / "recipe"
STATE_FILE = "recipe-state.json"
CARD_FILE = "MODEL_CARD.md"
#: Fields a recipe file must have and those it may have.
REQUIRED = ("name", "work_dir", "dest", "stages")
OPTIONAL = ("description", "scene", "params", "dry_run")
STAGE_FIELDS = ("name", "module", "args", "about")


class RecipeError(UserError, ValueError):
    """A recipe that cannot be read or a stage that failed; the message names which."""


@dataclass(frozen=True)
class Stage:
    name: str
    module: str
    args: tuple[str, ...]
    about: str = ""

    @property
    def command(self) -> list[str]:
        return [sys.executable, "-m", self.module, *self.args]

    @property
    def fingerprint(self) -> str:
        """Changes when the command does: a changed stage runs again."""
        return hashlib.sha256(json.dumps([self.module, *self.args]).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Recipe:
    name: str
    source: Path
    work_dir: Path
    dest: Path
    stages: tuple[Stage, ...]
    description: str = ""
    dry_run: bool = False

    @property
    def command(self) -> str:
        return f"python -m switchvla.train recipe={self.name}"


def available() -> list[str]:
    return sorted(path.stem for path in RECIPE_DIR.glob("*.yaml"))


def recipe_path(name: str) -> Path:
    """A recipe by name (`configs/recipe/<name>.yaml`) or by a path to a YAML file."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    path = RECIPE_DIR / f"{name}.yaml"
    if not path.is_file():
        raise RecipeError(f"recipe={name}: no such recipe; valid: {', '.join(available())}")
    return path


def load_recipe(name: str, overrides: list[str] | tuple[str, ...] = ()) -> Recipe:
    """Read, override and resolve a recipe; every stage argument becomes a string."""
    path = recipe_path(name)
    config = OmegaConf.load(path)
    dotted = []
    for override in overrides:
        key, sep, _ = override.partition("=")
        if not sep or not key.startswith("recipe."):
            raise RecipeError(f"{override!r}: recipe overrides look like recipe.FIELD=VALUE")
        dotted.append(override[len("recipe.") :])
    try:
        config = OmegaConf.merge(config, OmegaConf.from_dotlist(dotted))
        raw = OmegaConf.to_container(config, resolve=True)
    except OmegaConfBaseException as error:
        raise RecipeError(f"{path}: {error}".splitlines()[0]) from None
    unknown = sorted(set(raw) - set(REQUIRED) - set(OPTIONAL))
    missing = [key for key in REQUIRED if key not in raw]
    if unknown or missing:
        raise RecipeError(
            f"{path}: unknown fields {unknown} / missing fields {missing}; "
            f"valid: {', '.join(REQUIRED + OPTIONAL)}"
        )
    stages = []
    for index, entry in enumerate(raw["stages"]):
        if not isinstance(entry, dict) or set(entry) - set(STAGE_FIELDS):
            raise RecipeError(
                f"{path}: stages[{index}] must be a mapping of {', '.join(STAGE_FIELDS)}"
            )
        if not entry.get("name") or not entry.get("module"):
            raise RecipeError(f"{path}: stages[{index}] needs a name and a module")
        stages.append(
            Stage(
                name=str(entry["name"]),
                module=str(entry["module"]),
                args=tuple(str(arg) for arg in entry.get("args") or ()),
                about=str(entry.get("about", "")),
            )
        )
    names = [stage.name for stage in stages]
    if len(set(names)) != len(names):
        raise RecipeError(f"{path}: stage names repeat: {names}")
    return Recipe(
        name=str(raw["name"]),
        source=path,
        work_dir=Path(raw["work_dir"]),
        dest=Path(raw["dest"]),
        stages=tuple(stages),
        description=str(raw.get("description", "")),
        dry_run=bool(raw.get("dry_run", False)),
    )


def read_state(recipe: Recipe) -> dict[str, str]:
    """Stage name -> fingerprint of the finished stages."""
    path = recipe.work_dir / STATE_FILE
    if not path.is_file():
        return {}
    try:
        state = json.loads(path.read_text())
        return {str(k): str(v) for k, v in state["finished"].items()}
    except (ValueError, KeyError, TypeError, AttributeError):
        raise RecipeError(f"{path}: unreadable; remove it to run every stage again") from None


def name_recipe_in_card(recipe: Recipe) -> None:
    """The model card says which recipe made the checkpoint, right under its title."""
    card = recipe.dest / CARD_FILE
    if not card.is_file():
        return
    line = f"Made by the recipe `{recipe.command}` (`configs/recipe/{recipe.source.name}`)."
    text = card.read_text()
    if line in text:
        return
    title, _, rest = text.partition("\n")
    card.write_text(f"{title}\n\n{line}\n{rest}")


def run_recipe(recipe: Recipe, env: dict[str, str] | None = None) -> Path:
    """Run the stages not finished yet; returns the checkpoint folder."""
    finished = {} if recipe.dry_run else read_state(recipe)
    total = len(recipe.stages)
    for index, stage in enumerate(recipe.stages, start=1):
        shown = shlex.join(["python", "-m", stage.module, *stage.args])
        if finished.get(stage.name) == stage.fingerprint:
            print(f"[{index}/{total}] {stage.name}: done", flush=True)
            continue
        print(f"[{index}/{total}] {stage.name}: {stage.about}\n    {shown}", flush=True)
        if recipe.dry_run:
            continue
        result = subprocess.run(stage.command, env={**os.environ, **(env or {})}, check=False)
        if result.returncode != 0:
            raise RecipeError(
                f"recipe {recipe.name}: stage {stage.name} exited {result.returncode}; "
                f"rerun the same command to resume"
            )
        finished[stage.name] = stage.fingerprint
        write_json(recipe.work_dir / STATE_FILE, {"recipe": recipe.name, "finished": finished})
    if not recipe.dry_run:
        name_recipe_in_card(recipe)
        print(f"recipe {recipe.name}: {recipe.dest}", flush=True)
    return recipe.dest


def command(argv: list[str]) -> int:
    """`recipe=NAME [recipe.FIELD=VALUE ...]` -> run it; a `RecipeError` names what failed."""
    names = [arg.partition("=")[2] for arg in argv if arg.startswith("recipe=")]
    overrides = [arg for arg in argv if not arg.startswith("recipe=")]
    if len(names) != 1:
        raise RecipeError(f"give one recipe=NAME; valid: {', '.join(available())}")
    run_recipe(load_recipe(names[0], overrides))
    return 0


#: The command line's `main`: errors are one line, exit 2 (`switchvla.cli`).
main = cli.entry_point(command)
