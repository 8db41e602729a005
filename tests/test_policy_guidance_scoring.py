"""The guidance benchmark's scoring (benchmarks/guidance_walks.py) on hand-made walks:
a scorer that called every cue correct would make docs/guidance.md meaningless."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import guidance_walks as gw  # noqa: E402
from intoer_app.match.result import MatchResult  # noqa: E402
from intoer_app.nav.policy import PolicySettings, RouteFacts  # noqa: E402
from intoer_app.evaluation.metrics import GroundTruth  # noqa: E402
from intoer_app.evaluation.protocols import WalkSpec  # noqa: E402
from intoer_app.route.model import Landmark  # noqa: E402

N_ROUTE = 60


def _spec(lo: np.ndarray, hi: np.ndarray) -> WalkSpec:
    """A 60-frame walk on a 60-frame route with the given ground truth."""
    return WalkSpec("synthetic", "synthetic", "detour", Path("r"), Path("q"), tuple(range(N_ROUTE)),
                    tuple(range(len(lo))), GroundTruth(lo, hi))


def walk_result(heard: list[gw.Heard], off: range = range(30, 40)) -> gw.WalkResult:
    """60 query frames on a 60-frame route (+-2 GT), truly off route during ``off``."""
    q = np.arange(60)
    lo, hi = np.clip(q - 2, 0, N_ROUTE - 1), np.clip(q + 2, 0, N_ROUTE - 1)
    lo[list(off)], hi[list(off)] = -1, -1
    pred = np.where(lo >= 0, q, -1)
    w = _spec(lo, hi)
    lms = [Landmark(20, "door", "door 1"), Landmark(50, "door", "door 2")]
    r = gw.WalkResult(w, N_ROUTE, 60, lo, hi, pred, np.full(60, 0.9), ["on"] * 60,
                      list(range(60)), heard, lms, 0.0)
    r.scores = gw.score(r, PolicySettings())
    return r


def test_position_and_landmark_verdicts():
    heard = [
        gw.Heard(10, "progress", "A quarter of the way.", 11),      # within +-2: correct
        gw.Heard(12, "where_am_i", "About 10 percent along.", 16),  # 4 off: wrong
        gw.Heard(20, "landmark_reached", "Reached door 1.", 20),    # correct
        gw.Heard(14, "landmark_reached", "Reached door 1.", 14),    # 6 early: wrong
        gw.Heard(10, "landmark_ahead", "Door 1 ahead.", 10),        # 10 ahead <= horizon
        gw.Heard(25, "landmark_ahead", "Door 1 ahead.", 25),        # behind: wrong
        gw.Heard(12, "where_am_i", "Position uncertain.", None),    # no claim
    ]
    r = walk_result(heard)
    assert [h.verdict for h in r.heard] == ["correct", "wrong", "correct", "wrong", "correct",
                                            "wrong", "none"]
    assert r.scores["position"] == (1, 2) and r.scores["landmark"] == (2, 4)


def test_off_route_delays_and_false_alarms():
    heard = [
        gw.Heard(5, "off_route", "Off route.", None),        # truly on: false alarm
        gw.Heard(33, "off_route", "Off route.", None),       # 3 frames after leaving at 30
        gw.Heard(46, "back_on_route", "Back on route.", 46),  # 6 after rejoining at 40
        gw.Heard(36, "where_am_i", "Off route.", None),      # correct answer
    ]
    r = walk_result(heard)
    s = r.scores
    assert s["false_off"] == 1 and s["off_cues"] == 2
    assert s["off_delay"] == [3] and s["back_delay"] == [6]
    assert [h.verdict for h in r.heard] == ["wrong", "correct", "correct", "correct"]
    none = walk_result([]).scores
    assert none["off_delay"] == [None] and none["back_delay"] == [None]
    # never announced: the whole on-route stretch is unlocalized-free but silent
    assert none["longest_silence_on"] == 30


def test_a_walk_that_starts_off_the_route_has_a_first_fix_not_a_rejoining():
    """Truly off for frames 0..14: "On route." at 21 is the first fix (6 frames), and the
    later detour's "Back on route." is the only rejoining."""
    q = np.arange(60)
    lo, hi = np.clip(q - 2, 0, N_ROUTE - 1), np.clip(q + 2, 0, N_ROUTE - 1)
    for a, b in ((0, 15), (30, 40)):
        lo[a:b], hi[a:b] = -1, -1
    w = _spec(lo, hi)
    heard = [gw.Heard(21, "back_on_route", "On route.", 21),
             gw.Heard(33, "off_route", "Off route.", None),
             gw.Heard(44, "back_on_route", "Back on route.", 44)]
    r = gw.WalkResult(w, N_ROUTE, 60, lo, hi, np.where(lo >= 0, q, -1), np.full(60, 0.9),
                      ["on"] * 60, list(range(60)), heard, [], 0.0)
    r.scores = s = gw.score(r, PolicySettings())
    assert s["join_delay"] == [6] and s["back_delay"] == [4] and s["off_delay"] == [3]
    tot = gw.totals([r])
    assert tot["join_within"] == (1, 1) and tot["back_within"] == (1, 1)
    # a walk that starts on the route has no first fix to score
    assert walk_result([]).scores["join_delay"] == []


