"""topics.ALL (the recorder's default set) names every topic the stack's nodes publish."""

from __future__ import annotations

import ast

from support.nodes import ROOT
from usv_common import topics

PACKAGES = sorted(p for p in ROOT.glob("usv_*/usv_*") if p.is_dir())


def _published_topic_names() -> dict[str, str]:
    """Each ``topics.NAME`` given to a ``create_publisher`` call -> the file that publishes it."""
    found = {}
    for package in PACKAGES:
        for path in package.rglob("*.py"):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for call in ast.walk(tree):
                if not (
                    isinstance(call, ast.Call)
                    and isinstance(call.func, ast.Attribute)
                    and call.func.attr == "create_publisher"
                    and len(call.args) >= 2
                ):
                    continue
                for node in ast.walk(call.args[1]):
                    if (
                        isinstance(node, ast.Attribute)
                        and isinstance(node.value, ast.Name)
                        and node.value.id == "topics"
                    ):
                        found[node.attr] = path.relative_to(ROOT).as_posix()
    return found


def test_the_scan_finds_the_stacks_publishers():
    found = _published_topic_names()
    for name in ("IMU", "ODOMETRY", "CMD_WRENCH", "AVOIDANCE_STILL_OBJECTS", "STOP"):
        assert name in found


def test_every_published_topic_is_recorded_or_named_as_not_recorded():
    kept = set(topics.ALL) | set(topics.NOT_RECORDED)
    missing = {
        name: where
        for name, where in _published_topic_names().items()
        if getattr(topics, name) not in kept
    }
    assert not missing, f"published but neither in topics.ALL nor NOT_RECORDED: {missing}"
