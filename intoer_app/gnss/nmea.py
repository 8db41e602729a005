"""NMEA 0183 decoding as pure functions of the received lines (no serial port here).

Only GGA (position, fix quality, satellites, HDOP) and RMC (position, valid flag) are
used. Every line is checksum-verified; bad checksums, missing checksums (a line cut in
half) and unparsable garbage are counted and skipped, never guessed at.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

import pynmea2

from intoer_app.capture.frame import GnssFix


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
        self._quality = quality
        self._sats = int(msg.num_sats or 0)
        self._hdop = float(msg.horizontal_dil) if msg.horizontal_dil else None
        if quality == 0 or not msg.lat:
            return self._lose()
        return self._set(GnssFix(float(msg.latitude), float(msg.longitude), quality,
                                 self._sats, self._hdop), t)

    def _rmc(self, msg, t: float) -> GnssFix | None:
        if msg.status != "A" or not msg.lat:
            return self._lose()
        base = GnssFix(float(msg.latitude), float(msg.longitude), max(self._quality, 1),
                       self._sats, self._hdop)
        return self._set(base, t)

    def _set(self, fix: GnssFix, t: float) -> GnssFix:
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
