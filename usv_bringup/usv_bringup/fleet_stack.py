"""The node graph of a fleet in one simulated world: every boat's stack under its namespace.

``fleet_nodes`` builds on ``stack.stack_nodes`` (one place for a boat's nodes): one recorder
(every boat's topics), one simulator holding every hull (``boats``, ``boat_homes``), and per
boat ``/boatK/ekf``, ``/boatK/thrust_allocator``, ``/boatK/teensy_bridge`` (its own Teensy
stand-in's pty) and ``/boatK/path_follower``; instead of one planner per boat, one
``fleet_coordinator`` plans once and gives each boat its share (``usv_planner.fleet``).

A parameter file keys its values by node name (``ekf:``), which rcl matches against the fully
qualified name (``/ekf``): a namespaced node (``/boat1/ekf``) would not get them. Each boat's
node therefore gets one generated file with the same values under ``/**``
(``namespaced_params_file``).

``one_boat_nodes`` is the other layout: one boat's stack per machine (its namespace, boat
number and home from the launch arguments, ``StackOptions``), N machines on one DDS domain, the
coordinator on one of them (``fleet``). Pure Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import pathlib

import yaml

from usv_bringup.stack import (
    SIM,
    NodeSpec,
    ProgramSpec,
    StackOptions,
    parse_home,
    stack_nodes,
    teensy_standin,
)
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
    options: StackOptions,
    homes: list[tuple[float, float]],
    run_dir: pathlib.Path,
    thrusters_fail: dict[str, float] | None = None,
) -> list[NodeSpec]:
    """The fleet's nodes in start order; ``homes`` (m, map) one per boat; ``thrusters_fail``:
    boat -> sim s from which the simulator gives its hull no thrust (a fault injection)."""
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
    world = {"boats": boats, "boat_homes": flat}
    if thrusters_fail:
        world["thrusters_fail_at"] = [float(thrusters_fail.get(b, -1.0)) for b in boats]
    nodes.append(dataclasses.replace(sim, params={**sim.params, **world}))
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
    nodes.append(coordinator(base["coverage_planner"], options, boats, flat))
    return nodes


def coordinator(planner: NodeSpec, options: StackOptions, boats: list[str], homes=()) -> NodeSpec:
    """The fleet_coordinator for ``boats`` (``homes`` flat [x1, y1, ...] m; () = its rule)."""
    return NodeSpec(
        "usv_bringup",
        COORDINATOR,
        COORDINATOR,
        (),
        {
            **{k: v for k, v in planner.params.items() if k == "use_sim_time"},
            "mission_file": options.mission_file,
            "boats": boats,
            "boat_homes": [float(v) for v in homes],
        },
    )


def boat_home(options: StackOptions) -> tuple[float, float]:
    """Where boat ``options.boat`` starts (m, map): ``home``, else the mission file's
    ``usv.home`` entry for it, else the coordinator's rule (``usv_planner.fleet.home_points``:
    boat K's home depends only on the K - 1 before it, so it is the same for any fleet size)."""
    if options.home:
        return parse_home(options.home)
    from usv_common.mission_header import read_header

    k = max(options.boat, 1)
    homes = read_header(options.mission_file).homes
    if k <= len(homes):
        return float(homes[k - 1][0]), float(homes[k - 1][1])
    from usv_planner import fleet
    from usv_planner.api import plan_mission_file

    x, y = fleet.home_points(plan_mission_file(options.mission_file), k)[k - 1]
    return float(x), float(y)


def one_boat_nodes(options: StackOptions, out: pathlib.Path) -> list[NodeSpec]:
    """One boat's stack on its own machine: ``stack_nodes`` under ``options.boat_namespace``.

    Every node (and its parameter files, rewritten under ``/**`` into ``out``) in the namespace,
    so two boats' nodes, topics and services never meet on one DDS domain. Boat K >= 1 has no
    planner: the fleet_coordinator sends it its share on ``/<ns>/coverage/plan``; ``fleet`` N
    adds that coordinator for boat1..boatN here. In simulation the stack is its own world: the
    simulator holds this one hull at ``boat_home`` (topics under the namespace) and publishes
    its clock on ``/<ns>/clock``, which every node of the stack takes as ``/clock`` (a second
    simulator on the domain must not move this stack's time). Without a namespace or a fleet,
    ``stack_nodes`` itself."""
    ns = options.boat_namespace
    base = stack_nodes(options)
    if not ns and not options.fleet:
        return base
    sim = options.profile == SIM
    clock = {topics.CLOCK: f"/{ns}{topics.CLOCK}"} if ns and sim else {}
    out.mkdir(parents=True, exist_ok=True)
    planner = next(n for n in base if n.name == "coverage_planner")
    nodes = []
    for spec in base:
        if options.boat and spec is planner:
            continue  # the coordinator gives this boat its share
        params, files, remaps = dict(spec.params), spec.params_files, dict(spec.remaps)
        if ns:
            remaps.update({"__ns": f"/{ns}", **clock})
            if files:
                files = (namespaced_params_file(files, out / f"{ns}.{spec.name}.params.yaml"),)
            if spec.name == "simulator":
                params.update(boats=[ns], boat_homes=list(boat_home(options)))
        nodes.append(NodeSpec(spec.package, spec.executable, spec.name, files, params, remaps))
    if options.fleet:
        nodes.append(
            dataclasses.replace(
                coordinator(planner, options, boat_names(options.fleet)), remaps=dict(clock)
            )
        )
    return nodes
