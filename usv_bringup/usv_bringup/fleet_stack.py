"""The node graph of a fleet in one simulated world: every boat's stack under its namespace.

``fleet_nodes`` builds on ``stack.stack_nodes`` (one place for a boat's nodes): one recorder
(every boat's topics), one simulator holding every hull (``boats``, ``boat_homes``), and per
boat ``/boatK/ekf``, ``/boatK/thrust_allocator``, ``/boatK/teensy_bridge`` (its own Teensy
stand-in's pty) and ``/boatK/path_follower``; instead of one planner per boat, one
``fleet_coordinator`` plans once and gives each boat its share (``usv_planner.fleet``).

A parameter file keys its values by node name (``ekf:``), which rcl matches against the fully
qualified name (``/ekf``): a namespaced node (``/boat1/ekf``) would not get them. Each boat's
node therefore gets one generated file with the same values under ``/**``
(``namespaced_params_file``). Pure Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import pathlib

import yaml

from usv_bringup.stack import NodeSpec, ProgramSpec, StackOptions, stack_nodes, teensy_standin
from usv_common import topics

#: The nodes each boat runs for itself (the rest of ``stack_nodes`` is the world's).
BOAT_NODES = ("ekf", "thrust_allocator", "teensy_bridge", "path_follower")
COORDINATOR = "fleet_coordinator"


def boat_names(count: int) -> list[str]:
    """Namespaces of a fleet of ``count`` boats: boat1, boat2, ..."""
    return [f"boat{k + 1}" for k in range(count)]


def boat_topics(boats: list[str]) -> list[str]:
    """Every boat's stack topics (absolute) and the shared /diagnostics, for the recorder."""
    own = [t for t in topics.ALL if not t.startswith("/")]
    return [f"/{b}/{t}" for b in boats for t in own] + [topics.DIAGNOSTICS]


def _merge(into: dict, more: dict) -> dict:
    for key, value in more.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = value
    return into


def namespaced_params_file(files: tuple[str, ...], out: pathlib.Path) -> str:
    """One file with every ``files``' node parameters (later files win) under ``/**``."""
    merged: dict = {}
    for f in files:
        doc = yaml.safe_load(pathlib.Path(f).read_text()) or {}
        for entry in doc.values():
            if isinstance(entry, dict):
                _merge(merged, entry.get("ros__parameters", {}) or {})
    out.write_text(yaml.safe_dump({"/**": {"ros__parameters": merged}}, sort_keys=False))
    return str(out)


def label(spec: NodeSpec) -> str:
    """A node's name in logs and generated files: ``boat1.ekf``, or ``simulator``."""
    ns = spec.remaps.get("__ns", "").strip("/")
    return f"{ns}.{spec.name}" if ns else spec.name


def boat_device(run_dir: pathlib.Path, boat: str) -> str:
    return str(run_dir / f"teensy_{boat}.pty")


def fleet_programs(boats: list[str], run_dir: pathlib.Path) -> list[ProgramSpec]:
    """One Teensy stand-in per boat, each on its own pty, recording what it received."""
    programs = []
    for b in boats:
        opts = StackOptions(teensy_device=boat_device(run_dir, b))
        spec = teensy_standin(opts, record=str(run_dir / f"teensy_received_{b}.jsonl"))
        programs.append(dataclasses.replace(spec, name=f"teensy_standin_{b}"))
    return programs


def fleet_nodes(
    options: StackOptions, homes: list[tuple[float, float]], run_dir: pathlib.Path
) -> list[NodeSpec]:
    """The fleet's nodes in start order; ``homes`` (m, map) one per boat."""
    boats = boat_names(len(homes))
    logs = run_dir / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    base = {n.name: n for n in stack_nodes(options)}
    flat = [float(v) for h in homes for v in h]
    recorder = base["mcap_recorder"]
    nodes = [
        dataclasses.replace(recorder, params={**recorder.params, "topics": boat_topics(boats)})
    ]
    sim = base["simulator"]
    nodes.append(
        dataclasses.replace(sim, params={**sim.params, "boats": boats, "boat_homes": flat})
    )
    for b in boats:
        device = boat_device(run_dir, b)
        for name in BOAT_NODES:
            spec = base[name]
            params = dict(spec.params)
            if name == "teensy_bridge":
                params["device"] = device
            label = f"{b}.{name}"
            files = (namespaced_params_file(spec.params_files, logs / f"{label}.files.yaml"),)
            nodes.append(
                NodeSpec(
                    spec.package,
                    spec.executable,
                    name,
                    files,
                    params,
                    {**spec.remaps, "__ns": f"/{b}"},
                )
            )
    planner = base["coverage_planner"]
    nodes.append(
        NodeSpec(
            "usv_bringup",
            COORDINATOR,
            COORDINATOR,
            (),
            {
                **{k: v for k, v in planner.params.items() if k == "use_sim_time"},
                "mission_file": options.mission_file,
                "boats": boats,
                "boat_homes": flat,
            },
        )
    )
    return nodes
