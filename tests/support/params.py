"""Parameter files of config/ as the tests read them (the files are the one copy of their facts)."""

from __future__ import annotations

import dataclasses

import yaml

from support.nodes import CONFIG


def flatten(params: dict, prefix: str = "") -> dict:
    """Nested YAML parameters -> {'environment.wind_speed': 0.0, ...} (as ROS names them)."""
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def file_params(name: str, node: str) -> dict:
    """The flattened ``ros__parameters`` of ``node`` (or ``/**/node``) in ``config/<name>``."""
    doc = yaml.safe_load((CONFIG / name).read_text())
    (section,) = [v for k, v in doc.items() if k in (node, f"/**/{node}")]
    return flatten(section["ros__parameters"])


def thesis_gains(name: str):
    """usv_control FollowerGains of a thesis set: ``"sim"`` (Table 5.1a) or ``"experiment"``
    (Table 5.1b), read from config/gains_<name>.yaml over the shipped defaults."""
    from usv_control.gains import FollowerGains

    known = {f.name for f in dataclasses.fields(FollowerGains)}
    p = file_params(f"gains_{name}.yaml", "path_follower")
    return FollowerGains(**{k: v for k, v in p.items() if k in known})
