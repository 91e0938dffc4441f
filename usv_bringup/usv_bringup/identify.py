"""System identification from one recorded run: ``scripts/identify.sh RUN_BAG --out DIR``.

Reads ``thrusters/command`` (the forces sent to the thrusters), ``odometry/filtered`` (the
EKF's body velocity: twist in base_link), ``gps/fix`` (RTK positions) and ``imu/data`` (yaw,
yaw rate) from the run's mcap — never ``sim/ground_truth`` — and fits the hull with
usv_control.identification's equation error on the odometry; with ``--output-error`` it then
refines that fit by usv_control.output_error's output error on the GPS and the IMU (without
fixes or IMU in the log: the first stage alone, said on stderr). Writes into DIR:

* ``identified.yaml``  a ROS parameter file: ``vehicle.*`` for path_follower and
  thrust_allocator (mass, inertia, added mass, drag, thruster gains), for
  ``scripts/mission.sh --params-file DIR/identified.yaml`` or ``--params-file`` on the boat;
* ``identification.json``  every fitted value, delay, dead bands, centre of mass, fit quality;
* ``velocity_fit.png``  measured vs predicted u, v, r.

The log should hold the identification manoeuvre (usv_control.manoeuvre, run in simulation by
``scripts/mission.sh --identify``; on the boat see the README). ``--mass`` is the weighed
rigid-body mass (kg), which fixes the scale (see usv_control.identification).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from usv_common import topics
from usv_common.frames import quaternion_to_yaw
from usv_common.geodesy import LocalFrame
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_control.identification import (
    DRAG_NAMES,
    IdentificationData,
    IdentificationError,
    identify,
)
from usv_control.output_error import SensorSeries, refine
from usv_logging.mcap_reader import McapFile, McapFormatError, bag_files

VEHICLE_FIELDS = (
    "mass", "iz", "added_mass_surge", "added_mass_sway", "added_inertia_yaw", *DRAG_NAMES,
)  # fmt: skip


def _messages(bags: list[str], wanted: set[str]):
    """(topic, stamp s, decoded message) of the ``wanted`` topics; a bad message is skipped."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    for bag in bags:
        for path in bag_files(bag):
            factory, decoders = DecoderFactory(), {}
            for m in McapFile(path).messages():
                if m.channel.topic not in wanted or m.schema is None:
                    continue
                dec = decoders.get(m.channel.id)
                if dec is None:
                    s = m.schema
                    dec = decoders[m.channel.id] = factory.decoder_for(
                        m.channel.message_encoding,
                        Schema(id=s.id, name=s.name, encoding=s.encoding, data=s.data),
                    )
                try:
                    msg = dec(m.data)
                except Exception:  # noqa: BLE001 - one bad message: skip it
                    continue
                t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 or m.log_time * 1e-9
                yield m.channel.topic, t, msg


def read_series(bags: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(command times s, forces (K, 4) N, odometry times s, body velocity (M, 3)) of a run."""
    cmd_topic, odom_topic = "/" + topics.THRUSTER_COMMAND, "/" + topics.ODOMETRY
    ct, cf, ot, ov = [], [], [], []
    for topic, t, msg in _messages(bags, {cmd_topic, odom_topic}):
        if topic == cmd_topic and len(msg.force) == 4:
            ct.append(t)
            cf.append([float(f) for f in msg.force])
        elif topic == odom_topic:
            tw = msg.twist.twist
            ot.append(t)
            ov.append((tw.linear.x, tw.linear.y, tw.angular.z))
    if not ct or not ot:
        raise IdentificationError(
            f"{', '.join(bags)}: need {topics.THRUSTER_COMMAND} and {topics.ODOMETRY} "
            f"(found {len(ct)} commands, {len(ot)} odometry messages)"
        )
    c, o = np.argsort(ct, kind="stable"), np.argsort(ot, kind="stable")
    return np.array(ct)[c], np.array(cf)[c], np.array(ot)[o], np.array(ov)[o]


def read_sensors(bags: list[str]) -> SensorSeries | None:
    """The GPS fixes (in a local ENU plane at the first fix: the fit needs no datum) and the
    IMU's yaw and yaw rate; None when the log has too few of either."""
    gps_topic, imu_topic = "/" + topics.GPS_FIX, "/" + topics.IMU
    fixes, imu = [], []
    for topic, t, msg in _messages(bags, {gps_topic, imu_topic}):
        if topic == gps_topic:
            if msg.status.status >= 0 and np.isfinite(msg.latitude + msg.longitude):
                fixes.append((t, msg.latitude, msg.longitude))
        else:
            q = msg.orientation
            yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w)
            if np.isfinite(yaw) and np.isfinite(msg.angular_velocity.z):
                imu.append((t, yaw, msg.angular_velocity.z))
    if len(fixes) < 10 or len(imu) < 10:
        return None
    g = np.array(sorted(fixes))
    i = np.array(sorted(imu))
    x, y = LocalFrame(float(g[0, 1]), float(g[0, 2])).to_map(g[:, 1], g[:, 2])
    return SensorSeries(g[:, 0], np.column_stack([x, y]), i[:, 0], i[:, 1], i[:, 2])


