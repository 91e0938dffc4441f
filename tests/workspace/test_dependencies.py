"""Packages tell the truth: every module a package imports (at the top or inside a function) is
declared in its package.xml, and the algorithm packages depend on none of each other.

The map from Python module to rosdep key is the one of rosdep's own python.yaml where it has the
module; the project's packages are keys of their own.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET

import pytest

from support.nodes import ROOT

PACKAGES = sorted(p.parent.name for p in ROOT.glob("usv_*/package.xml"))
ALGORITHMS = [
    "usv_planner",
    "usv_control",
    "usv_estimation",
    "usv_drivers",
    "usv_sim",
    "usv_logging",
]
GROUND = {"usv_common", "usv_msgs"}

#: Python module -> rosdep key (third-party modules and ROS packages whose key differs).
ROSDEP_KEY = {
    "numpy": "python3-numpy",
    "shapely": "python3-shapely",
    "networkx": "python3-networkx",
    "pymap3d": "python3-pymap3d",
    "filterpy": "python3-filterpy-pip",  # rosdep key (installed with pip)
    "pymavlink": "python3-pymavlink-pip",  # rosdep key (installed with pip)
    "serial": "python3-serial",
    "pynmea2": "python3-pynmea2",  # rosdep key (its apt package is python3-nmea2)
    "mcap": "python3-mcap",
    "mcap_ros2": "mcap-ros2-support",  # rosdep key (installed with pip)
    "zstandard": "python3-zstandard",
    "lz4": "python3-lz4",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "scipy": "python3-scipy",
    "launch": "ros2launch",
}

#: Third-party rosdep keys the packages declare that ros/rosdistro's rosdep/base.yaml and
#: python.yaml define (checked against rosdistro 8468e88, 2026-08-22); the rest must be in the
#: project's own rosdep source, rosdep/usv.yaml.
UPSTREAM_KEYS = {
    "python3-numpy",
    "python3-shapely",
    "python3-networkx",
    "python3-pymap3d",
    "python3-filterpy-pip",
    "python3-pymavlink-pip",
    "python3-serial",
    "python3-pynmea2",
    "mcap-ros2-support",
    "python3-yaml",
    "python3-matplotlib",
    "python3-scipy",
    "python3-pytest",
    "python3-selenium",
    "chromedriver",
}


def imported_modules(package: str) -> set[str]:
    """Top-level names of every module imported anywhere in the package's Python sources."""
    names: set[str] = set()
    for path in (ROOT / package).rglob("*.py"):
        if path.name == "setup.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"__future__", package}


def declared(package: str) -> set[str]:
    root = ET.parse(ROOT / package / "package.xml").getroot()
    return {e.text.strip() for e in root if e.tag.endswith("depend") and e.text}


@pytest.mark.parametrize("package", PACKAGES)
def test_every_import_is_declared_in_package_xml(package):
    keys = {ROSDEP_KEY.get(m, m) for m in imported_modules(package)}
    missing = sorted(keys - declared(package))
    assert not missing, f"{package} imports {missing} without declaring them in package.xml"


@pytest.mark.parametrize("package", ALGORITHMS)
def test_algorithm_packages_stand_on_common_and_interfaces_only(package):
    ours = {m for m in imported_modules(package) if m.startswith("usv_")}
    assert ours <= GROUND, f"{package} imports {sorted(ours - GROUND)}"
    assert not {d for d in declared(package) if d.startswith("usv_")} - GROUND


def test_interfaces_hold_interfaces_only():
    assert not list((ROOT / "usv_msgs").rglob("*.py"))
    assert not imported_modules("usv_common") & set(PACKAGES) - {"usv_msgs"}


def test_bringup_declares_every_package_it_starts():
    from usv_bringup.stack import BOAT, SIM, StackOptions, stack_nodes, teensy_standin

    started = {teensy_standin(StackOptions()).package}
    for profile in (SIM, BOAT):
        started |= {spec.package for spec in stack_nodes(StackOptions(profile=profile))}
    assert started <= declared("usv_bringup")


def test_every_third_party_key_resolves_upstream_or_in_the_projects_rosdep_source():
    import yaml

    ours = set(yaml.safe_load((ROOT / "rosdep" / "usv.yaml").read_text()))
    assert not ours & UPSTREAM_KEYS, "a key defined twice"
    keys = {d for p in PACKAGES for d in declared(p)}
    # ROS packages are keys of rosdistro's distribution.yaml, named with underscores
    third_party = {k for k in keys if "_" not in k} - {"rclpy", "ros2launch"}
    assert third_party, "no third-party keys found: the test reads the wrong files"
    unknown = sorted(third_party - UPSTREAM_KEYS - ours)
    assert not unknown, f"rosdep keys neither upstream nor in rosdep/usv.yaml: {unknown}"
