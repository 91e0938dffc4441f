"""The ROS 2 launch files start exactly the node graph of usv_bringup.stack, the source the
main command (scripts/mission.sh) uses too.

launch and launch_ros are not on PyPI, so the test runs each launch file against recording
stand-ins of the few launch classes it uses and compares what it would start with
``stack_nodes`` for the same arguments.
"""

import importlib.util
import sys
import types

import pytest

from support.nodes import ROOT
from usv_bringup.stack import BOAT, SIM, StackOptions, stack_nodes


class Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration:
    def __init__(self, name):
        self.name = name


class Context:
    def __init__(self, values):
        self.values = values

    def perform_substitution(self, sub):
        return self.values[sub.name]


@pytest.fixture
def fake_launch(monkeypatch):
    classes = {
        "launch": {"LaunchDescription": type("LaunchDescription", (Recorded,), {})},
        "launch.actions": {
            name: type(name, (Recorded,), {})
            for name in ("DeclareLaunchArgument", "OpaqueFunction", "ExecuteProcess")
        },
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": type("Node", (Recorded,), {})},
    }
    for name, members in classes.items():
        module = types.ModuleType(name)
        module.__dict__.update(members)
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, "usv_bringup.launch_actions", raising=False)
    yield
    sys.modules.pop("usv_bringup.launch_actions", None)


def run_launch_file(path, values):
    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    entities = description.args[0]
    declared = {
        e.args[0]: e.kwargs["default_value"]
        for e in entities
        if type(e).__name__ == "DeclareLaunchArgument"
    }
    (opaque,) = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    actions = opaque.kwargs["function"](Context({**declared, **values}))
    return declared, actions


@pytest.mark.parametrize(
    "path, profile",
    [
        (ROOT / "usv_bringup" / "launch" / "sim.launch.py", SIM),
        (ROOT / "usv_bringup" / "launch" / "boat.launch.py", BOAT),
    ],
)
def test_launch_file_starts_the_stack_of_the_main_command(fake_launch, path, profile):
    values = {
        "mission_file": "/lakes/paper_lake.geojson",
        "gains": "experiment",
        "bag_output": "/tmp/bag",
    }
    if profile == SIM:
        values.update(
            real_time_factor="10.0",
            wind_speed="5.0",
            wind_from_deg="225.0",
            seed="3",
            plant_seed="2",
            gusts="true",
            teensy_device="/tmp/teensy.pty",
        )
    declared, actions = run_launch_file(path, values)
    nodes = [a.kwargs for a in actions if type(a).__name__ == "Node"]
    options = StackOptions(
        profile=profile,
        mission_file=values["mission_file"],
        gains="experiment",
        bag_output="/tmp/bag",
        operator=True,  # the launch files start the operator station by default
        **(
            dict(
                real_time_factor=10.0,
                wind_speed=5.0,
                wind_from_deg=225.0,
                seed=3,
                plant_seed=2,
                gusts=True,
                teensy_device="/tmp/teensy.pty",
            )
            if profile == SIM
            else {"teensy_device": declared["teensy_device"]}
        ),
    )
    expected = stack_nodes(options)
    assert [(n["package"], n["executable"], n["name"]) for n in nodes] == [
        (s.package, s.executable, s.name) for s in expected
    ]
    for node, spec in zip(nodes, expected, strict=True):
        assert node["parameters"] == [*spec.params_files, spec.params]
        assert dict(node["remappings"]) == spec.remaps
    programs = [a for a in actions if type(a).__name__ == "ExecuteProcess"]
    if profile == SIM:
        (standin,) = programs
        assert standin.kwargs["cmd"][0].endswith("lib/usv_drivers/teensy_standin")
        assert standin.kwargs["cmd"][1:] == ["--pty-link", "/tmp/teensy.pty"]
        assert {n["executable"] for n in nodes} >= {"simulator", "ekf", "path_follower"}
    else:
        assert not programs
        assert "simulator" not in {n["executable"] for n in nodes}
        assert {"pixhawk_imu", "rtk_gps", "teensy_bridge"} <= {n["executable"] for n in nodes}
        assert all("use_sim_time" not in n["parameters"][-1] for n in nodes)


