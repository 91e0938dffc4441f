"""The environment's one list of requirements (scripts/requirements.py) and its lock."""

from __future__ import annotations

import importlib.util
import re

from support.nodes import ROOT

SCRIPTS = ROOT / "scripts"


def _requirements_module():
    spec = importlib.util.spec_from_file_location("requirements", SCRIPTS / "requirements.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _name(requirement: str) -> str:
    """PEP 503 normalised project name of a requirement or a pin."""
    bare = re.split(r"[\s<>=!~;\[]", requirement.strip(), maxsplit=1)[0]
    return re.sub(r"[-_.]+", "-", bare).lower()


def test_setup_and_lock_read_the_same_list():
    for script in ("setup.sh", "lock.sh"):
        text = (SCRIPTS / script).read_text(encoding="utf-8")
        assert "scripts/requirements.py" in text, f"{script} reads the requirements itself"
        assert "tomllib" not in text, f"{script} parses pyproject.toml itself"


def test_every_requirement_is_pinned_by_the_lock():
    reqs = _requirements_module().requirements(ROOT / "pyproject.toml")
    assert reqs, "no requirements read"
    pins = {
        _name(line)
        for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines()
        if line.strip() and not line.startswith("#")
    }
    unpinned = [r for r in reqs if _name(r) not in pins]
    assert not unpinned, f"run scripts/lock.sh: not in constraints.txt: {unpinned}"
