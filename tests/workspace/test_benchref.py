"""One machine reference for every bench: scripts/benchref.py, used by each scripts/bench_*.py."""

from __future__ import annotations

import ast
import importlib.util

import pytest

from support.nodes import ROOT

SCRIPTS = ROOT / "scripts"
BENCHES = sorted(SCRIPTS.glob("bench_*.py"))


def _benchref():
    spec = importlib.util.spec_from_file_location("benchref", SCRIPTS / "benchref.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reference_is_a_rounded_positive_time():
    ref = _benchref().ref_loop_s(repeats=2, steps=1000)
    assert isinstance(ref, float) and ref >= 0.0
    assert ref == round(ref, 3)


@pytest.mark.parametrize("repeats, steps", [(0, 10), (3, 0), (-1, -1)])
def test_reference_refuses_an_empty_loop(repeats, steps):
    with pytest.raises(ValueError, match=">= 1"):
        _benchref().ref_loop_s(repeats=repeats, steps=steps)


@pytest.mark.parametrize("bench", BENCHES, ids=lambda p: p.name)
def test_every_bench_prints_the_shared_reference(bench):
    tree = ast.parse(bench.read_text(encoding="utf-8"))
    own = [n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)]
    assert "ref_loop_s" not in own, f"{bench.name} times its own reference loop"
    imported = {
        (n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names
    }
    assert ("benchref", "ref_loop_s") in imported, f"{bench.name} does not use scripts/benchref.py"
    assert "ref_loop_s" in bench.read_text(encoding="utf-8").split("import ref_loop_s", 1)[1]
