"""usv_common.ros.params: typed configuration dataclasses declared as ROS parameters."""

from dataclasses import dataclass, field

import pytest
import rclpy
from rclpy.parameter import Parameter

from usv_common.ros.params import ConfigError, declare_config


@dataclass
class DemoConfig:
    rate_hz: float = field(default=50.0, metadata={"doc": "control rate, Hz"})
    retries: int = 3
    enabled: bool = True
    device: str = "/dev/ttyACM0"
    gains: list[float] = field(default_factory=lambda: [1.0, 2.0])
    topics: list[str] = field(default_factory=list)

    def __post_init__(self):
        if not self.rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz}")


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def make_node(context, overrides):
    return rclpy.create_node(
        "params_demo",
        context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )


def test_defaults_and_descriptions(context):
    node = make_node(context, {})
    cfg = declare_config(node, DemoConfig)
    assert cfg == DemoConfig()
    assert node.describe_parameter("rate_hz").description == "control rate, Hz"
    node.destroy_node()


def test_overrides_with_integer_for_float(context):
    node = make_node(
        context, {"rate_hz": 20, "gains": [3.0], "topics": ["a", "b"], "device": "udp"}
    )
    cfg = declare_config(node, DemoConfig)
    assert cfg.rate_hz == 20.0 and isinstance(cfg.rate_hz, float)
    assert cfg.gains == [3.0] and cfg.topics == ["a", "b"] and cfg.device == "udp"
    node.destroy_node()


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"rate_hz": -1.0}, "rate_hz must be > 0"),
        ({"rate_hz": "fast"}, "rate_hz"),
        ({"retries": 2.5}, "retries"),
        ({"rate_hz": float("nan")}, "finite"),
    ],
)
def test_bad_values_raise_config_error_naming_the_parameter(context, overrides, message):
    node = make_node(context, overrides)
    with pytest.raises(ConfigError, match=message):
        declare_config(node, DemoConfig)
    node.destroy_node()


def test_prefix(context):
    node = make_node(context, {"demo.retries": 9})
    assert declare_config(node, DemoConfig, prefix="demo.").retries == 9
    node.destroy_node()


@dataclass
class LiveConfig:
    speed: float = field(default=0.5, metadata={"doc": "m/s", "range": (0.0, 2.0), "live": True})
    floor: float = field(default=0.1, metadata={"live": True})
    count: int = field(default=3, metadata={"range": (1, 10)})
    name: str = "a"

    def __post_init__(self):
        if self.floor > self.speed:
            raise ValueError(f"floor ({self.floor}) must not exceed speed ({self.speed})")


def _set(node, name, value):
    (result,) = node.set_parameters([Parameter(name, value=value)])
    return result


def test_every_parameter_is_read_only_without_on_change(context):
    node = make_node(context, {})
    declare_config(node, LiveConfig)
    for name, value in (("speed", 1.0), ("count", 4), ("name", "b")):
        result = _set(node, name, value)
        assert not result.successful and "read-only" in result.reason
    node.destroy_node()


def test_live_fields_change_through_on_change_others_refused_with_reason(context):
    node = make_node(context, {"speed": 1})  # an integer for a float from a params file
    seen = []
    cfg = declare_config(node, LiveConfig, on_change=seen.append)
    assert cfg.speed == 1.0
    assert _set(node, "speed", 1.5).successful
    assert seen[-1] == LiveConfig(speed=1.5)
    assert _set(node, "floor", 0.2).successful
    assert seen[-1] == LiveConfig(speed=1.5, floor=0.2)  # builds on the previous change
    for name, value, reason in [
        ("count", 4, "read-only"),
        ("speed", "fast", "Wrong parameter type"),
        ("speed", 1, "Wrong parameter type"),
        ("speed", 2.5, "out of range"),
        ("speed", 0.1, "floor (0.2) must not exceed speed (0.1)"),
        ("floor", float("inf"), "finite"),
    ]:
        result = _set(node, name, value)
        assert not result.successful and reason in result.reason, (name, value, result.reason)
    assert len(seen) == 2 and node.get_parameter("speed").value == 1.5
    node.destroy_node()


def test_ranges_are_in_the_descriptors_and_checked_at_start(context):
    node = make_node(context, {})
    declare_config(node, LiveConfig, on_change=lambda cfg: None)
    speed = node.describe_parameter("speed")
    assert not speed.dynamic_typing and not speed.read_only
    assert (speed.floating_point_range[0].from_value, speed.floating_point_range[0].to_value) == (
        0.0,
        2.0,
    )
    assert node.describe_parameter("count").integer_range[0].to_value == 10
    assert node.describe_parameter("count").read_only
    node.destroy_node()
    node = make_node(context, {"count": 11})
    with pytest.raises(ConfigError, match="count"):
        declare_config(node, LiveConfig)
    node.destroy_node()
