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