def test_stack_parameter_files_exist():
    for profile in (SIM, BOAT):
        for spec in stack_nodes(StackOptions(profile=profile)):
            for f in spec.params_files:
                assert (ROOT / "config" / f.split("/config/")[-1]).exists(), f"{spec.name}: {f}"


def test_stack_options_reject_bad_values():
    with pytest.raises(ValueError, match="gains"):
        StackOptions(gains="fast")
    with pytest.raises(ValueError, match="real-time factor"):
        StackOptions(real_time_factor=0.0)
    with pytest.raises(ValueError, match="profile"):
        StackOptions(profile="boat2")
    with pytest.raises(ValueError, match="plant seed"):
        StackOptions(plant_seed=-2)


def test_stack_passes_the_plant_seed_and_the_gusty_preset_to_the_simulator():
    sim = next(
        s for s in stack_nodes(StackOptions(plant_seed=4, gusts=True)) if s.name == "simulator"
    )
    assert sim.params["plant_seed"] == 4
    # The gusty day is bench_robustness' lake: sim.yaml, then sim_wind.yaml, then sim_gusty.yaml.
    names = [f.rsplit("/", 1)[-1] for f in sim.params_files]
    assert names[-2:] == ["sim_wind.yaml", "sim_gusty.yaml"]
    for f in sim.params_files:
        assert (ROOT / "config" / f.split("/config/")[-1]).exists(), f
    plain = next(s for s in stack_nodes(StackOptions()) if s.name == "simulator")
    assert plain.params["plant_seed"] == -1
    assert not any(f.endswith(("sim_wind.yaml", "sim_gusty.yaml")) for f in plain.params_files)


