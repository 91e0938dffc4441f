"""The wire protocol between teensy_bridge (on the NUC) and the Teensy 4.0 that drives the ESCs.

MAVLink 2 (common dialect) over USB serial; usv_drivers/README.md is the firmware's reference.

* Bridge -> Teensy, ``RC_CHANNELS_OVERRIDE`` (#70), addressed to the Teensy's system/component:
  ``chan1_raw..chan4_raw`` = pulse width (us, 1100-1900) of thrusters T1..T4 in
  usv_common.vehicle order; ``chan5_raw..chan8_raw`` = UINT16_MAX and ``chan9..18`` = 0 (MAVLink's
  "ignore this channel"). Sent on every new command and at least every 1/FRAME_RATE_HZ s.
* Bridge -> Teensy, ``HEARTBEAT`` at 1 Hz: type ONBOARD_CONTROLLER, autopilot INVALID,
  base_mode SAFETY_ARMED when the bridge is armed (0 otherwise).
* Teensy -> bridge, ``HEARTBEAT`` at 1 Hz: type SERVO, autopilot INVALID, system_status ACTIVE
  while it drives commanded pulses, STANDBY while neutral by fail-safe.
* Teensy -> bridge, ``SERVO_OUTPUT_RAW`` (#36) at FEEDBACK_RATE_HZ: ``servo1..4_raw`` = the pulses
  it is putting out now, port 0, ``time_usec`` = its uptime.
* Teensy fail-safe: neutral (1500 us) on all channels at boot and whenever no valid override has
  arrived for TEENSY_FAILSAFE_S; a frame with a channel 1-4 outside [1100, 1900] us is invalid
  (ignored whole).

Pure module: no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence

from usv_drivers.mavlink_codec import mavlink
from usv_drivers.pwm import PULSE_MAX_US, PULSE_MIN_US

BRIDGE_SYSTEM_ID = 1
BRIDGE_COMPONENT_ID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191
TEENSY_SYSTEM_ID = 1
TEENSY_COMPONENT_ID = mavlink.MAV_COMP_ID_USER1  # 25: a custom actuator controller

THRUSTER_CHANNELS = 4
FRAME_RATE_HZ = 50.0  # minimum override rate from the bridge
HEARTBEAT_PERIOD_S = 1.0  # both directions
FEEDBACK_RATE_HZ = 10.0  # SERVO_OUTPUT_RAW from the Teensy
TEENSY_FAILSAFE_S = 0.2  # Teensy: neutral after this long without a valid override

_IGNORE_LOW = 65535  # chan1..8 "ignore" (UINT16_MAX)
_IGNORE_HIGH = 0  # chan9..18 "ignore"


def override_message(
    pulses: Sequence[int],
    target_system: int = TEENSY_SYSTEM_ID,
    target_component: int = TEENSY_COMPONENT_ID,
) -> mavlink.MAVLink_rc_channels_override_message:
    """The override frame of four thruster pulses (us)."""
    if len(pulses) != THRUSTER_CHANNELS:
        raise ValueError(f"expected {THRUSTER_CHANNELS} pulses, got {len(pulses)}")
    ch = [int(p) for p in pulses] + [_IGNORE_LOW] * 4
    return mavlink.MAVLink_rc_channels_override_message(
        target_system, target_component, *ch, *([_IGNORE_HIGH] * 10)
    )


def pulses_of_override(msg) -> tuple[int, ...] | None:
    """The thruster pulses of an override frame, or None if a channel is out of range."""
    pulses = tuple(int(getattr(msg, f"chan{i + 1}_raw")) for i in range(THRUSTER_CHANNELS))
    if all(PULSE_MIN_US <= p <= PULSE_MAX_US for p in pulses):
        return pulses
    return None


def _heartbeat(mav_type: int, active: bool) -> mavlink.MAVLink_heartbeat_message:
    """A MAVLink 2 (version 3) heartbeat: SAFETY_ARMED and ACTIVE while ``active``."""
    return mavlink.MAVLink_heartbeat_message(
        mav_type,
        mavlink.MAV_AUTOPILOT_INVALID,
        mavlink.MAV_MODE_FLAG_SAFETY_ARMED if active else 0,
        0,
        mavlink.MAV_STATE_ACTIVE if active else mavlink.MAV_STATE_STANDBY,
        3,
    )


def bridge_heartbeat(armed: bool) -> mavlink.MAVLink_heartbeat_message:
    """The bridge's 1 Hz heartbeat; SAFETY_ARMED in base_mode while it commands thrust."""
    return _heartbeat(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, armed)


def teensy_heartbeat(driving: bool) -> mavlink.MAVLink_heartbeat_message:
    """The Teensy's 1 Hz heartbeat; ACTIVE while it drives commanded pulses."""
    return _heartbeat(mavlink.MAV_TYPE_SERVO, driving)


def feedback_message(
    time_usec: int, pulses: Sequence[int]
) -> mavlink.MAVLink_servo_output_raw_message:
    """The Teensy's report of the pulses (us) it is putting out."""
    ch = [int(p) for p in pulses] + [0] * (8 - len(pulses))
    return mavlink.MAVLink_servo_output_raw_message(int(time_usec) & 0xFFFFFFFF, 0, *ch)


def pulses_of_feedback(msg) -> tuple[int, ...]:
    """The thruster pulses of a SERVO_OUTPUT_RAW report."""
    return tuple(int(getattr(msg, f"servo{i + 1}_raw")) for i in range(THRUSTER_CHANNELS))
