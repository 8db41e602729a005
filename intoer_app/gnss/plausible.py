"""Is a GNSS fix physically possible? Pure checks shared by the live decoder and the
route loader, so a fix that could not be true never reaches the route length or a cue.

A checksum only says a line arrived as sent; it does not say the receiver (or a line
glued by a lost newline that happens to pass the 8-bit XOR) told the truth. Two checks:

- ``fix_problem``: each value in its physical range (|lat| <= 90, |lon| <= 180, not
  exactly (0, 0), HDOP in (0, 99.99], satellites 0..99, quality 0..8);
- ``JumpFilter``: the move from the last accepted fix is one a person could make: at
  most ``MAX_SPEED_MPS`` times the elapsed time plus ``POSITION_ERROR_M`` of position
  error. A fix beyond that is dropped; if ``REBASE_AFTER`` distinct fixes in a row agree
  with each other but not with the last accepted one, that one was the outlier (a bad
  first fix) and the new run is accepted, so one wrong fix cannot lock GNSS out.

Bounds (documented in docs/reliability.md): 70 m/s is 252 km/h, faster than any road
vehicle a wearer could be riding in and 30x a brisk walk; 100 m covers the worst
urban-canyon multipath error of consumer receivers. Only impossible moves are dropped:
ordinary jitter is left to the route-length smoothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from intoer_app.capture.frame import GnssFix

MAX_SPEED_MPS = 70.0
POSITION_ERROR_M = 100.0
REBASE_AFTER = 3
EARTH_RADIUS_M = 6371008.8


def fix_problem(fix: GnssFix) -> str | None:
    """Why ``fix`` cannot be a real position, or None when every value is in range."""
    lat, lon = fix.lat, fix.lon
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return "latitude/longitude not finite"
    if not -90.0 <= lat <= 90.0:
        return f"latitude {lat} outside -90..90"
    if not -180.0 <= lon <= 180.0:
        return f"longitude {lon} outside -180..180"
    if lat == 0.0 and lon == 0.0:
        return "position exactly (0, 0) (empty or misread fields)"
    if fix.hdop is not None and not (math.isfinite(fix.hdop) and 0.0 < fix.hdop <= 99.99):
        return f"HDOP {fix.hdop} outside (0, 99.99]"
    if not 0 <= fix.satellites <= 99:
        return f"satellites {fix.satellites} outside 0..99"
    if not 0 <= fix.quality <= 8:
        return f"fix quality {fix.quality} outside 0..8"
    return None


def coordinate_problem(value: str, hemisphere: str, *, lon: bool) -> str | None:
    """Why an NMEA ``ddmm.mmmm``/``dddmm.mmmm`` field and its hemisphere letter are not a
    coordinate: pynmea2 reads an unknown hemisphere as 0.0 and 99 minutes as 1.65
    degrees, so both must be refused before its ``latitude``/``longitude`` are used."""
    name, letters, deg_digits, max_deg = ("longitude", "EW", 3, 180) if lon else ("latitude", "NS", 2, 90)
    if hemisphere not in tuple(letters):
        return f"{name} hemisphere {hemisphere!r} is not {' or '.join(letters)}"
    head, dot, _ = value.partition(".")
    if len(head) != deg_digits + 2 or not head.isdigit() or (dot and not value[len(head) + 1:].isdigit()):
        return f"{name} {value!r} is not {'d' * deg_digits}mm.mmmm"
    degrees, minutes = int(head[:deg_digits]), float(value[deg_digits:])
    if minutes >= 60.0:
        return f"{name} minutes {minutes} not under 60"
    if degrees + minutes / 60.0 > max_deg:
        return f"{name} {degrees} degrees over {max_deg}"
    return None


def distance_m(a: GnssFix, b: GnssFix) -> float:
    """Great-circle (haversine) distance between two fixes."""
    p1, p2 = math.radians(a.lat), math.radians(b.lat)
    h = math.sin((p2 - p1) / 2) ** 2 + \
        math.cos(p1) * math.cos(p2) * math.sin(math.radians(b.lon - a.lon) / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(math.sqrt(min(1.0, h)))


def reachable(a: GnssFix, t_a: float, b: GnssFix, t_b: float) -> bool:
    """Could someone at ``a`` at ``t_a`` be at ``b`` at ``t_b``?"""
    return distance_m(a, b) <= MAX_SPEED_MPS * abs(t_b - t_a) + POSITION_ERROR_M


@dataclass
class JumpFilter:
    """Accepts fixes whose move from the last accepted one is possible (see module)."""

    ref: tuple[GnssFix, float] | None = None
    _run: list[tuple[GnssFix, float]] = field(default_factory=list)

    def accept(self, fix: GnssFix, t: float) -> bool:
        if self.ref is None or reachable(*self.ref, fix, t):
            self.ref, self._run = (fix, t), []
            return True
        last = self._run[-1][0] if self._run else None
        if last is not None and (last.lat, last.lon) == (fix.lat, fix.lon):
            return False  # the same fix again (GGA+RMC of one epoch, or repeated per frame)
        if last is None or not reachable(*self._run[-1], fix, t):
            self._run = []
        self._run.append((fix, t))
        if len(self._run) >= REBASE_AFTER:
            self.ref, self._run = (fix, t), []
            return True
        return False


def plausible_track(fixes: list[GnssFix | None], times) -> tuple[list[GnssFix | None], int]:
    """Per-frame fixes with every impossible one replaced by None, and how many were.

    The stored route track goes through this on load, so the route length and the
    "about N metres" cues come only from fixes that passed (also for files recorded
    before the live decoder checked them)."""
    jumps = JumpFilter()
    out: list[GnssFix | None] = []
    dropped = 0
    for fix, t in zip(fixes, times):
        if fix is not None and (fix_problem(fix) is not None or not jumps.accept(fix, float(t))):
            fix, dropped = None, dropped + 1
        out.append(fix)
    return out, dropped
