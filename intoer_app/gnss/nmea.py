"""NMEA 0183 decoding as pure functions of the received lines (no serial port here).

Only GGA (position, fix quality, satellites, HDOP) and RMC (position, valid flag) are
used. Every line is checksum-verified; bad checksums, missing checksums (a line cut in
half) and unparsable garbage are counted and skipped, never guessed at. A line that
passes its checksum is still refused when it holds a second sentence start (two lines
glued by a lost newline: the 8-bit XOR passes 1 time in 256), when a coordinate field or
hemisphere is malformed, when a value is outside its physical range, or when the move
from the last accepted fix is impossible (``gnss.plausible``); each is counted.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

import pynmea2

from intoer_app.capture.frame import GnssFix
from intoer_app.gnss.plausible import JumpFilter, coordinate_problem, fix_problem


@dataclass
class NmeaCounters:
    """What the decoder saw; logged at exit and shown by diagnostics."""

    lines: int = 0
    gga: int = 0
    rmc: int = 0
    other: int = 0
    checksum_errors: int = 0
    garbage: int = 0
    no_fix: int = 0
    glued: int = 0  # checksum passed, but two sentences in one line
    out_of_range: int = 0  # a field malformed or outside its physical range
    jumps: int = 0  # an impossible move from the last accepted fix


class LineAssembler:
    """Bytes in arbitrary chunks -> complete text lines (a line may span many reads)."""

    def __init__(self, max_len: int = 512) -> None:
        self.max_len = max_len
        self.overflows = 0
        self._buf = b""

    def feed(self, chunk: bytes) -> list[str]:
        self._buf += chunk
        *complete, self._buf = self._buf.split(b"\n")
        if len(self._buf) > self.max_len:  # no newline for too long: noise on the line
            self._buf = b""
            self.overflows += 1
        out = []
        for raw in complete:
            text = raw.decode("ascii", errors="replace").strip()
            if text:
                out.append(text)
        return out

    def reset(self) -> None:
        """Forget a partial line (after the port was reopened)."""
        self._buf = b""


class NmeaDecoder:
    """Folds lines into the current fix. Deterministic: same lines, same fixes.

    ``fix`` is the latest valid fix (age 0) and ``fix_time`` the receive time of the
    sentence that produced it; a GGA with quality 0 or an RMC with status V clears it.
    """

    def __init__(self) -> None:
        self.counters = NmeaCounters()
        self.fix: GnssFix | None = None
        self.fix_time: float | None = None
        self._quality, self._sats, self._hdop = 1, 0, None
        self._jumps = JumpFilter()
        self.last_rejection: str | None = None  # why the latest refused fix was refused

    def feed(self, line: str, t: float) -> GnssFix | None:
        """Decode one line received at ``t``; returns the new fix when it changed."""
        c = self.counters
        c.lines += 1
        try:
            msg = pynmea2.parse(line.strip(), check=True)
        except pynmea2.ChecksumError:
            c.checksum_errors += 1
            return None
        except (pynmea2.ParseError, ValueError, TypeError, AttributeError):
            c.garbage += 1
            return None
        if line.count("$") + line.count("!") > 1:
            c.glued += 1
            return None
        kind = getattr(msg, "sentence_type", "")
        try:
            if kind == "GGA":
                c.gga += 1
                return self._gga(msg, t)
            if kind == "RMC":
                c.rmc += 1
                return self._rmc(msg, t)
        except (ValueError, TypeError, AttributeError):
            c.garbage += 1
            return None
        c.other += 1
        return None

    def _gga(self, msg, t: float) -> GnssFix | None:
        quality = int(msg.gps_qual or 0)
        sats = int(msg.num_sats or 0)
        hdop = float(msg.horizontal_dil) if msg.horizontal_dil else None
        if quality == 0 or not msg.lat:
            self._quality, self._sats, self._hdop = quality, sats, hdop
            return self._lose()
        fix = self._checked(msg, quality, sats, hdop)
        if fix is None:
            return None
        self._quality, self._sats, self._hdop = quality, sats, hdop
        return self._set(fix, t)

    def _rmc(self, msg, t: float) -> GnssFix | None:
        if msg.status != "A" or not msg.lat:
            return self._lose()
        fix = self._checked(msg, max(self._quality, 1), self._sats, self._hdop)
        return None if fix is None else self._set(fix, t)

    def _checked(self, msg, quality: int, sats: int, hdop: float | None) -> GnssFix | None:
        """The sentence's fix, or None (counted) when a field cannot be true."""
        problem = coordinate_problem(msg.lat, msg.lat_dir, lon=False) or \
            coordinate_problem(msg.lon, msg.lon_dir, lon=True)
        fix = None
        if problem is None:
            fix = GnssFix(float(msg.latitude), float(msg.longitude), quality, sats, hdop)
            problem = fix_problem(fix)
        if problem is not None:
            self.counters.out_of_range += 1
            self.last_rejection = problem
            return None
        return fix

    def _set(self, fix: GnssFix, t: float) -> GnssFix | None:
        if not self._jumps.accept(fix, t):
            self.counters.jumps += 1
            self.last_rejection = f"impossible move to {fix.lat:.5f},{fix.lon:.5f}"
            return None  # the last accepted fix stays, ageing
        self.fix, self.fix_time = fix, t
        return fix

    def _lose(self) -> None:
        self.counters.no_fix += 1
        self.fix, self.fix_time = None, None
        return None

    def latest(self, now: float, max_age_s: float | None = None) -> GnssFix | None:
        """Latest fix with ``age_s`` filled in; None when there is none or it is too old."""
        if self.fix is None or self.fix_time is None:
            return None
        age = max(0.0, now - self.fix_time)
        if max_age_s is not None and age > max_age_s:
            return None
        return replace(self.fix, age_s=age)


def decode_lines(lines: Iterable[tuple[float, str]]) -> tuple[list[tuple[float, GnssFix | None]], NmeaCounters]:
    """Pure form: ``(t, line)`` pairs -> the fix state after each line, and the counters."""
    decoder = NmeaDecoder()
    states = []
    for t, line in lines:
        decoder.feed(line, t)
        states.append((t, decoder.latest(t)))
    return states, decoder.counters
