"""Fix packaging fault 2 of the ROS 2 wheels (ROS_WHEELS.md): exported CMake files name the
wheel builder's Python and numpy include directories. Rewrite them to this interpreter's.
Idempotent: a second run finds nothing to change.
"""

from __future__ import annotations

import pathlib
import sys
import sysconfig

import numpy

BUILDER_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILDER_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main(prefix: str) -> int:
    replacements = {
        BUILDER_NUMPY_INCLUDE: numpy.get_include(),
        BUILDER_PYTHON_INCLUDE: sysconfig.get_paths()["include"],
    }
    changed = 0
    for path in pathlib.Path(prefix, "share").rglob("*.cmake"):
        text = path.read_text()
        new = text
        for old, good in replacements.items():
            new = new.replace(old, good)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"[fix_wheels] rewrote include paths in {changed} CMake files", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else sys.prefix))
