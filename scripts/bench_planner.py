#!/usr/bin/env python3
"""Coverage-planner benchmark on lakes it was not tuned on, scored by the independent yardstick.

    nice scripts/run.sh python scripts/bench_planner.py [--only NAME ...] [--generated N]
        [--workers N] [--seeds SEED:COUNT ... --no-public]

Corpus: the public lakes (``/work/shared/scenarios`` and ``config/missions``, each file once)
plus the generated lakes of ``scripts/make_lakes.py`` for the fixed seeds ``SEEDS`` (64 lakes).
Per lake, one JSON line: the yardstick's (``../shared/yardstick/eval_plan.py``) ``turns``,
``length_m`` and ``swept`` for the planner (``ours``) and for the survey-grid peer
(``../shared/yardstick/survey_grid.py``, ``grid``), both scored with ``--safety`` = the
planner's safety distance (1.0 m: the cleanable area the width can reach while keeping it);
the planner's minimum clearance (yardstick, m; negative = metres inside land, islands or dead
zones) and its CPU seconds (``plan_mission``'s own process time); ``grid_safe``: whether the
grid's own path keeps out of land, islands and dead zones (its ``min_clearance_m`` >= 0: the
yardstick's grid keeps no safety distance and its transits are straight, so a grid that runs
through land is no valid plan to match). The yardstick programs are
called as they are, never copied. Then one ``summary`` line with the totals, the ratio of the
turn totals, the worst lake against the grid (where the grid sweeps >= 0.99), the minimum
swept fraction and clearance, the maximum CPU seconds, and whether each acceptance figure of
issue 13 holds; ``ref_loop_s`` (machine reference) is printed first and in the summary.
``--seeds 9090:10 9191:10 --no-public`` scores other seeds' lakes instead (a check on lakes
nobody has looked at; the acceptance corpus stays ``SEEDS``).

The grid peer's results depend only on the mission file: they are cached under ``--cache``
(default ``~/.cache/usv_bench_planner``) by the file's SHA-1. Plans are written under ``--keep`` if
given (else a temporary directory). Takes about 40 min of CPU: run it with nice, split over
processes with ``--shard K/N`` or ``--workers N`` (lakes planned at once, lines in corpus
order; each lake's CPU seconds are still its own process time) if need be, and
``--summarise OUT...`` prints the summary of the shards' outputs (``ref_loop_s``: the shards' best).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from benchref import ref_loop_s  # noqa: E402
from make_lakes import make_lake  # noqa: E402

from usv_planner.api import PlanningError, plan_mission  # noqa: E402
from usv_planner.cli import plan_geojson  # noqa: E402
from usv_planner.mission import DEFAULT_SAFETY_DISTANCE, MissionError, load_mission  # noqa: E402

YARDSTICK = pathlib.Path(os.environ.get("USV_YARDSTICK", ROOT.parent / "shared" / "yardstick"))
PUBLIC_DIRS = (ROOT.parent / "shared" / "scenarios", ROOT / "config" / "missions")
#: (seed, count) of the generated lakes: fixed, so that every run scores the same corpus.
SEEDS = ((1301, 32), (2718, 32))
SWEPT_MIN = 0.99  # the yardstick's coverage threshold (issue 13)
TURN_RATIO_MAX = 0.90
CPU_MAX_S = 10.0


def _yardstick(program: str, *args: str, timeout: float = 900.0) -> dict:
    out = subprocess.run(
        [sys.executable, str(YARDSTICK / program), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=str(YARDSTICK),
    )
    if out.returncode != 0:
        raise RuntimeError(f"{program}: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _score(mission: pathlib.Path, plan: pathlib.Path) -> dict:
    ev = _yardstick(
        "eval_plan.py", str(mission), str(plan), "--safety", str(DEFAULT_SAFETY_DISTANCE)
    )
    return {
        "turns": ev["turns"],
        "length_m": ev["length_m"],
        "swept": ev["swept_fraction"],
        "min_clearance_m": ev["min_clearance_m"],
    }


def grid_line(mission: pathlib.Path, cache: pathlib.Path) -> dict:
    """The survey-grid peer on one mission, scored by the yardstick (cached by file hash)."""
    key = hashlib.sha1(mission.read_bytes()).hexdigest()
    hit = cache / f"{key}.json"
    if hit.exists():
        return json.loads(hit.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        _yardstick("survey_grid.py", str(mission), "--out", tmp)
        score = _score(mission, pathlib.Path(tmp) / "plan.geojson")
    cache.mkdir(parents=True, exist_ok=True)
    hit.write_text(json.dumps(score))
    return score


def ours_line(mission_path: pathlib.Path, out: pathlib.Path) -> dict:
    mission = load_mission(mission_path)
    t0 = time.process_time()
    plan = plan_mission(mission)
    cpu = time.process_time() - t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "plan.geojson").write_text(json.dumps(plan_geojson(plan)))
    score = _score(mission_path, out / "plan.geojson")
    score["cpu_s"] = round(cpu, 3)
    score["own_turns"] = plan.stats["turns"]
    score["unreachable"] = len(plan.unreachable_targets)
    return score


def lake_line(source: str, path: pathlib.Path, keep: pathlib.Path, cache: str) -> dict:
    """One lake's JSON line: ours and the grid's scores, or the error that stopped it."""
    line: dict = {"lake": path.stem, "source": source}
    try:
        line["ours"] = ours_line(path, keep / path.stem)
        grid = grid_line(path, pathlib.Path(cache))
        line["grid"] = {k: grid[k] for k in ("turns", "min_clearance_m", "swept", "length_m")}
        line["grid_safe"] = grid["min_clearance_m"] >= 0.0
        line["minus_grid_turns"] = line["ours"]["turns"] - line["grid"]["turns"]
    except (MissionError, PlanningError, RuntimeError, subprocess.TimeoutExpired) as exc:
        line["error"] = f"{type(exc).__name__}: {exc}"
    return line


def _emit(line: dict, lines: list[dict]) -> None:
    lines.append(line)
    print(json.dumps(line), flush=True)


class _Done:
    def __init__(self, value) -> None:
        self._value = value

    def done(self) -> bool:
        return True

    def result(self):
        return self._value


class _Inline:
    """``--workers 1``: each lake in this process, as it is submitted."""

    def submit(self, fn, *args) -> _Done:
        return _Done(fn(*args))

    def shutdown(self) -> None:
        pass


def corpus(
    tmp: pathlib.Path,
    generated: int,
    shard: tuple[int, int] = (0, 1),
    only=None,
    seeds=SEEDS,
    public: bool = True,
):
    """(source, path) of every lake: the public files (each content once, if ``public``),
    then generated from ``seeds`` (one at a time, so that lines come as lakes are planned);
    lake number i only if i % shard[1] == shard[0]; a generated lake not named in ``only``
    (if given) is not even drawn."""
    seen = set()
    number = -1
    for d in PUBLIC_DIRS if public else ():
        for p in sorted(d.glob("*.geojson")):
            key = hashlib.sha1(p.read_bytes()).hexdigest()
            if key not in seen:
                seen.add(key)
                number += 1
                if number % shard[1] == shard[0]:
                    yield "public", p
    gen = tmp / "generated"
    gen.mkdir(parents=True, exist_ok=True)
    left = generated
    for seed, count in seeds:
        for index in range(min(count, left)):
            number += 1
            if number % shard[1] != shard[0]:
                continue
            if only and f"lake_{seed}_{index:03d}" not in only:
                continue
            doc, _ = make_lake(seed, index)
            p = gen / f"{doc['usv']['name']}.geojson"
            p.write_text(json.dumps(doc))
            yield f"seed {seed}", p
        left -= min(count, left)


def summarise(lines: list[dict], ref: float) -> dict:
    ok = [ln for ln in lines if "error" not in ln]
    ours = sum(ln["ours"]["turns"] for ln in ok)
    grid = sum(ln["grid"]["turns"] for ln in ok)
    excess = [
        (ln["ours"]["turns"] - ln["grid"]["turns"], ln["lake"])
        for ln in ok
        if (ln["grid"]["swept"] or 0) >= SWEPT_MIN
    ]
    worst = max(excess) if excess else (0, None)
    by_lake = {ln["lake"]: ln["grid"] for ln in ok}
    min_swept = min((ln["ours"]["swept"] or 0 for ln in ok), default=None)
    min_clear = min((ln["ours"]["min_clearance_m"] for ln in ok), default=None)
    max_cpu = max((ln["ours"]["cpu_s"] for ln in ok), default=None)
    ratio = round(ours / grid, 4) if grid else None
    return {
        "summary": "corpus",
        "lakes": len(lines),
        "errors": [ln["lake"] for ln in lines if "error" in ln],
        "turns_ours": ours,
        "turns_grid": grid,
        "turn_ratio": ratio,
        "length_ours_m": round(sum(ln["ours"]["length_m"] for ln in ok), 1),
        "length_grid_m": round(sum(ln["grid"]["length_m"] for ln in ok), 1),
        "worst_vs_grid": {"lake": worst[1], "excess_turns": worst[0]},
        "min_swept": min_swept,
        "min_clearance_m": min_clear,
        "max_cpu_s": max_cpu,
        # the lakes that fail each line; a grid with clearance < 0 sweeps through land, islands
        # or dead zones (its lanes keep no safety distance), which no valid plan can match
        "failing": {
            "over_grid_by_more_than_one": [
                {"lake": lake, "excess": e, "grid_clearance_m": by_lake[lake]["min_clearance_m"]}
                for e, lake in sorted(excess, reverse=True)
                if e > 1
            ],
            "swept_below": [
                {"lake": ln["lake"], "swept": ln["ours"]["swept"]}
                for ln in ok
                if (ln["ours"]["swept"] or 0) < SWEPT_MIN
            ],
            "cpu_over": [
                {"lake": ln["lake"], "cpu_s": ln["ours"]["cpu_s"]}
                for ln in ok
                if ln["ours"]["cpu_s"] >= CPU_MAX_S
            ],
        },
        "holds": {
            "turn_ratio<=0.90": ratio is not None and ratio <= TURN_RATIO_MAX,
            "never_more_than_one_turn_above_grid": worst[0] <= 1,
            "swept>=0.99_everywhere": min_swept is not None and min_swept >= SWEPT_MIN,
            "no_path_inside_forbidden": min_clear is not None and min_clear >= 0.0,
            "cpu<10s_everywhere": max_cpu is not None and max_cpu < CPU_MAX_S,
        },
        "ref_loop_s": ref,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="coverage planner vs the survey grid, yardstick")
    ap.add_argument("--generated", type=int, default=None, help="at most N generated lakes")
    ap.add_argument(
        "--seeds", nargs="*", default=None, help="SEED:COUNT ... instead of the corpus' SEEDS"
    )
    ap.add_argument("--no-public", action="store_true", help="leave out the public lakes")
    ap.add_argument("--only", nargs="*", default=None, help="lake names (file stems) to run")
    cache = pathlib.Path(os.environ.get("XDG_CACHE_HOME", pathlib.Path.home() / ".cache"))
    ap.add_argument("--cache", default=str(cache / "usv_bench_planner"))
    ap.add_argument("--keep", default=None, help="write each plan under DIR/<lake>/")
    ap.add_argument("--shard", default="0/1", help="K/N: every N-th lake from the K-th")
    ap.add_argument(
        "--workers", type=int, default=1, help="lakes planned at once (processes; CPU s per lake)"
    )
    ap.add_argument(
        "--summarise", nargs="*", default=None, help="only print the summary of these outputs"
    )
    a = ap.parse_args(argv)
    if a.summarise is not None:
        lines, refs = [], []
        for name in a.summarise:
            for text in pathlib.Path(name).read_text().splitlines():
                d = json.loads(text)
                if "lake" in d:
                    lines.append(d)
                elif "ref_loop_s" in d and "summary" not in d:
                    refs.append(d["ref_loop_s"])
        print(json.dumps(summarise(lines, min(refs) if refs else None)), flush=True)
        return 0
    k, n = (int(v) for v in a.shard.split("/"))
    ref = ref_loop_s()
    print(json.dumps({"ref_loop_s": ref}), flush=True)
    lines: list[dict] = []
    jobs: list = []
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = pathlib.Path(tmp_s)
        keep = pathlib.Path(a.keep) if a.keep else tmp / "plans"
        pool = _Inline() if a.workers <= 1 else ProcessPoolExecutor(a.workers)
        seeds = (
            SEEDS
            if a.seeds is None
            else tuple(tuple(int(v) for v in sc.split(":")) for sc in a.seeds)
        )
        generated = sum(c for _, c in seeds) if a.generated is None else a.generated
        for source, path in corpus(tmp, generated, (k, n), a.only, seeds, public=not a.no_public):
            if a.only and path.stem not in a.only:
                continue
            jobs.append(pool.submit(lake_line, source, path, keep, a.cache))
            while jobs and (len(jobs) >= a.workers or jobs[0].done()):
                _emit(jobs.pop(0).result(), lines)
        for job in jobs:
            _emit(job.result(), lines)
        pool.shutdown()
    print(json.dumps(summarise(lines, ref)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
