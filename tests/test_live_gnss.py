"""GNSS: pure NMEA decoding, and the reader thread over a REAL pseudo-terminal pair
(pyserial opens the slave side), including garbage, bad checksums, split lines and an
unplugged-then-replugged receiver."""

from __future__ import annotations

import time

import pytest

from gnss_pty import Receiver, nmea, wait_for
from intoer_app.capture.frame import Frame
from intoer_app.gnss import GnssCamera, GnssReader, LineAssembler, NmeaDecoder, decode_lines
from intoer_app.gnss.reader import GNSS_BACK, GNSS_LOST

GGA = nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")
# a few metres a second apart, as a walker moves (an impossible move is dropped: see
# tests/test_faults_gnss.py)
GGA2 = nmea("GNGGA,123520,4807.045,N,01131.010,E,2,11,0.7,545.4,M,46.9,M,,")
GGA_NOFIX = nmea("GPGGA,123521,,,,,0,00,99.99,,,,,,")
RMC_VALID = nmea("GPRMC,123522,A,4807.050,N,01131.020,E,002.4,084.4,230394,003.1,W")
RMC_VOID = nmea("GPRMC,123523,V,,,,,,,230394,,")
GSV = nmea("GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00")
BAD_CS = GGA[:-2] + ("00" if GGA[-2:] != "00" else "11")


def test_decode_gga_rmc_quality_sats_hdop():
    states, c = decode_lines([(0.0, GGA), (1.0, GSV), (2.0, GGA2), (3.0, RMC_VALID)])
    fix0, fix2, fix3 = states[0][1], states[2][1], states[3][1]
    assert fix0.lat == pytest.approx(48 + 7.038 / 60) and fix0.lon == pytest.approx(11 + 31 / 60)
    assert (fix0.quality, fix0.satellites, fix0.hdop) == (1, 8, 0.9)
    # GSV does not change the fix; it only ages by the time passed
    assert states[1][1].lat == fix0.lat and states[1][1].age_s == pytest.approx(1.0)
    assert (fix2.quality, fix2.satellites, fix2.hdop) == (2, 11, 0.7)
    assert fix3.lat == pytest.approx(48 + 7.05 / 60) and fix3.quality == 2  # RMC keeps GGA quality
    assert (c.gga, c.rmc, c.other, c.checksum_errors, c.garbage) == (2, 1, 1, 0, 0)


def test_no_fix_sentences_clear_the_fix():
    states, c = decode_lines([(0, GGA), (1, GGA_NOFIX), (2, RMC_VALID), (3, RMC_VOID)])
    assert [s is None for _, s in states] == [False, True, False, True]
    assert c.no_fix == 2


def test_bad_checksums_partial_lines_and_garbage_are_counted_and_skipped():
    lines = [(0, BAD_CS), (1, GGA[:20]), (2, "\x00\xff$$garbage"), (3, "hello"), (4, GGA)]
    states, c = decode_lines(lines)
    assert all(s is None for _, s in states[:4]) and states[4][1] is not None
    assert c.checksum_errors == 2  # wrong checksum, and a half line without one
    assert c.garbage == 2 and c.lines == 5


def test_age_and_staleness():
    d = NmeaDecoder()
    d.feed(GGA, 10.0)
    assert d.latest(12.5).age_s == pytest.approx(2.5)
    assert d.latest(12.5, max_age_s=2.0) is None


def test_line_assembler_joins_chunks_and_drops_runaway_noise():
    asm = LineAssembler(max_len=100)
    data = (GGA + "\r\n" + RMC_VALID + "\r\n").encode()
    out = []
    for i in range(0, len(data), 7):
        out += asm.feed(data[i:i + 7])
    assert out == [GGA, RMC_VALID]
    assert asm.feed(b"x" * 300) == [] and asm.overflows == 1
    assert asm.feed(b"\n" + GGA.encode() + b"\n") == [GGA]


def test_reader_over_real_pty_with_noise_split_lines_and_replug(tmp_path):
    rx = Receiver(tmp_path / "gps0")
    events = []
    reader = GnssReader(str(rx.link), 9600, on_event=events.append,
                        max_age_s=30.0).start()
    try:
        assert wait_for(lambda: reader.connected)
        rx.write("\x00\xffnoise-before-first-line\r\n" + BAD_CS + "\r\n")
        half = len(GGA) // 2
        rx.write(GGA[:half])  # a sentence split across two writes
        time.sleep(0.1)
        assert reader.latest() is None
        rx.write(GGA[half:] + "\r\n")
        assert wait_for(lambda: reader.latest() is not None)
        fix = reader.latest()
        assert (fix.satellites, fix.hdop) == (8, 0.9) and fix.age_s < 5.0
        c = reader.counters
        assert c.checksum_errors == 1 and c.garbage == 1 and c.gga == 1

        # frames carry the latest fix and its age
        class OneFrame:
            name = "test"

            def open(self): pass

            def read(self):
                import numpy as np
                return Frame(0, 0.0, np.zeros((4, 4, 3), np.uint8))

            def close(self): pass

        time.sleep(0.2)
        frame = GnssCamera(OneFrame(), reader).read()
        assert frame.gnss is not None and frame.gnss.age_s >= 0.2

        rx.unplug()  # cable pulled: no fix, not a crash
        assert wait_for(lambda: not reader.connected)
        assert reader.latest() is None
        time.sleep(0.3)
        rx.plug()
        assert wait_for(lambda: reader.connected, timeout=8.0)
        rx.write(GGA2 + "\r\n")
        assert wait_for(lambda: reader.latest() is not None and reader.latest().quality == 2)
        assert [e.kind for e in events] == [GNSS_LOST, GNSS_BACK]
        assert reader.disconnects == 1 and reader.reconnects == 1
    finally:
        reader.close()
        if rx.link.is_symlink():
            rx.unplug()


def test_reader_starts_without_receiver_and_picks_it_up(tmp_path):
    link = tmp_path / "gps1"
    reader = GnssReader(str(link)).start()
    try:
        time.sleep(0.2)
        assert not reader.connected and reader.latest() is None
        rx = Receiver(link)
        assert wait_for(lambda: reader.connected, timeout=8.0)
        rx.write(GGA + "\r\n")
        assert wait_for(lambda: reader.latest() is not None)
    finally:
        reader.close()
        if link.is_symlink():
            rx.unplug()
