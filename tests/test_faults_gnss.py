"""Issue 11 point 2: checksum-valid but impossible GNSS fixes are dropped and counted,
in the decoder, over a real pty, and in a stored route's track, so the spoken route
length comes only from fixes that passed. Every sentence carries its correct checksum."""

from __future__ import annotations

import random
import time

import numpy as np
import pynmea2
import pytest

from gnss_pty import Receiver, nmea, wait_for
from intoer_app.capture.frame import GnssFix
from intoer_app.gnss import GnssReader, NmeaDecoder
from intoer_app.gnss.plausible import MAX_SPEED_MPS, POSITION_ERROR_M
from intoer_app.nav.policy import CuePolicy, RouteFacts
from intoer_app.route.store import RouteWriter, load_route

GOOD = nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")

IMPOSSIBLE = {
    "lat 99": nmea("GPGGA,123520,9900.000,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
    "lon 199": nmea("GPGGA,123520,4807.038,N,19900.000,E,1,08,0.9,545.4,M,46.9,M,,"),
    "99 minutes": nmea("GPGGA,123520,4899.000,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
    "no N/S": nmea("GPGGA,123520,4807.038,,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
    "no E/W": nmea("GPRMC,123520,A,4807.038,N,01131.000,,000.5,084.4,230394,003.1,W"),
    "hdop -1": nmea("GPGGA,123520,4807.039,N,01131.001,E,1,08,-1,545.4,M,46.9,M,,"),
    "sats -5": nmea("GPGGA,123520,4807.039,N,01131.001,E,1,-5,0.9,545.4,M,46.9,M,,"),
    "(0, 0)": nmea("GPGGA,123520,0000.000,N,00000.000,E,1,08,0.9,545.4,M,46.9,M,,"),
}


@pytest.mark.parametrize("kind", sorted(IMPOSSIBLE))
def test_impossible_values_are_dropped_and_counted(kind):
    line = IMPOSSIBLE[kind]
    pynmea2.parse(line, check=True)  # the checksum is right: only the values are wrong
    d = NmeaDecoder()
    good = d.feed(GOOD, 0.0)
    assert d.feed(line, 1.0) is None
    assert d.latest(1.0).lat == good.lat and d.latest(1.0).lon == good.lon  # kept
    assert d.counters.out_of_range == 1 and d.counters.garbage == 0
    assert d.last_rejection


def walk_sentences(n: int, lat0=48.1173, lon0=11.5167, speed_mps=1.4, seed=0) -> list[str]:
    """A walker's GGA+RMC stream, one epoch a second, as a receiver writes it."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        lat = lat0 + i * speed_mps / 111_320 + rng.normal(0, 2e-6)
        lon = lon0 + rng.normal(0, 2e-6)
        la = f"{int(lat):02d}{(lat % 1) * 60:07.4f}"
        lo = f"{int(lon):03d}{(lon % 1) * 60:07.4f}"
        hh, mm, ss = 12, 35 + i // 60, i % 60
        out.append(nmea(f"GPGGA,{hh}{mm:02d}{ss:02d}.00,{la},N,{lo},E,1,{7 + i % 3:02d},"
                        f"{0.8 + (i % 5) / 10:.1f},545.4,M,46.9,M,,"))
        out.append(nmea(f"GPRMC,{hh}{mm:02d}{ss:02d}.00,A,{la},N,{lo},E,002.7,000.0,141226,,,A"))
    return out


def test_a_line_glued_by_a_lost_newline_never_gives_a_fix():
    stream = walk_sentences(600)
    glued = []  # every cut of a sentence followed by the next one that passes the XOR
    for a, b in zip(stream, stream[1:]):
        for k in range(1, len(a)):
            line = a[:k] + b
            try:
                pynmea2.parse(line, check=True)
            except (pynmea2.ParseError, pynmea2.ChecksumError, ValueError, TypeError, AttributeError):
                continue
            glued.append(line)
    assert len(glued) >= 10, "the stream should hold checksum-passing glued lines"
    for line in glued:
        d = NmeaDecoder()
        assert d.feed(line, 0.0) is None, line
        assert d.latest(0.0) is None and d.counters.glued == 1


def test_impossible_move_dropped_then_a_consistent_run_is_accepted():
    far = nmea("GPGGA,123520,3000.000,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")  # 2,000 km south
    near = nmea("GPGGA,123521,4807.040,N,01131.002,E,1,08,0.9,545.4,M,46.9,M,,")
    d = NmeaDecoder()
    d.feed(GOOD, 0.0)
    assert d.feed(far, 1.0) is None and d.counters.jumps == 1
    assert d.feed(near, 2.0) is not None  # the walk goes on from the last good fix
    # a receiver whose first fix was the wrong one is not locked out for hours: three
    # distinct fixes that agree with each other replace it
    d = NmeaDecoder()
    d.feed(far, 0.0)
    states = [d.feed(nmea(f"GPGGA,12352{i},4807.0{40 + i},N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
                     1.0 + i) for i in range(3)]
    assert [s is None for s in states] == [True, True, False]
    assert d.latest(3.0).lat == pytest.approx(48 + 7.042 / 60)


def test_walking_and_driving_speeds_pass():
    d = NmeaDecoder()
    stream = walk_sentences(300, speed_mps=1.4)
    for i, line in enumerate(stream):
        d.feed(line, i // 2)
    assert d.counters.jumps == 0 and d.counters.out_of_range == 0
    d = NmeaDecoder()
    for i, line in enumerate(walk_sentences(120, speed_mps=40.0, seed=1)):  # 144 km/h
        d.feed(line, i // 2)
    assert d.counters.jumps == 0 and d.fix is not None
    assert MAX_SPEED_MPS * 1 + POSITION_ERROR_M < 2_000_000  # the 2,140 km is refused


def test_reader_over_real_pty_keeps_the_good_fix_and_counts(tmp_path):
    rx = Receiver(tmp_path / "gps0")
    reader = GnssReader(str(rx.link), 9600, max_age_s=30.0).start()
    try:
        assert wait_for(lambda: reader.connected)
        rx.write(GOOD + "\r\n")
        assert wait_for(lambda: reader.latest() is not None)
        good = reader.latest()
        rx.write("".join(line + "\r\n" for line in IMPOSSIBLE.values()))
        assert wait_for(lambda: reader.counters.out_of_range == len(IMPOSSIBLE))
        fix = reader.latest()
        assert (fix.lat, fix.lon, fix.hdop, fix.satellites) == (good.lat, good.lon, 0.9, 8)
    finally:
        reader.close()
        rx.unplug()


def _decode(codes):
    return codes.astype(np.float32) / 255.0


def test_spoken_route_length_ignores_an_impossible_stored_fix(tmp_path):
    """The issue's case: a 221 m walk whose track held one impossible fix said 2,140 km.
    The file is written the way an older app stored it (the fix never checked)."""
    rng = np.random.default_rng(3)
    path = tmp_path / "walk.sqlite"
    w = RouteWriter(path, manifest_sha256="a" * 64, dim=32, name="walk")
    n = 160  # 158 s at 1.4 m/s = 221 m
    for i in range(n):
        fix = GnssFix(48.1173 + i * 1.4 / 111_320, 11.5167, 1, 8, 0.9)
        if i == 80:
            fix = GnssFix(29.0, 11.5167, 1, 8, 0.9)  # one fix 2,100 km away
        if i == 90:
            fix = GnssFix(99.0, 199.0, 1, 8, 0.9)  # values no receiver can give
        w.add_frame(float(i), rng.integers(0, 256, 32, dtype=np.uint8), None, fix)
    w.finish(_decode)
    route = load_route(path)
    assert route.gnss[80] is None and route.gnss[90] is None and route.gnss[79] is not None
    facts = RouteFacts.from_route(route)
    assert facts.length_m == pytest.approx(159 * 1.4, rel=0.02)
    text = CuePolicy(facts).start(0.0)[0].text
    assert "about 220 metres" in text or "about 225 metres" in text, text


def test_fuzzed_sentences_raise_nothing():
    """Random bytes flipped in valid sentences, checksums recomputed: never an exception,
    never a fix outside the physical ranges."""
    rnd = random.Random(5)
    base = walk_sentences(50)
    d = NmeaDecoder()
    alphabet = "0123456789,.-NSEWAV*$ "
    for i in range(5000):
        body = list(rnd.choice(base)[1:-3])
        for _ in range(rnd.randint(1, 4)):
            body[rnd.randrange(len(body))] = rnd.choice(alphabet)
        fix = d.feed(nmea("".join(body)), i * 0.5)
        if fix is not None:
            assert -90 <= fix.lat <= 90 and -180 <= fix.lon <= 180 and (fix.lat, fix.lon) != (0, 0)
            assert fix.hdop is None or fix.hdop > 0
            assert fix.satellites >= 0
