"""The GNSS gate (``nav/gnss_gate.py``): a fix far from the route's recorded fixes takes
the matched position away, never gives one.

The geometry and the policy are pure and fed plain fixes. The walk at the end runs the
real product path (the shipped onnxruntime model, a SQLite route file recorded with
``record_route``, real Gardens Point images) with fixes attached to the frames, as the
GNSS camera wrapper attaches a receiver's: no receiver is attached here, and no dataset
of this project records GNSS, so the fixes are laid along a made-up straight line.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import dataset
from intoer_app.capture.frame import GnssFix
from intoer_app.match.result import MatchResult
from intoer_app.nav.gnss_gate import AGREES, ELSEWHERE, OFF, UNCHECKED, RouteFixes, verdict
from intoer_app.nav.policy import CuePolicy, PolicySettings, RouteFacts
from intoer_app.route.model import Landmark
from intoer_app.speak.cue import CueKind

LAT0, LON0 = -27.4775, 153.0280  # somewhere in Brisbane; any place away from the poles will do
K = math.pi / 180.0 * 6371008.8


def fix_at(east_m: float, north_m: float, hdop: float | None = 1.0) -> GnssFix:
    """A fix ``east_m`` / ``north_m`` metres from (LAT0, LON0)."""
    return GnssFix(LAT0 + north_m / K, LON0 + east_m / (K * math.cos(math.radians(LAT0))),
                   quality=1, satellites=9, hdop=hdop)


def line_route(n: int, step_m: float = 1.4, hdop: float | None = 1.0) -> list[GnssFix]:
    """Fixes of a route walked due north, one frame a second at ``step_m`` a second."""
    return [fix_at(0.0, i * step_m, hdop) for i in range(n)]


_S = PolicySettings()
GATE = dict(error_m=_S.gnss_error_m, sigmas=_S.gnss_sigmas, floor_m=_S.gnss_floor_m)  # 5 m, 3, 30 m


def test_allowance_grows_with_hdop_and_never_falls_below_the_floor():
    fixes = RouteFixes.from_fixes(line_route(100))
    # HDOP 1 on both: 3 * 5 * sqrt(2) = 21.2 m, under the 30 m floor
    assert fixes.excess_m(fix_at(20.0, 70.0), **GATE) == pytest.approx(20.0 - 30.0, abs=0.01)
    assert fixes.excess_m(fix_at(35.0, 70.0), **GATE) == pytest.approx(5.0, abs=0.01)
    # a poor fix (HDOP 4) is allowed 3 * 5 * sqrt(17) = 61.8 m
    poor = fixes.excess_m(fix_at(60.0, 70.0, hdop=4.0), **GATE)
    assert poor == pytest.approx(60.0 - 15.0 * math.sqrt(17.0), abs=0.01)
    # the route's own HDOP counts too
    coarse = RouteFixes.from_fixes(line_route(100, hdop=6.0))
    assert coarse.excess_m(fix_at(60.0, 70.0), **GATE) < 0 < fixes.excess_m(fix_at(60.0, 70.0), **GATE)
    # beyond the route's end the distance is to its last fix
    end = fixes.excess_m(fix_at(0.0, 99 * 1.4 + 40.0), **GATE)
    assert end == pytest.approx(40.0 - 30.0, abs=0.01)


def test_nothing_is_checked_without_a_stated_error_or_enough_route_fixes():
    fixes = RouteFixes.from_fixes(line_route(50))
    assert fixes.excess_m(fix_at(500.0, 0.0, hdop=None), **GATE) is None
    assert verdict(10, fix_at(500.0, 0.0, hdop=None), fixes, 10, **GATE) == UNCHECKED
    assert verdict(10, None, fixes, 10, **GATE) == UNCHECKED
    assert verdict(10, replace(fix_at(500.0, 0.0), quality=0), fixes, 10, **GATE) == UNCHECKED
    assert RouteFixes.from_fixes([None, fix_at(0, 0), None]) is None
    assert verdict(10, fix_at(500.0, 0.0), None, 10, **GATE) == UNCHECKED
    # a route with fixes on some frames only: frames without one are skipped
    sparse = RouteFixes.from_fixes([f if i % 5 == 0 else None for i, f in enumerate(line_route(50))])
    assert list(sparse.frame) == list(range(0, 50, 5))
    assert verdict(12, fix_at(0.0, 12 * 1.4), sparse, 2, **GATE) == AGREES
    assert verdict(12, fix_at(0.0, 12 * 1.4), sparse, 1, **GATE) == UNCHECKED  # no fix within 1 frame
    assert verdict(12, fix_at(500.0, 12 * 1.4), sparse, 1, **GATE) == OFF  # but far from every fix


def test_verdicts_off_the_route_away_from_the_matched_place_and_agreeing():
    fixes = RouteFixes.from_fixes(line_route(200))
    assert verdict(20, fix_at(3.0, 20 * 1.4), fixes, 10, **GATE) == AGREES
    assert verdict(20, fix_at(80.0, 20 * 1.4), fixes, 10, **GATE) == OFF
    assert verdict(None, fix_at(80.0, 20 * 1.4), fixes, 10, **GATE) == OFF
    assert verdict(None, fix_at(3.0, 20 * 1.4), fixes, 10, **GATE) == AGREES
    # on the route, 150 frames (210 m) from the matched place
    assert verdict(20, fix_at(0.0, 170 * 1.4), fixes, 10, **GATE) == ELSEWHERE
    # a route that comes back along itself passes each place twice: the gate cannot tell
    # the two passes apart, and does not pretend to (frame 179 is frame 20's place)
    there_and_back = RouteFixes.from_fixes(line_route(100) + line_route(100)[::-1])
    assert verdict(179, fix_at(0.0, 20 * 1.4), there_and_back, 10, **GATE) == AGREES
    assert verdict(179, fix_at(0.0, 60 * 1.4), there_and_back, 10, **GATE) == ELSEWHERE


def _facts(n: int, fixes: list[GnssFix] | None) -> RouteFacts:
    return RouteFacts(name="line", n_frames=n, landmarks=(Landmark(60, "door", "door 1"),),
                      timestamps=tuple(float(i) for i in range(n)), frame_spacing_m=1.4,
                      fixes=None if fixes is None else RouteFixes.from_fixes(fixes))


def _track(n: int, start: int = 0) -> list[MatchResult]:
    """What the camera says on a detour it cannot see: on the route, at the walker's
    pace, confidently."""
    return [MatchResult(q, start + q, 0.9, timestamp=float(q), best_index=start + q) for q in range(n)]


def _heard(policy: CuePolicy, answers, walk_fixes) -> list[tuple[int, CueKind]]:
    out = [(-1, c.kind) for c in policy.start(0.0)]
    for m, f in zip(answers, walk_fixes):
        out += [(m.query_index, c.kind) for c in policy.update(m, f)]
    return out


PLACE = {CueKind.LANDMARK_AHEAD, CueKind.LANDMARK_REACHED, CueKind.PROGRESS, CueKind.ARRIVED,
         CueKind.BACK_ON_ROUTE}


def test_a_detour_the_camera_cannot_see_is_said_off_route_and_no_place_is_said_while_off():
    n = 120
    route = line_route(n)
    # the walker follows the route for 30 s, then walks parallel to it 60 m to the east
    walk = [fix_at(0.0 if q < 30 else 60.0, q * 1.4) for q in range(n)]
    answers = _track(n)
    without = _heard(CuePolicy(_facts(n, route)), answers, [None] * n)
    assert CueKind.OFF_ROUTE not in [k for _, k in without]
    assert CueKind.LANDMARK_REACHED in [k for _, k in without]  # the camera's track reaches door 1
    policy = CuePolicy(_facts(n, route))
    heard = _heard(policy, answers, walk)
    off = [q for q, k in heard if k is CueKind.OFF_ROUTE]
    s = PolicySettings()
    assert off and 30 <= off[0] <= 30 + s.off_route_frames
    assert not [q for q, k in heard if q >= 30 and k in PLACE]
    assert policy.gnss_gated == n - 30
    # the gate off: the camera's story again
    ungated = _heard(CuePolicy(_facts(n, route), PolicySettings(gnss_gate=False)), answers, walk)
    assert ungated == without


def test_coming_back_to_the_route_lets_the_camera_speak_again():
    n = 120
    route = line_route(n)
    walk = [fix_at(60.0 if 30 <= q < 50 else 0.0, q * 1.4) for q in range(n)]
    heard = _heard(CuePolicy(_facts(n, route)), _track(n), walk)
    kinds = [(q, k) for q, k in heard if k in (CueKind.OFF_ROUTE, CueKind.BACK_ON_ROUTE)]
    assert [k for _, k in kinds] == [CueKind.OFF_ROUTE, CueKind.BACK_ON_ROUTE]
    assert kinds[1][0] >= 50
    assert any(k is CueKind.LANDMARK_REACHED and q >= 50 for q, k in heard)


def test_a_fix_near_the_route_but_far_from_the_matched_place_withholds_the_position():
    n = 200
    route = line_route(n)
    # the camera holds a look-alike 100 frames behind; the receiver says the walker is here
    answers = _track(n - 100)
    walk = [fix_at(0.0, (q + 100) * 1.4) for q in range(n - 100)]
    policy = CuePolicy(_facts(n, route))
    heard = _heard(policy, answers, walk)
    assert policy.position is None
    assert not [k for _, k in heard if k in PLACE]
    # where the camera and the receiver agree, the position is stated
    agreeing = CuePolicy(_facts(n, route))
    _heard(agreeing, _track(n - 100, start=100), walk)
    assert agreeing.position is not None and agreeing.gnss_gated == 0


def test_poor_fixes_and_routes_without_fixes_change_nothing():
    n = 120
    answers = _track(n)
    base = _heard(CuePolicy(_facts(n, line_route(n))), answers, [None] * n)
    # HDOP 8: 3 * 5 * sqrt(65) = 121 m allowance, so 60 m off rules nothing out
    poor = [fix_at(0.0 if q < 30 else 60.0, q * 1.4, hdop=8.0) for q in range(n)]
    assert _heard(CuePolicy(_facts(n, line_route(n))), answers, poor) == base
    far = [fix_at(500.0, q * 1.4) for q in range(n)]
    assert _heard(CuePolicy(_facts(n, None)), answers, far) == base


def test_the_gate_on_a_real_walk_through_the_product_path(tmp_path):
    """Real frames, model and route file; fixes attached to the frames. The walk is the
    route's own place seen from the other side of the path (day_right on day_left), so
    the camera keeps it on the route throughout; the receiver says that from frame 30
    the walker is 60 m away."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.product_walk import FolderFrames, product_walk

    gp = dataset("gardens_point_walking")
    n, leave = 60, 30
    route_fixes = line_route(n)
    walk_fixes = [fix_at(0.0 if q < leave else 60.0, q * 1.4) for q in range(n)]

    def with_fixes(frames, fixes):
        return (replace(f, gnss=g) for f, g in zip(frames, fixes))

    emb = Embedder()
    marks = [Landmark(45, "door", "door 1")]

    def walk(fixes):
        return product_walk(with_fixes(FolderFrames(gp / "day_left", range(n)), route_fixes),
                            with_fixes(FolderFrames(gp / "day_right", range(n)), fixes), emb,
                            landmarks=marks, camera="folder:day_left")

    plain = walk([None] * n)
    assert len(plain.route.gnss) == n and all(g is not None for g in plain.route.gnss)
    cues = [(s.seq, c.kind) for s in plain.log.steps for c in s.cues]
    assert CueKind.OFF_ROUTE not in [k for _, k in cues]
    assert [k for _, k in cues].count(CueKind.LANDMARK_REACHED) == 1

    gated = walk(walk_fixes)
    cues = [(s.seq, c.kind) for s in gated.log.steps for c in s.cues]
    off = [q for q, k in cues if k is CueKind.OFF_ROUTE]
    assert off and leave <= off[0] <= leave + PolicySettings().off_route_frames
    assert not [q for q, k in cues if q >= leave and k in PLACE]
    # the matcher's own answers are the camera's, the same with and without fixes
    assert np.array_equal(plain.pred, gated.pred)
