"""NMEA 0183 GGA and RMC parsing with checksum verification, source-agnostic. Pure: no rclpy.

``parse_sentence(line)`` turns one sentence into a ``Gga`` or ``Rmc`` or raises ``NmeaError``
whose ``kind`` says why (the node counts each kind). ``NmeaStream`` takes raw bytes in any
chunking (serial reads, a log file, a socket) and yields parsed sentences, counting every
line it drops. It never raises on input: a fuzzed byte stream only moves counters.

Conventions: latitude and longitude in degrees (WGS84, north and east positive), time of day in
seconds since 00:00 UTC, speed in m/s, course in radians clockwise from true north (NMEA's own
convention; the map frame's yaw is pi/2 minus it).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass
from datetime import date

from usv_common.gnss import FixQuality

KNOT = 1852.0 / 3600.0  # m/s
MAX_SENTENCE = 82  # NMEA 0183: '$' to <LF> inclusive
MAX_LINE = 256  # longer without a line end: garbage (some receivers exceed 82, none this much)

_ADDRESS = re.compile(r"^[A-Z]{2}[A-Z]{3}$")
_CHECKSUM = re.compile(r"^[0-9A-Fa-f]{2}$")
_NUMBER = re.compile(r"^[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)$")


def _digits(text: str) -> bool:
    return text.isascii() and text.isdigit()


class NmeaError(ValueError):
    """A sentence that cannot be used; ``kind`` is one of KINDS."""

    KINDS = ("no_checksum", "checksum", "malformed", "unsupported")

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class Gga:
    """Global positioning system fix data."""

    talker: str  # "GP", "GN", ...
    time_of_day: float | None  # s since 00:00 UTC
    latitude: float | None  # deg
    longitude: float | None  # deg
    quality: FixQuality
    satellites: int | None
    hdop: float | None
    altitude_msl: float | None  # m above mean sea level (geoid)
    geoid_separation: float | None  # m, ellipsoid above geoid
    correction_age: float | None  # s since the last differential correction

    @property
    def altitude_ellipsoid(self) -> float | None:
        """Height above the WGS84 ellipsoid (m): MSL altitude + geoid separation."""
        if self.altitude_msl is None:
            return None
        return self.altitude_msl + (self.geoid_separation or 0.0)

    @property
    def has_position(self) -> bool:
        return self.latitude is not None and self.longitude is not None


@dataclass(frozen=True)
class Rmc:
    """Recommended minimum specific GNSS data."""

    talker: str
    time_of_day: float | None
    valid: bool  # status A (True) or V (False)
    latitude: float | None
    longitude: float | None
    speed: float | None  # m/s over ground
    course: float | None  # rad, clockwise from true north
    date: date | None
    mode: str | None  # NMEA 2.3 mode indicator (A, D, E, F = RTK float, R = RTK fixed, N, ...)


Sentence = Gga | Rmc


def checksum(body: str) -> int:
    """XOR of the characters between '$' and '*'."""
    value = 0
    for ch in body:
        value ^= ord(ch)
    return value


def _float(field: str, name: str) -> float | None:
    if field == "":
        return None
    if not _NUMBER.match(field):
        raise NmeaError("malformed", f"{name}: not a number: {field!r}")
    return float(field)


def _int(field: str, name: str) -> int | None:
    if field == "":
        return None
    if not _digits(field):
        raise NmeaError("malformed", f"{name}: not an integer: {field!r}")
    return int(field)


def _time(field: str) -> float | None:
    """hhmmss(.sss) -> seconds of day."""
    if field == "":
        return None
    if len(field) < 6 or not _digits(field[:6]):
        raise NmeaError("malformed", f"time: {field!r}")
    h, m = int(field[0:2]), int(field[2:4])
    s = _float(field[4:], "time")
    if h > 23 or m > 59 or s is None or not 0.0 <= s < 61.0:
        raise NmeaError("malformed", f"time out of range: {field!r}")
    return h * 3600.0 + m * 60.0 + s


def _angle(value: str, hemi: str, degree_digits: int, limit: float, name: str) -> float | None:
    """(d)ddmm.mmmm + hemisphere -> signed degrees."""
    if value == "" and hemi == "":
        return None
    positive, negative = ("N", "S") if name == "latitude" else ("E", "W")
    if hemi not in (positive, negative) or len(value) < degree_digits + 2:
        raise NmeaError("malformed", f"{name}: {value!r} {hemi!r}")
    head = value[:degree_digits]
    if not _digits(head):
        raise NmeaError("malformed", f"{name}: {value!r}")
    minutes = _float(value[degree_digits:], name)
    if minutes is None or not 0.0 <= minutes < 60.0:
        raise NmeaError("malformed", f"{name} minutes out of range: {value!r}")
    deg = int(head) + minutes / 60.0
    if deg > limit:
        raise NmeaError("malformed", f"{name} out of range: {value!r}")
    return -deg if hemi == negative else deg


def _date(field: str) -> date | None:
    if field == "":
        return None
    if len(field) != 6 or not _digits(field):
        raise NmeaError("malformed", f"date: {field!r}")
    d, m, y = int(field[0:2]), int(field[2:4]), int(field[4:6])
    try:
        # Two-digit year: 80-99 -> 19xx, else 20xx (GPS week rollover era receivers).
        return date(1900 + y if y >= 80 else 2000 + y, m, d)
    except ValueError:
        raise NmeaError("malformed", f"date out of range: {field!r}") from None


def _parse_gga(talker: str, f: list[str]) -> Gga:
    if len(f) < 14:
        raise NmeaError("malformed", f"GGA: {len(f)} fields, need 14")
    quality_code = _int(f[5], "fix quality")
    if quality_code is None:
        quality_code = 0
    try:
        quality = FixQuality(quality_code)
    except ValueError:
        raise NmeaError("malformed", f"GGA fix quality {quality_code} unknown") from None
    hdop = _float(f[7], "hdop")
    if hdop is not None and hdop < 0.0:
        raise NmeaError("malformed", f"GGA hdop negative: {f[7]!r}")
    if f[9] not in ("", "M") or f[11] not in ("", "M"):
        raise NmeaError("malformed", "GGA altitude units must be M")
    age = _float(f[12], "correction age")
    return Gga(
        talker=talker,
        time_of_day=_time(f[0]),
        latitude=_angle(f[1], f[2], 2, 90.0, "latitude"),
        longitude=_angle(f[3], f[4], 3, 180.0, "longitude"),
        quality=quality,
        satellites=_int(f[6], "satellites"),
        hdop=hdop,
        altitude_msl=_float(f[8], "altitude"),
        geoid_separation=_float(f[10], "geoid separation"),
        correction_age=age,
    )


def _parse_rmc(talker: str, f: list[str]) -> Rmc:
    if len(f) < 11:
        raise NmeaError("malformed", f"RMC: {len(f)} fields, need 11")
    if f[1] not in ("A", "V"):
        raise NmeaError("malformed", f"RMC status {f[1]!r}")
    speed = _float(f[6], "speed")
    course = _float(f[7], "course")
    if speed is not None and speed < 0.0:
        raise NmeaError("malformed", f"RMC speed negative: {f[6]!r}")
    if course is not None and not 0.0 <= course <= 360.0:
        raise NmeaError("malformed", f"RMC course out of range: {f[7]!r}")
    mode = f[11] if len(f) > 11 and f[11] != "" else None
    return Rmc(
        talker=talker,
        time_of_day=_time(f[0]),
        valid=f[1] == "A",
        latitude=_angle(f[2], f[3], 2, 90.0, "latitude"),
        longitude=_angle(f[4], f[5], 3, 180.0, "longitude"),
        speed=None if speed is None else speed * KNOT,
        course=None if course is None else math.radians(course),
        date=_date(f[8]),
        mode=mode,
    )


_PARSERS = {"GGA": _parse_gga, "RMC": _parse_rmc}


def parse_sentence(line: str | bytes) -> Sentence:
    """One NMEA sentence (with or without the line end) -> Gga | Rmc; raises NmeaError."""
    # '$' is reserved: anything before the last one is line noise from a glitch.
    if isinstance(line, bytes):
        start = line.rfind(b"$")
        if start < 0:
            raise NmeaError("malformed", "no '$' start")
        try:
            line = line[start:].decode("ascii")
        except UnicodeDecodeError:
            raise NmeaError("malformed", "non-ASCII bytes") from None
    start = line.rfind("$")
    if start < 0:
        raise NmeaError("malformed", "no '$' start")
    line = line[start:].strip("\r\n ")
    if not line.isascii():
        raise NmeaError("malformed", "non-ASCII characters")
    body, star, given = line[1:].partition("*")
    if not star:
        raise NmeaError("no_checksum", f"no checksum: {line[:40]!r}")
    if not _CHECKSUM.match(given):
        raise NmeaError("malformed", f"bad checksum field {given!r}")
    if int(given, 16) != checksum(body):
        raise NmeaError("checksum", f"checksum {given} != {checksum(body):02X}")
    fields = body.split(",")
    address = fields[0]
    if not _ADDRESS.match(address):
        raise NmeaError("unsupported", f"address {address!r}")
    parser = _PARSERS.get(address[2:])
    if parser is None:
        raise NmeaError("unsupported", f"sentence {address}")
    return parser(address[:2], fields[1:])


class NmeaStream:
    """Reassembles lines from bytes and parses them; ``counts`` tallies every outcome.

    Keys of ``counts``: ``GGA``, ``RMC`` (parsed), the NmeaError kinds, ``overlong`` (a line
    longer than MAX_LINE, discarded up to the next line end).
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._discarding = False
        self.counts: Counter[str] = Counter()
        self.last_error = ""

    def add_bytes(self, data: bytes) -> list[Sentence]:
        """Feed received bytes; returns the sentences completed by them."""
        out: list[Sentence] = []
        self._buffer.extend(data)
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                if len(self._buffer) > MAX_LINE:
                    self._buffer.clear()
                    if not self._discarding:
                        self._count_error("overlong", "line longer than 256 bytes")
                    self._discarding = True
                break
            line = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            if self._discarding:
                self._discarding = False
                continue
            if len(line) > MAX_LINE:
                self._count_error("overlong", "line longer than 256 bytes")
                continue
            sentence = self.add_sentence(line)
            if sentence is not None:
                out.append(sentence)
        return out

    def add_sentence(self, line: str | bytes) -> Sentence | None:
        """Parse one line; None (counted) if it is dropped. Blank lines are ignored."""
        if not line.strip():
            return None
        try:
            sentence = parse_sentence(line)
        except NmeaError as exc:
            self._count_error(exc.kind, str(exc))
            return None
        self.counts["GGA" if isinstance(sentence, Gga) else "RMC"] += 1
        return sentence

    def _count_error(self, kind: str, message: str) -> None:
        self.counts[kind] += 1
        if kind != "unsupported":
            self.last_error = message

    @property
    def dropped(self) -> int:
        """Lines dropped as faulty (unsupported but valid sentences are not faults)."""
        return sum(v for k, v in self.counts.items() if k not in ("GGA", "RMC", "unsupported"))
