"""The README tells the truth about the workspace: its package graph is the manifests' graph,
its package table lists every package with its executables, and it names no moved paths."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from test_workspace import declared_executables

from support.nodes import ROOT

README = (ROOT / "README.md").read_text()
PACKAGES = sorted(p.parent.name for p in ROOT.glob("usv_*/package.xml"))
GRAPH_MARKER = "<!-- package graph: checked by tests/workspace/test_readme.py -->"


def manifest_edges() -> set[tuple[str, str]]:
    """(package, project package it declares a dependency on) from every package.xml."""
    edges = set()
    for package in PACKAGES:
        root = ET.parse(ROOT / package / "package.xml").getroot()
        for dep in root:
            if dep.tag.endswith("depend") and (dep.text or "").strip() in PACKAGES:
                edges.add((package, dep.text.strip()))
    return edges


def readme_edges() -> set[tuple[str, str]]:
    """Edges of the mermaid flowchart after the marker: ``a & b --> c & d`` lines."""
    assert GRAPH_MARKER in README
    block = README.split(GRAPH_MARKER, 1)[1].split("```mermaid", 1)[1].split("```", 1)[0]
    edges = set()
    for line in block.splitlines():
        if "-->" not in line:
            continue
        left, right = (side.split("&") for side in line.split("-->"))
        edges |= {(a.strip(), b.strip()) for a in left for b in right}
    return edges


def test_package_graph_is_the_manifests_graph():
    assert readme_edges() == manifest_edges()


def test_package_table_lists_every_package_and_its_executables():
    rows = {}
    for line in README.splitlines():
        m = re.match(r"\| `(usv_\w+)` \| (.*?) \|", line)
        if m:
            rows[m.group(1)] = set(re.findall(r"`(\w+)`", m.group(2)))
    assert set(rows) == set(PACKAGES)
    for package in PACKAGES:
        python = (ROOT / package / "setup.py").exists()
        assert rows[package] == (set(declared_executables(package)) if python else set()), package


def test_no_moved_paths_and_the_evaluation_is_named():
    for stale in (
        "usv_msgs/usv_common",
        "usv_sim/launch",
        "usv_drivers/launch",
        "usv_sim.mission_runner",
        "ros2 launch usv_sim",
        "ros2 launch usv_drivers",
    ):
        assert stale not in README, stale
    assert "scripts/evaluate.sh" in README
    assert "ros2 launch usv_bringup" in README
