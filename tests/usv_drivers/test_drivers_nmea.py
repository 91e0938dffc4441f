"""NMEA 0183 parsing: recorded-style GGA/RMC, checksum and framing faults, fuzzed streams."""

from __future__ import annotations

import math
import random
from datetime import date

import pytest
from drivers_support import (
    GGA_FIXED,
    GGA_FLOAT,
    GGA_NOFIX,
    GGA_SINGLE,
    RMC_VALID,
    RMC_VOID,
    fuzz_line,
    sentence,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_common.gnss import FixQuality
from usv_drivers.nmea import Gga, NmeaError, NmeaStream, Rmc, checksum, parse_sentence


def test_rtk_fixed_gga():
    gga = parse_sentence(GGA_FIXED)
    assert isinstance(gga, Gga)
    assert gga.talker == "GN" and gga.quality == FixQuality.RTK_FIXED
    assert gga.latitude == pytest.approx(37 + 27.54213 / 60)
    assert gga.longitude == pytest.approx(126 + 57.12032 / 60)
    assert gga.time_of_day == pytest.approx(3 * 3600 + 15 * 60 + 12.2)
    assert (gga.satellites, gga.hdop, gga.correction_age) == (24, 0.6, 1.2)
    assert gga.altitude_ellipsoid == pytest.approx(38.21 + 18.40)


def test_float_single_and_no_fix():
    assert parse_sentence(GGA_FLOAT).quality == FixQuality.RTK_FLOAT
    single = parse_sentence(GGA_SINGLE)
    assert single.quality == FixQuality.SINGLE and single.correction_age is None
    nofix = parse_sentence(GGA_NOFIX)
    assert nofix.quality == FixQuality.INVALID and not nofix.has_position
    assert nofix.altitude_ellipsoid is None


def test_southern_western_hemispheres():
    body = "GPGGA,120000,3345.0000,S,07030.0000,W,1,08,1.0,500.0,M,30.0,M,,"
    gga = parse_sentence(sentence(body))
    assert gga.latitude == pytest.approx(-33.75) and gga.longitude == pytest.approx(-70.5)


def test_rmc_valid_and_void():
    rmc = parse_sentence(RMC_VALID)
    assert isinstance(rmc, Rmc) and rmc.valid and rmc.mode == "R"
    assert rmc.speed == pytest.approx(0.97 * 1852 / 3600)
    assert rmc.course == pytest.approx(math.radians(87.5))
    assert rmc.date == date(2026, 12, 12)
    void = parse_sentence(RMC_VOID)
    assert not void.valid and void.latitude is None


@pytest.mark.parametrize(
    "line, kind",
    [
        (GGA_FIXED.strip() + "4\r\n", "malformed"),  # 3-digit checksum
        (GGA_FIXED.replace(",4,24,", ",5,24,"), "checksum"),  # a flipped field
        (GGA_FIXED[:40], "no_checksum"),  # truncated mid-line
        (GGA_FIXED.split("*")[0], "no_checksum"),
        (sentence("GNGSA,A,3,01,02,03,,,,,,,,,,1.2,0.6,1.0"), "unsupported"),
        (sentence("PUBX,00,031512.20"), "unsupported"),
        (sentence("GNGGA,031512.20,3727.54213,N,12657.12032,E,4,24"), "malformed"),  # short
        (
            sentence("GNGGA,031512.20,9127.54213,N,12657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # latitude > 90
        (
            sentence("GNGGA,031512.20,3767.54213,N,12657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # 67 minutes
        (
            sentence("GNGGA,031512.20,3727.54213,X,12657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),
        (
            sentence("GNGGA,031512.20,3727.54213,N,12657.12032,E,9,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # quality 9
        (
            sentence("GNGGA,251512.20,3727.54213,N,12657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # hour 25
        (
            sentence("GNGGA,031512.20,3727.54213,N,12657.12032,E,4,24,nan,38.2,M,18.4,M,,"),
            "malformed",
        ),
        (
            sentence("GNRMC,031512.20,A,3727.54213,N,12657.12032,E,0.97,87.5,321326,,,R"),
            "malformed",
        ),  # day 32
        (
            sentence("GNRMC,031512.20,A,3727.54213,N,12657.12032,E,nan,87.5,121226,,,R"),
            "malformed",
        ),  # pynmea2 would read nan as a speed
        (
            sentence("GNGGA,031512.20,3727.54213,N,2657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # longitude needs three degree digits
        (
            sentence("GNGGA,031512.20,3727,N,12657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # minutes without their decimals
        (
            sentence("GNGGA,031512.20,3727.54213,,12657.12032,E,4,24,0.6,38.2,M,18.4,M,,"),
            "malformed",
        ),  # no hemisphere (pynmea2 would read 0 deg)
        (sentence("GNGGA,,,,,,0,00,,,,,,,").replace("GNGGA", "GN1GA"), "checksum"),
        (sentence("gnGGA,031512.20,,,,,0,00,,,,,,,"), "unsupported"),  # address not upper case
        ("no dollar at all\r\n", "malformed"),
        (b"$GNGGA,\xff\xfe*00\r\n", "malformed"),
    ],
)
def test_faulty_lines_are_rejected_by_kind(line, kind):
    with pytest.raises(NmeaError) as err:
        parse_sentence(line)
    assert err.value.kind == kind


def test_leap_second_is_kept():
    body = "GPRMC,235960.50,A,3727.54213,N,12657.12032,E,0.0,0.0,311226,,,A"
    assert parse_sentence(sentence(body)).time_of_day == pytest.approx(86_400.5)


def test_lower_case_checksum_and_noise_before_the_dollar():
    body = "GNGGA,031512.20,3727.54213,N,12657.12032,E,4,24,0.6,38.21,M,18.40,M,1.2,0101"
    assert parse_sentence(f"${body}*{checksum(body):02x}").quality == FixQuality.RTK_FIXED
    assert parse_sentence(b"\x00\x13garbage" + GGA_FIXED.encode()).quality == FixQuality.RTK_FIXED


def test_stream_reassembles_chunks_and_counts_drops():
    stream = NmeaStream()
    data = (
        GGA_FIXED
        + RMC_VALID
        + GGA_FIXED[:30]
        + "\r\n"
        + "x" * 300
        + "\r\n"
        + GGA_FLOAT
        + sentence("GNGSV,3,1,12,01,40,083,46")
    ).encode()
    out = []
    for i in range(0, len(data), 7):  # serial-sized chunks
        out += stream.add_bytes(data[i : i + 7])
    assert [type(s).__name__ for s in out] == ["Gga", "Rmc", "Gga"]
    assert out[2].quality == FixQuality.RTK_FLOAT
    assert stream.counts["no_checksum"] == 1 and stream.counts["overlong"] == 1
    assert stream.counts["unsupported"] == 1 and stream.dropped == 2


def test_ten_thousand_fuzzed_lines_never_raise_and_are_all_accounted():
    rng = random.Random(7)
    stream = NmeaStream()
    lines = [fuzz_line(rng) for _ in range(10_000)]
    parsed = []
    for line in lines:
        parsed += stream.add_bytes(line + b"\r\n")
    parsed += stream.add_bytes(GGA_FIXED.encode())
    assert parsed[-1] == parse_sentence(GGA_FIXED)  # the stream still works afterwards
    total = sum(stream.counts.values())
    # Every line ends up parsed or counted (random bytes may hold extra line ends).
    assert total >= 10_001 - stream.counts["overlong"]
    assert stream.dropped > 5_000
    for s in parsed:
        if isinstance(s, Gga) and s.has_position:
            assert -90 <= s.latitude <= 90 and -180 <= s.longitude <= 180


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_bytes_never_raise(data):
    stream = NmeaStream()
    stream.add_bytes(data)
    stream.add_bytes(b"\n")


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-89.99, 89.99),
    st.floats(-179.99, 179.99),
    st.sampled_from(list(range(9))),
    st.floats(0.1, 50.0),
)
def test_formatted_fix_round_trips(lat, lon, quality, hdop):
    def dm(value: float, width: int) -> str:
        total = round(abs(value) * 60.0, 5)  # minutes, as the receiver rounds them
        deg = int(total // 60)
        return f"{deg:0{width}d}{total - 60 * deg:08.5f}"

    body = (
        f"GPGGA,101010.00,{dm(lat, 2)},{'N' if lat >= 0 else 'S'},{dm(lon, 3)},"
        f"{'E' if lon >= 0 else 'W'},{quality},10,{hdop:.2f},12.0,M,20.0,M,,"
    )
    gga = parse_sentence(sentence(body))
    assert gga.latitude == pytest.approx(lat, abs=2e-7)
    assert gga.longitude == pytest.approx(lon, abs=2e-7)
    assert gga.quality == FixQuality(quality) and gga.hdop == pytest.approx(round(hdop, 2))
