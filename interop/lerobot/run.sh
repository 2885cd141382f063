#!/usr/bin/env bash
# `make interop`: the project and LeRobot 0.6.1 (in its own Python 3.12 environment) read,
# train on and edit each other's datasets. `run.sh fixtures` (`make interop-fixtures`) instead
# rewrites the LeRobot-made test fixtures. Builds .venv-lerobot on first use.
set -euo pipefail
cd "$(dirname "$0")/../.."
PROJECT_PY=${PROJECT_PY:-.venv/bin/python}
LEROBOT_VENV=${LEROBOT_VENV:-.venv-lerobot}
WORK=${WORK:-outputs/interop}
started=$(date +%s)

find_python312() {
  for candidate in "${PYTHON312:-}" python3.12 "$(pyenv root 2>/dev/null)"/versions/3.12*/bin/python; do
    if [ -n "$candidate" ] && "$candidate" -c 'import sys; assert sys.version_info[:2] == (3, 12)' 2>/dev/null; then
      echo "$candidate"; return 0
    fi
  done
  echo "error: LeRobot 0.6.1 needs Python 3.12; none found (set PYTHON312=/path/to/python3.12)" >&2
  return 1
}

if [ ! -f "$LEROBOT_VENV/.installed" ]; then
  python312=$(find_python312)
  echo "[interop] building $LEROBOT_VENV with $python312 (LeRobot 0.6.1 and its own torch)"
  "$python312" -m venv "$LEROBOT_VENV"
  "$LEROBOT_VENV/bin/python" -m pip install --quiet --upgrade pip
  "$LEROBOT_VENV/bin/python" -m pip install --quiet "lerobot[training]==0.6.1"
  touch "$LEROBOT_VENV/.installed"
fi
"$LEROBOT_VENV/bin/python" -c 'import lerobot; print("[interop] lerobot", lerobot.__version__)'

if [ "${1:-}" = fixtures ]; then
  "$PROJECT_PY" interop/lerobot/project_dataset.py "$WORK/fixture-project"
  "$LEROBOT_VENV/bin/python" interop/lerobot/make_fixtures.py \
    --project-dataset "$WORK/fixture-project" 2>&1 | grep -v -i 'torchcodec\|libav'
  exit 0
fi

rm -rf "$WORK" && mkdir -p "$WORK"
echo "[interop] collecting a fresh project dataset"
"$PROJECT_PY" -m switchvla.collect --scene workstation1 --episodes-per-task 1 \
  --out "$WORK/collected" --workers 2
if ! "$LEROBOT_VENV/bin/python" interop/lerobot/lerobot_side.py "$WORK/collected" "$WORK" \
    > "$WORK/lerobot_side.log" 2>&1; then
  tail -n 40 "$WORK/lerobot_side.log" >&2
  echo "error: the LeRobot side failed (whole log: $WORK/lerobot_side.log)" >&2
  exit 1
fi
grep '^\[lerobot\]' "$WORK/lerobot_side.log"
"$PROJECT_PY" interop/lerobot/project_side.py "$WORK/collected" "$WORK"
echo "[interop] passed in $(( $(date +%s) - started )) s"
