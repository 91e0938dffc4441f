"""NMEA 0183 GGA and RMC through pynmea2, with strict field and range checks. Pure: no rclpy.

``parse_sentence(line)`` turns one sentence into a ``Gga`` or ``Rmc`` or raises ``NmeaError``
whose ``kind`` says why (the node counts each kind). ``NmeaStream`` takes raw bytes in any
chunking (serial reads, a log file, a socket) and yields parsed sentences, counting every
line it drops. It never raises on input: a fuzzed byte stream only moves counters.

pynmea2 does the sentence grammar: framing, the checksum, the talker and sentence type, the
named fields and the conversion of coordinates, time and date. It is lenient where a driver must
not be (an unknown hemisphere reads as 0 degrees, an unparsable field comes back as its text,
``nan`` is a number), so every field used here is checked as well: number syntax, digit counts,
ranges (latitude <= 90 deg, minutes < 60, hour <= 23, ...), hemisphere letters, units, and the
fix quality against :class:`usv_common.gnss.FixQuality`.

Conventions: latitude and longitude in degrees (WGS84, north and east positive), time of day in
seconds since 00:00 UTC, speed in m/s, course in radians clockwise from true north (NMEA's own
convention; the map frame's yaw is pi/2 minus it).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass
from datetime import date, time

import pynmea2

from usv_common.gnss import FixQuality

KNOT = 1852.0 / 3600.0  # m/s
MAX_SENTENCE = 82  # NMEA 0183: '$' to <LF> inclusive
MAX_LINE = 256  # longer without a line end: garbage (some receivers exceed 82, none this much)

_ADDRESS = re.compile(r"^[A-Z]{2}[A-Z]{3}$")
_CHECKSUM = re.compile(r"^[0-9A-Fa-f]{2}$")
_NUMBER = re.compile(r"^[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)$")
_TIME = re.compile(r"^[0-9]{6}(\.[0-9]*)?$")
_DATE = re.compile(r"^[0-9]{6}$")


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
    """XOR of the characters between '$' and '*' (pynmea2's)."""
    return pynmea2.NMEASentence.checksum(body)


# ---------------------------------------------------------------------------- strict fields
def _raw(s: pynmea2.TalkerSentence, name: str) -> str:
    """The text of a named field as received (pynmea2 would convert some, leniently)."""
    i = type(s).name_to_idx[name]
    return s.data[i] if i < len(s.data) else ""


def _float(s: pynmea2.TalkerSentence, name: str) -> float | None:
    text = _raw(s, name)
    if text == "":
        return None
    if not _NUMBER.match(text):
        raise NmeaError("malformed", f"{name}: not a number: {text!r}")
    return float(text)


def _int(s: pynmea2.TalkerSentence, name: str) -> int | None:
    text = _raw(s, name)
    if text == "":
        return None
    if not (text.isascii() and text.isdigit()):
        raise NmeaError("malformed", f"{name}: not an integer: {text!r}")
    return int(text)


def _time_of_day(s: pynmea2.TalkerSentence) -> float | None:
    """hhmmss(.sss) -> seconds of day; a leap second (ss = 60) is kept."""
    text = _raw(s, "timestamp")
    if text == "":
        return None
    if not _TIME.match(text):
        raise NmeaError("malformed", f"time: {text!r}")
    t = s.timestamp  # pynmea2: a datetime.time, or the text when it is no valid time
    if isinstance(t, time):
        return t.hour * 3600.0 + t.minute * 60.0 + t.second + t.microsecond / 1e6
    if text[:6] == "235960":  # a leap second: datetime.time has no 61st second
        return 86_340.0 + float(text[4:])
    raise NmeaError("malformed", f"time out of range: {text!r}")


def _coordinate(s: pynmea2.TalkerSentence, axis: str) -> float | None:
    """(d)ddmm.mmmm + hemisphere -> signed degrees (pynmea2), checked strictly."""
    value, hemi = (s.lat, s.lat_dir) if axis == "latitude" else (s.lon, s.lon_dir)
    if value == "" and hemi == "":
        return None
    digits, limit, hemispheres = (2, 90.0, "NS") if axis == "latitude" else (3, 180.0, "EW")
    whole = value.partition(".")[0]
    if (
        hemi == ""
        or hemi not in hemispheres
        or len(whole) != digits + 2
        or not (whole.isascii() and whole.isdigit())
        or not _NUMBER.match(value)
    ):
        raise NmeaError("malformed", f"{axis}: {value!r} {hemi!r}")
    if int(whole[digits:]) >= 60:
        raise NmeaError("malformed", f"{axis} minutes out of range: {value!r}")
    try:
        degrees = getattr(s, axis)
    except ValueError:  # pynmea2 wants digits after the point
        raise NmeaError("malformed", f"{axis}: {value!r}") from None
    if abs(degrees) > limit:
        raise NmeaError("malformed", f"{axis} out of range: {value!r}")
    return degrees


def _date(s: pynmea2.TalkerSentence) -> date | None:
    text = _raw(s, "datestamp")
    if text == "":
        return None
    if not _DATE.match(text):
        raise NmeaError("malformed", f"date: {text!r}")
    d = s.datestamp  # pynmea2: a datetime.date, or the text when no such day exists
    if not isinstance(d, date):
        raise NmeaError("malformed", f"date out of range: {text!r}")
    return d


def _gga(s: pynmea2.GGA) -> Gga:
    if len(s.data) < 14:
        raise NmeaError("malformed", f"GGA: {len(s.data)} fields, need 14")
    code = _int(s, "gps_qual")
    try:
        quality = FixQuality(code or 0)
    except ValueError:
        raise NmeaError("malformed", f"GGA fix quality {code} unknown") from None
    hdop = _float(s, "horizontal_dil")
    if hdop is not None and hdop < 0.0:
        raise NmeaError("malformed", f"GGA hdop negative: {hdop}")
    if s.altitude_units not in ("", "M") or s.geo_sep_units not in ("", "M"):
        raise NmeaError("malformed", "GGA altitude units must be M")
    return Gga(
        talker=s.talker,
        time_of_day=_time_of_day(s),
        latitude=_coordinate(s, "latitude"),
        longitude=_coordinate(s, "longitude"),
        quality=quality,
        satellites=_int(s, "num_sats"),
        hdop=hdop,
        altitude_msl=_float(s, "altitude"),
        geoid_separation=_float(s, "geo_sep"),
        correction_age=_float(s, "age_gps_data"),
    )


def _rmc(s: pynmea2.RMC) -> Rmc:
    if len(s.data) < 11:
        raise NmeaError("malformed", f"RMC: {len(s.data)} fields, need 11")
    if s.status not in ("A", "V"):
        raise NmeaError("malformed", f"RMC status {s.status!r}")
    speed = _float(s, "spd_over_grnd")
    course = _float(s, "true_course")
    if speed is not None and speed < 0.0:
        raise NmeaError("malformed", f"RMC speed negative: {speed}")
    if course is not None and not 0.0 <= course <= 360.0:
        raise NmeaError("malformed", f"RMC course out of range: {course}")
    return Rmc(
        talker=s.talker,
        time_of_day=_time_of_day(s),
        valid=s.status == "A",
        latitude=_coordinate(s, "latitude"),
        longitude=_coordinate(s, "longitude"),
        speed=None if speed is None else speed * KNOT,
        course=None if course is None else math.radians(course),
        date=_date(s),
        mode=_raw(s, "mode_indicator") or None,
    )


def _framed(line: str | bytes) -> str:
    """The sentence from its last '$' on, ASCII, without the line end, its checksum (pynmea2's)
    verified and its address well-formed; raises NmeaError naming the first fault."""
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
    # Checked before the grammar so that line noise counts as a checksum fault wherever it hit.
    if int(given, 16) != checksum(body):
        raise NmeaError("checksum", f"checksum {given} != {checksum(body):02X}")
    if not _ADDRESS.match(body.partition(",")[0]):
        raise NmeaError("unsupported", f"address {body.partition(',')[0]!r}")
    return line


def parse_sentence(line: str | bytes) -> Sentence:
    """One NMEA sentence (with or without the line end) -> Gga | Rmc; raises NmeaError."""
    line = _framed(line)
    try:
        s = pynmea2.parse(line, check=True)
    except pynmea2.ChecksumError as exc:
        raise NmeaError("checksum", str(exc.args[0][0])) from None
    except pynmea2.SentenceTypeError:
        raise NmeaError("unsupported", f"sentence {line[1:6]}") from None
    except pynmea2.ParseError:
        raise NmeaError("malformed", f"not a sentence: {line[:40]!r}") from None
    except (ValueError, LookupError, TypeError) as exc:  # a proprietary parser's fault
        raise NmeaError("unsupported", f"{line[:8]!r}: {exc}") from None
    if not isinstance(s, (pynmea2.GGA, pynmea2.RMC)):
        raise NmeaError("unsupported", f"sentence {line[1:6]}")
    return _gga(s) if isinstance(s, pynmea2.GGA) else _rmc(s)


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