@pytest.mark.parametrize("value", ["-1", "-7", "abc", "nan", "1.5", ""])
def test_mission_sh_refuses_a_bad_plant_seed_with_one_line_and_exit_2(tmp_path, capsys, value):
    from usv_bringup import mission_runner

    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exc:
        mission_runner.main(["--plant-seed", value, "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--plant-seed" in err and "usage" not in err, err
    assert not out.exists()
    assert mission_runner.plant_seed(None) == -1 and mission_runner.plant_seed("3") == 3


def test_one_set_of_defaults_for_mission_sh_and_both_launch_files(fake_launch):
    from usv_bringup.mission_runner import parse_args
    from usv_bringup.stack import SIM_TEENSY_LINK

    defaults = StackOptions()
    args = parse_args([])
    assert args.rtf == defaults.real_time_factor and args.gains == defaults.gains
    for path in (ROOT / "usv_bringup" / "launch").glob("*.launch.py"):
        declared, _ = run_launch_file(path, {"mission_file": "/lakes/a.geojson"})
        assert float(declared["real_time_factor"]) == defaults.real_time_factor
        assert float(declared["wind_from_deg"]) == defaults.wind_from_deg
        assert declared["teensy_device"] == defaults.teensy_device == ""
    # The Teensy: the stand-in's link in simulation, the bridge's own parameter on the boat.
    by_name = {s.name: s for s in stack_nodes(StackOptions(profile=SIM))}
    assert by_name["teensy_bridge"].params["device"] == SIM_TEENSY_LINK
    by_name = {s.name: s for s in stack_nodes(StackOptions(profile=BOAT))}
    assert "device" not in by_name["teensy_bridge"].params
    by_name = {s.name: s for s in stack_nodes(StackOptions(profile=BOAT, teensy_device="/dev/x"))}
    assert by_name["teensy_bridge"].params["device"] == "/dev/x"


def test_wind_is_the_compass_direction_it_blows_from_everywhere(fake_launch):
    """mission.sh --wind SPEED FROM_DEG, the launch argument wind_from_deg and the simulator's
    environment.wind_from_deg are one convention, passed through unchanged."""
    from usv_bringup.mission_runner import parse_args
    from usv_sim.environment import EnvironmentConfig

    args = parse_args(["--wind", "5", "270"])
    assert args.wind == [5.0, 270.0]
    declared, actions = run_launch_file(
        ROOT / "usv_bringup" / "launch" / "sim.launch.py",
        {"mission_file": "/lakes/a.geojson", "wind_speed": "5.0", "wind_from_deg": "270"},
    )
    (sim,) = [a.kwargs for a in actions if a.kwargs.get("executable") == "simulator"]
    params = sim["parameters"][-1]
    assert params["environment.wind_from_deg"] == 270.0
    env = EnvironmentConfig(wind_speed=5.0, wind_from_deg=params["environment.wind_from_deg"])
    east, north = env.wind_velocity
    assert east == pytest.approx(5.0) and north == pytest.approx(0.0, abs=1e-12)  # toward east
    for from_deg, toward in ((0.0, (0, -1)), (90.0, (-1, 0)), (180.0, (0, 1))):
        v = EnvironmentConfig(wind_speed=1.0, wind_from_deg=from_deg).wind_velocity
        assert v == pytest.approx(toward, abs=1e-12), from_deg


def test_identify_mode_flies_the_manoeuvre_instead_of_the_controller(tmp_path):
    extra = tmp_path / "identified.yaml"
    nodes = stack_nodes(StackOptions(identify=True, params_files=str(extra)))
    names = {n.name for n in nodes}
    assert "manoeuvre" in names and "simulator" in names and "ekf" in names
    assert not names & {"path_follower", "thrust_allocator", "coverage_planner"}
    follower = next(
        n for n in stack_nodes(StackOptions(params_files=str(extra))) if n.name == "path_follower"
    )
    assert follower.params_files[-1] == str(extra)


def test_identify_takes_the_sequence_by_name():
    """``mission.sh --identify`` flies the default sequence, ``--identify long`` the long one:
    the manoeuvre node gets its name, the runner waits for its duration."""
    from usv_bringup.mission_runner import parse_args
    from usv_control.manoeuvre import DEFAULT_SEQUENCE

    assert parse_args(["--identify"]).identify == DEFAULT_SEQUENCE
    assert parse_args([]).identify is None
    assert parse_args(["--identify", "long"]).identify == "long"
    with pytest.raises(SystemExit):
        parse_args(["--identify", "nonsense"])
    node = next(
        n
        for n in stack_nodes(StackOptions(identify=True, identify_sequence="long"))
        if n.name == "manoeuvre"
    )
    assert node.params["sequence"] == "long"


def test_the_launch_files_take_namespace_boat_home_and_fleet(fake_launch):
    """One boat of a fleet per machine: boat:=2 starts boat 2's nodes under /boat2 (no planner:
    the coordinator sends its share), its stand-in on its own link (fleet_stack.one_boat_nodes)."""
    pond = str(ROOT / "tests" / "data" / "small_pond.geojson")
    for path in (ROOT / "usv_bringup" / "launch").glob("*.launch.py"):
        declared, actions = run_launch_file(
            path, {"mission_file": pond, "boat": "2", "home": "1,2", "operator": "false"}
        )
        assert {"namespace", "boat", "home", "fleet"} <= set(declared)
        nodes = [a.kwargs for a in actions if type(a).__name__ == "Node"]
        assert nodes and all(n["namespace"] == "/boat2" for n in nodes)
        assert "coverage_planner" not in {n["name"] for n in nodes}
        assert all(src != "__ns" for n in nodes for src, _ in n["remappings"])
        if "sim" in path.name:
            (standin,) = [a for a in actions if type(a).__name__ == "ExecuteProcess"]
            assert standin.kwargs["cmd"][-1].endswith("_boat2")