#: Seconds of the log kept before the first and after the last non-zero thruster command.
IDLE_KEPT = (5.0, 10.0)


def manoeuvre_span(
    ct: np.ndarray, cf: np.ndarray, ot: np.ndarray, ov: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The series cut to the manoeuvre: from ``IDLE_KEPT[0]`` s before the first non-zero
    command to ``IDLE_KEPT[1]`` s after the last one (a log that runs on idle after the
    manoeuvre would otherwise feed the fit minutes of drift in the chop, with nothing to fit)."""
    moving = np.flatnonzero(np.any(cf != 0.0, axis=1))
    if len(moving) == 0:
        return ct, cf, ot, ov
    t0, t1 = ct[moving[0]] - IDLE_KEPT[0], ct[moving[-1]] + IDLE_KEPT[1]
    c = (ct >= t0) & (ct <= t1)
    o = (ot >= t0) & (ot <= t1)
    return ct[c], cf[c], ot[o], ov[o]


def parameter_file(fit, source: str) -> str:
    """identified.yaml: vehicle.* for the follower and the allocator."""
    veh = fit.vehicle
    lines = [
        f"# Hull identified by scripts/identify.sh from {source}",
        "# Units: kg, kg m^2, N/(m/s), N/(m/s)^2, N m/(rad/s), N m/(rad/s)^2; gains N/N.",
        f"# Also fitted (not used by the nodes): delay {fit.delay:.3f} s, dead bands "
        f"{[round(d, 3) for d in fit.dead_band]} of the PWM swing, centre of mass "
        f"({fit.com_offset[0]:+.3f}, {fit.com_offset[1]:+.3f}) m.",
    ]
    body = [f"      {n}: {float(getattr(veh, n)):.6g}" for n in VEHICLE_FIELDS]
    body.append(f"      thruster_gains: [{', '.join(f'{g:.4f}' for g in veh.thruster_gains)}]")
    for node in ("path_follower", "thrust_allocator"):
        lines += [f"/**/{node}:", "  ros__parameters:", "    vehicle:", *body]
    return "\n".join(lines) + "\n"


def plot(data: IdentificationData, fit, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = data.t - data.t[0]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, meas, k, label in zip(
        axes, (data.u, data.v, data.r), range(3), ("u (m/s)", "v (m/s)", "r (rad/s)"), strict=True
    ):
        ax.plot(t, meas, color="0.3", lw=0.8, label="measured (odometry)")
        ax.plot(t, fit.predicted[:, k], color="tab:red", lw=0.8, label="predicted (fit)")
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
        ax.text(0.01, 0.85, f"NRMSE {fit.prediction_nrmse[k]:.2f}", transform=ax.transAxes)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("identification: measured vs predicted body velocity (restart every 10 s)")
    axes[-1].set_xlabel("time (s)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="identify.sh", description="Fit the hull's masses, drag and thruster gains to a log."
    )
    parser.add_argument("bags", nargs="+", help="the run's .mcap file(s) or bag directory")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument(
        "--mass", type=float, help="weighed rigid-body mass, kg (default: usv_common.vehicle's)"
    )
    parser.add_argument(
        "--output-error",
        action="store_true",
        help="refine the fit on gps/fix and imu/data (output error; ~1 min CPU)",
    )
    parser.add_argument("--no-plot", action="store_true")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        ct, cf, ot, ov = manoeuvre_span(*read_series(args.bags))
        data = IdentificationData.from_series(ct, cf, ot, ov)
        fit = identify(data, mass=args.mass)
        sensors = read_sensors(args.bags) if args.output_error else None
        if args.output_error and sensors is None:
            print("identify: no GPS fixes or IMU in the log: equation error only", file=sys.stderr)
        elif sensors is not None:
            fit = refine(data, fit, sensors, DEFAULT_VEHICLE)
    except (IdentificationError, McapFormatError, OSError, ValueError) as exc:
        print(f"identify: error: {exc}", file=sys.stderr)
        return 1
    out.mkdir(parents=True, exist_ok=True)
    (out / "identified.yaml").write_text(parameter_file(fit, ", ".join(args.bags)))
    report = fit.to_dict() | {"duration_s": float(data.t[-1] - data.t[0]), "bags": args.bags}
    (out / "identification.json").write_text(json.dumps(report, indent=2) + "\n")
    if not args.no_plot:
        plot(data, fit, out / "velocity_fit.png")
    print(json.dumps({"vehicle": report["vehicle"], "thruster_gains": report["thruster_gains"]}))
    print(f"identify: wrote {out / 'identified.yaml'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
