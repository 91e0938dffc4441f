"""Print the project's top-level requirements, one per line, for pip.

They are the ``ros``, ``runtime`` and ``test`` groups of ``pyproject.toml``'s
``[dependency-groups]``. ``scripts/setup.sh`` installs them locked by ``constraints.txt``;
``scripts/lock.sh`` installs them unpinned to re-make that lock. One reader, so that the two
never disagree on what the environment holds.

Usage: ``python scripts/requirements.py [PYPROJECT]`` (Python >= 3.11, for ``tomllib``).
"""

import sys
import tomllib
from pathlib import Path

GROUPS = ("ros", "runtime", "test")


def requirements(pyproject: Path) -> list[str]:
    """The requirement strings of GROUPS, in that order."""
    with pyproject.open("rb") as f:
        groups = tomllib.load(f)["dependency-groups"]
    return [req for name in GROUPS for req in groups[name]]


if __name__ == "__main__":
    path = (
        Path(sys.argv[1])
        if len(sys.argv) > 1
        else Path(__file__).resolve().parents[1] / "pyproject.toml"
    )
    print("\n".join(requirements(path)))
