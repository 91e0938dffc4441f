"""Each node has its own parameter file in config/, and that file holds the node's defaults.

A node started without its params file must behave as shipped: every value written in
``config/<node>.yaml`` equals the default of the dataclass field the node declares it from, and
every key names a field (no typo silently ignored). The thesis gain files are the exception by
design: they are overrides layered over the defaults, and hold only Table 5.1's gains.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from support.nodes import CONFIG
from support.params import file_params
from usv_bringup.stack import BOAT, GAIN_SETS, PARAMS_FILE, SIM, StackOptions, stack_nodes


def _configs() -> dict[str, list[tuple[str, type]]]:
    """Node name -> (parameter prefix, dataclass) of every config the node declares."""
    from usv_control.allocator_node import AllocatorConfig
    from usv_control.avoidance import AvoidanceConfig
    from usv_control.follower_node import FollowerNodeConfig
    from usv_drivers.pixhawk_imu_node import ImuConfig as PixhawkConfig
    from usv_drivers.rtk_gps_node import GpsConfig as RtkConfig
    from usv_drivers.teensy_bridge_node import BridgeConfig, CurveConfig
    from usv_estimation.ekf_core import EkfConfig
    from usv_estimation.ekf_node import EkfNodeConfig
    from usv_logging.mcap_recorder_node import RecorderConfig
    from usv_logging.mcap_replay_node import ReplayConfig
    from usv_planner.planner_node import PlannerConfig
    from usv_sim.lidar import LidarConfig
    from usv_sim.sensors import GpsConfig, ImuConfig
    from usv_sim.simulator_node import LakeEnvironment, SimulatorConfig

    return {
        "ekf": [("", EkfNodeConfig), ("", EkfConfig)],
        "path_follower": [("", FollowerNodeConfig), ("avoidance.", AvoidanceConfig)],
        "thrust_allocator": [("", AllocatorConfig)],
        "coverage_planner": [("", PlannerConfig)],
        "simulator": [
            ("", SimulatorConfig),
            ("environment.", LakeEnvironment),
            ("imu.", ImuConfig),
            ("gps.", GpsConfig),
            ("lidar.", LidarConfig),
        ],
        "teensy_bridge": [("", BridgeConfig)]
        + [(f"thruster_{i}.", CurveConfig) for i in range(1, 5)],
        "pixhawk_imu": [("", PixhawkConfig)],
        "rtk_gps": [("", RtkConfig)],
        "mcap_recorder": [("", RecorderConfig)],
        "mcap_replay": [("", ReplayConfig)],
    }


def defaults(configs: list[tuple[str, type]]) -> dict:
    out = {}
    for prefix, cls in configs:
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            if f.default is not dataclasses.MISSING:
                value = f.default
            elif f.default_factory is not dataclasses.MISSING:
                value = f.default_factory()
            else:
                continue
            out[prefix + f.name] = list(value) if isinstance(value, tuple) else value
    return out


def same(a, b) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def test_every_node_has_a_file():
    assert set(PARAMS_FILE) == set(_configs())
    for name in PARAMS_FILE.values():
        assert (CONFIG / name).is_file(), name


@pytest.mark.parametrize("node", sorted(_configs()))
def test_each_node_file_holds_exactly_its_defaults(node):
    written = file_params(PARAMS_FILE[node], node)
    expected = defaults(_configs()[node])
    unknown = set(written) - set(expected)
    assert not unknown, f"config/{node}.yaml: no such parameter {sorted(unknown)}"
    differ = {k: (v, expected[k]) for k, v in written.items() if not same(v, expected[k])}
    assert not differ, f"config/{node}.yaml differs from the defaults (file, code): {differ}"


@pytest.mark.parametrize("profile", [SIM, BOAT])
def test_every_stack_node_starts_with_its_own_file(profile):
    for spec in stack_nodes(StackOptions(profile=profile)):
        assert spec.params_files, f"{spec.name} has no parameter file"
        assert spec.params_files[0].endswith(f"/config/{PARAMS_FILE[spec.name]}")


@pytest.mark.parametrize("gains", sorted(set(GAIN_SETS) - {"default"}))
def test_thesis_gain_files_only_override_table_5_1(gains):
    table = {"eta", "k_f", "k_p", "k_i", "k_d", "k_p_psi", "k_i_psi", "k_d_psi"}
    (name,) = GAIN_SETS[gains]
    written = file_params(name, "path_follower")
    # The thesis controller: Table 5.1's gains, no drag feedforward, nothing else.
    assert set(written) == table | {"drag_feedforward"}
    assert written["drag_feedforward"] == 0.0
    from usv_control.follower_node import FollowerNodeConfig

    FollowerNodeConfig(**written)  # a valid config over the defaults
