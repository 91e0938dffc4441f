#!/usr/bin/env bash
# Re-make constraints.txt, the full lock of the Python environment, from the top-level
# requirements in pyproject.toml [dependency-groups] (ros, runtime, test): install them unpinned
# into a throw-away virtual environment and freeze it. Review the diff, then run
# scripts/setup.sh (its stamp covers constraints.txt, so every checkout re-installs).
# Usage: scripts/lock.sh [OUT]   (default: constraints.txt). Environment: USV_PYTHON as setup.sh.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${1:-constraints.txt}
PY=${USV_PYTHON:-$(command -v python3.11 || command -v python3)}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
"$PY" -m venv "$TMP/venv"
mapfile -t reqs < <("$TMP/venv/bin/python" scripts/requirements.py)
echo "[lock] installing ${#reqs[@]} requirements unpinned" >&2
"$TMP/venv/bin/python" -m pip install --quiet --disable-pip-version-check "${reqs[@]}"
{
  echo "# Full lock of the project's Python environment (pip constraints), made by scripts/lock.sh"
  echo "# from the top-level requirements in pyproject.toml [dependency-groups]. Jazzy line of the ROS wheels."
  "$TMP/venv/bin/python" -m pip freeze --disable-pip-version-check  # pip orders by name
} > "$TMP/constraints.txt"
mv "$TMP/constraints.txt" "$OUT"
echo "[lock] wrote $OUT ($(grep -vc '^#' "$OUT") pins)" >&2
