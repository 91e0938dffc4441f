"""The machine reference every bench prints beside its figures (``ref_loop_s``).

    from benchref import ref_loop_s      # in a scripts/bench_*.py (scripts/ is on sys.path)

Machines (and one machine from one minute to the next, when it is shared) differ by up to a
factor of three, so a figure compares with another only next to the speed of plain Python on
the same machine in the same run: the best of three timings of
``s = 0; for i in range(10_000_000): s += i``. The best, not the mean: a loaded machine only
ever makes a timing longer. About 1.6 s on a quiet 2-core machine of this project's kind.
"""

from __future__ import annotations

import time

#: Steps of the reference loop.
LOOP_STEPS = 10_000_000


def loop_time_s(steps: int = LOOP_STEPS) -> float:
    """Wall seconds of one ``s += i`` loop of ``steps`` steps."""
    t0 = time.perf_counter()
    s = 0
    for i in range(steps):
        s += i
    return time.perf_counter() - t0


def ref_loop_s(repeats: int = 3, steps: int = LOOP_STEPS) -> float:
    """Machine reference, s: the best of ``repeats`` timings of the loop, rounded to 1 ms."""
    if repeats < 1 or steps < 1:
        raise ValueError(f"repeats and steps must be >= 1, got {repeats}, {steps}")
    return round(min(loop_time_s(steps) for _ in range(repeats)), 3)


if __name__ == "__main__":
    import json

    print(json.dumps({"ref_loop_s": ref_loop_s()}))
