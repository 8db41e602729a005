"""A GNSS fix that rules out the matched place, where a receiver is fitted (outdoors).

Why: on a detour from a route recorded in one go, the camera's evidence often keeps
following the route for a while (``docs/honest_walks.md``: on the Gardens Point day
detours "Off route." came 13 and 34 frames after the walker left, with landmarks
announced meanwhile), because the detour's first views look like the route recorded
after it. A fix says where the walker is to within its error, whatever the view looks
like. Once the walker is farther from every fix recorded along the route than both
fixes' errors allow, no route position can be true, and once they are that far from the
fixes around the matched place, that place cannot be.

The gate only takes a position away; it never gives one. A receiver's error can then
at worst make the app say "off route" (or stay quiet) where the camera had it right,
and the floor on the allowance (``PolicySettings.gnss_floor_m``) keeps ordinary street
multipath below that. A fix without an HDOP (a receiver that never sent GGA) has no
stated error and is not used; a route recorded without fixes, or a walk without a
receiver, is not gated at all.

Pure: plain fixes and arrays in, a verdict out (``gate``); the policy applies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from intoer_app.capture.frame import GnssFix
from intoer_app.gnss.plausible import EARTH_RADIUS_M
from intoer_app.match.result import MatchResult

AGREES, ELSEWHERE, OFF, UNCHECKED = "agrees", "elsewhere", "off", "unchecked"


@dataclass(frozen=True)
class RouteFixes:
    """The route's recorded fixes on a local plane (metres east and north of the first),
    with the frame each belongs to and its HDOP (NaN: not stated, then the walker's is
    used for both)."""

    frame: np.ndarray  # (F,) route frame of each fix, increasing
    east: np.ndarray  # (F,) metres
    north: np.ndarray  # (F,) metres
    hdop: np.ndarray  # (F,)
    lat0: float
    lon0: float

    @classmethod
    def from_fixes(cls, fixes: Sequence[GnssFix | None]) -> "RouteFixes | None":
        """From a route's per-frame fixes (None: no fix for that frame); None when fewer
        than two frames have one (nothing to compare a walker's fix with)."""
        have = [(i, f) for i, f in enumerate(fixes) if f is not None]
        if len(have) < 2:
            return None
        lat = np.array([f.lat for _, f in have], np.float64)
        lon = np.array([f.lon for _, f in have], np.float64)
        hdop = np.array([np.nan if f.hdop is None else float(f.hdop) for _, f in have], np.float64)
        east, north = _plane(lat, lon, float(lat[0]), float(lon[0]))
        return cls(np.array([i for i, _ in have], np.int64), east, north, hdop,
                   float(lat[0]), float(lon[0]))

    def excess_m(self, fix: GnssFix, error_m: float, sigmas: float, floor_m: float,
                 frames: tuple[int, int] | None = None) -> float | None:
        """How far (metres) the walker's ``fix`` lies beyond what both fixes' errors allow
        from the nearest recorded fix (of route frames ``frames``, inclusive, None: all):
        positive = outside every allowance. None when the fix states no HDOP or no
        recorded fix lies in ``frames``. The allowance of a pair is ``sigmas`` times the
        combined one-sigma error (``error_m`` per unit of HDOP, the two added in
        quadrature), and never less than ``floor_m``."""
        if fix.hdop is None or not math.isfinite(fix.hdop) or fix.hdop <= 0:
            return None
        sel = slice(None)
        if frames is not None:
            lo, hi = np.searchsorted(self.frame, [frames[0], frames[1] + 1])
            if lo >= hi:
                return None
            sel = slice(int(lo), int(hi))
        e, n = _plane(np.array([fix.lat]), np.array([fix.lon]), self.lat0, self.lon0)
        dist = np.hypot(self.east[sel] - e[0], self.north[sel] - n[0])
        route_hdop = np.where(np.isfinite(self.hdop[sel]), self.hdop[sel], fix.hdop)
        allow = np.maximum(sigmas * error_m * np.hypot(fix.hdop, route_hdop), floor_m)
        return float(np.min(dist - allow))


def _plane(lat: np.ndarray, lon: np.ndarray, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """Equirectangular metres east and north of (lat0, lon0): good to metres over the
    kilometres of a walked route."""
    k = math.pi / 180.0 * EARTH_RADIUS_M
    return (lon - lon0) * k * math.cos(math.radians(lat0)), (lat - lat0) * k


def verdict(route_index: int | None, fix: GnssFix | None, fixes: RouteFixes | None,
            near_frames: int, error_m: float, sigmas: float, floor_m: float) -> str:
    """``OFF``: the fix is outside every recorded fix's allowance; ``ELSEWHERE``: inside
    some, but outside those of the route frames within ``near_frames`` of the matched
    one; ``AGREES``; ``UNCHECKED`` when there is nothing to check (no fix, no HDOP, a
    route without fixes, or no fix recorded near the matched frame)."""
    if fix is None or fixes is None or fix.quality < 1:
        return UNCHECKED
    near = None
    if route_index is not None:
        # the matched place first: a walker on the route agrees with it, and the whole
        # route (1.5 ms a frame at 100k fixes, against 0.02 ms) is then not read
        near = fixes.excess_m(fix, error_m, sigmas, floor_m,
                              (route_index - near_frames, route_index + near_frames))
        if near is not None and near <= 0:
            return AGREES
    whole = fixes.excess_m(fix, error_m, sigmas, floor_m)
    if whole is None:
        return UNCHECKED
    if whole > 0:
        return OFF
    if route_index is None:
        return AGREES
    return UNCHECKED if near is None else ELSEWHERE


def gate(m: MatchResult, decided: str) -> MatchResult:
    """The matcher's answer as the policy should take it: off route when the fix rules
    out the whole route, "unsure" (no position) when it rules out the matched place, and
    without the window's revised answers in both cases (they claim places too)."""
    if decided == OFF:
        return replace(m, route_index=None, unsure=False, recent=())
    if decided == ELSEWHERE:
        return replace(m, route_index=None, unsure=True, recent=())
    return m
