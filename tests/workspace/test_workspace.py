"""The colcon workspace: the ROS 2 packages, their manifests, and installed executables."""

import ast
import xml.etree.ElementTree as ET

import pytest

from support.nodes import INSTALL, ROOT, executable_path

PACKAGES = sorted(p.parent.name for p in ROOT.glob("usv_*/package.xml"))
PYTHON_PACKAGES = [p for p in PACKAGES if p != "usv_msgs"]


def declared_executables(package: str) -> list[str]:
    """console_scripts names declared in a package's setup.py (parsed, not executed)."""
    tree = ast.parse((ROOT / package / "setup.py").read_text())
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    names += [e.value.split("=")[0].strip() for e in value.elts]
    return names


@pytest.mark.parametrize("package", PACKAGES)
def test_manifest_is_format_3_with_build_type(package):
    root = ET.parse(ROOT / package / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == package
    build_type = root.find("export/build_type").text
    assert build_type == ("ament_cmake" if package == "usv_msgs" else "ament_python")
    depends = {e.text for e in root if e.tag.endswith("depend")}
    if package != "usv_msgs":
        assert package == "usv_common" or "usv_common" in depends
        assert (ROOT / package / "resource" / package).exists()  # ament index marker


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_every_declared_executable_is_installed_where_ros2_run_looks(package):
    assert (
        INSTALL / package / "share" / "ament_index" / "resource_index" / "packages" / package
    ).exists()
    for exe in declared_executables(package):
        path = INSTALL / package / "lib" / package / exe
        assert path.exists(), f"{package}/{exe} not installed at {path}"
        assert path.stat().st_mode & 0o111, f"{path} is not executable"
        assert executable_path(package, exe) == path  # what `ros2 run` resolves


def test_interface_package_is_installed_with_its_definitions():
    share = INSTALL / "usv_msgs" / "share" / "usv_msgs"
    for name in [
        "ThrusterCommand",
        "ThrusterPwm",
        "CoverageCell",
        "PathSegment",
        "CoveragePlan",
        "FollowerStatus",
    ]:
        assert (share / "msg" / f"{name}.msg").exists()
    assert (share / "srv" / "PlanMission.srv").exists()


def test_spec_executables_are_declared():
    """SPEC section 2: the executables each package must offer."""
    spec = {
        "usv_planner": {"coverage_planner"},
        "usv_control": {"path_follower", "thrust_allocator"},
        "usv_estimation": {"ekf"},
        "usv_drivers": {"teensy_bridge", "pixhawk_imu", "rtk_gps", "teensy_standin"},
        "usv_logging": {"mcap_recorder", "mcap_replay", "mcap_recover"},
        "usv_sim": {"simulator"},
    }
    for package, executables in spec.items():
        missing = executables - set(declared_executables(package))
        assert not missing, f"{package} lacks {sorted(missing)}"


@pytest.mark.ros
@pytest.mark.parametrize(
    "package, executable", [("usv_sim", "simulator"), ("usv_control", "path_follower")]
)
def test_malformed_params_file_gives_one_line_error_and_exit_2(
    tmp_path, node_process, package, executable
):
    bad = tmp_path / "bad.yaml"
    bad.write_text("node:\n  ros__parameters:\n    x: [0, 0.5\n")
    proc = node_process(package, executable, params_files=[bad])
    assert proc.proc.wait(20) == 2
    out = proc.output()
    assert "cannot start" in out and "Traceback" not in out
    proc.stop()


def test_bringup_installs_the_top_level_config_and_the_launch_files():
    share = INSTALL / "usv_bringup" / "share" / "usv_bringup"
    for path in (ROOT / "config").rglob("*"):
        if path.is_file():
            assert (share / path.relative_to(ROOT)).exists(), f"{path} not installed"
    assert {p.name for p in (share / "launch").glob("*.launch.py")} == {
        "sim.launch.py",
        "boat.launch.py",
    }


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_python_modules_are_packages_that_colcon_installs(package):
    """find_packages() needs the __init__.py; the symlink install points at the source tree."""
    assert (ROOT / package / package / "__init__.py").exists()
    assert (ROOT / "build" / package / package).resolve() == (ROOT / package / package).resolve()