def test_replay_policy_matches_a_live_policy():
    """Replaying recorded answers through the policy gives the cues the policy gives."""
    facts = RouteFacts("r", N_ROUTE, (Landmark(20, "door", "door 1"),),
                       tuple(float(i) for i in range(N_ROUTE)))
    matches = [MatchResult(q, q if not 30 <= q < 40 else None, 0.9, timestamp=float(q))
               for q in range(60)]
    r = walk_result([])
    r.matches, r.facts = matches, facts
    out = gw.replay_policy(r, PolicySettings())
    kinds = [h.kind for h in out.heard]
    assert kinds[0] == "started" and "off_route" in kinds and "back_on_route" in kinds
    assert out.scores["off_delay"][0] is not None and out.scores["off_delay"][0] <= 5
    assert out.scores["false_off"] == 0


def test_positions_and_place_cues_while_truly_off_are_counted_after_off_route_was_due():
    """A matcher that carries its path through a detour: every truly-off frame from
    the 6th on (frames 35..39) is a position it should not have given, and a landmark
    cue during the detour is a place cue while off."""
    r = walk_result([gw.Heard(33, "landmark_reached", "Reached door 2.", 33)])
    assert r.scores["claimed_off_after_due"] == 0 and r.scores["placed_while_off"] == 1
    r.pred = np.arange(60)  # a position for every frame, the detour included
    r.scores = gw.score(r, PolicySettings())
    assert r.scores["claimed_off_after_due"] == 5
    assert gw.meets(r) and "5 claimed off" in "; ".join(gw.meets(r))


def test_wrong_positions_are_measured_in_frames_of_the_route_traverse():
    """Two answers outside the true range: 6 and 3 route frames from its middle; on a
    route that keeps every 2nd frame of its traverse, twice as many traverse frames.
    Right answers and off-route frames are not counted."""
    r = walk_result([])
    r.pred = r.pred.copy()
    r.pred[10], r.pred[20], r.pred[21] = 16, 23, 22  # 22 lies within 21 +- 2: right
    assert gw.score(r, PolicySettings())["wrong_by"] == [6.0, 3.0]
    r.walk = WalkSpec("synthetic", "synthetic", "pace_0.5", Path("r"), Path("q"),
                      tuple(range(0, 2 * N_ROUTE, 2)), tuple(range(60)), r.walk.gt)
    r.scores = gw.score(r, PolicySettings())
    assert r.scores["wrong_by"] == [12.0, 6.0]
    assert gw.matcher_table([r]).endswith("| 9 / 12 (2 of 2) |")
