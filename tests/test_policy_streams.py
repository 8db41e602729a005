"""Scripted MatchResult streams through the real CuePolicy: exact cue sequences."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.capture.frame import GnssFix
from intoer_app.errors import ConfigError, RouteFileError
from intoer_app.match.result import MatchResult
from intoer_app.nav.policy import CuePolicy, PolicySettings, RouteFacts
from intoer_app.route.model import Landmark, Route
from intoer_app.speak.cue import CueKind, Priority

DT = 0.45  # seconds between frames, recorded and walked
N = 100


def facts(spacing: float | None = 1.0, timestamps: bool = True) -> RouteFacts:
    return RouteFacts(
        name="to the bakery", n_frames=N,
        landmarks=(Landmark(30, "door", "main door"), Landmark(60, "crossing", "crossing")),
        timestamps=tuple(i * DT for i in range(N)) if timestamps else None,
        frame_spacing_m=spacing)


def run(policy: CuePolicy, stream: list[MatchResult]):
    """Feed the stream; return [(query_index, kind, text)] for every cue."""
    out = []
    for m in stream:
        for c in policy.update(m):
            out.append((m.query_index, c.kind, c.text))
    return out


def on(q: int, r: int, conf: float = 0.9) -> MatchResult:
    return MatchResult(q, r, conf, 0.5, r, timestamp=q * DT)


def off(q: int, conf: float = 0.0) -> MatchResult:
    return MatchResult(q, None, conf, -0.1, None, timestamp=q * DT)


def clean_walk() -> list[MatchResult]:
    return [on(q, q) for q in range(N)]


def kinds_texts(cues):
    return [(k, t) for _, k, t in cues]


CLEAN_EXPECTED = [
    (CueKind.LANDMARK_AHEAD, "Main door in about 15 metres."),
    (CueKind.PROGRESS, "A quarter of the way. About 75 metres to go."),
    (CueKind.LANDMARK_REACHED, "Reached main door."),
    (CueKind.LANDMARK_AHEAD, "Crossing in about 15 metres."),
    (CueKind.PROGRESS, "Half way. About 50 metres to go."),
    (CueKind.LANDMARK_REACHED, "Reached crossing."),
    (CueKind.PROGRESS, "Three quarters of the way. About 25 metres to go."),
    (CueKind.ARRIVED, "Arrived."),
]


def test_clean_walk_exact_sequence():
    p = CuePolicy(facts())
    start = p.start(0.0)
    assert [c.text for c in start] == [
        "Navigation started. Route to the bakery, about 100 metres, 2 landmarks."]
    cues = run(p, clean_walk())
    assert kinds_texts(cues) == CLEAN_EXPECTED
    frames = {t: q for q, _, t in cues}
    # 8 s ahead at 1/0.45 frames per second is 17.8 frames: said 17 frames before.
    assert frames["Main door in about 15 metres."] == 13
    assert frames["Reached main door."] == 30  # at the landmark frame, not one early
    assert frames["Arrived."] == N - 1 - 2
    assert p.finish(N * DT) == []  # arrived already: nothing more


def test_one_outlier_frame_does_not_flip():
    stream = clean_walk()
    stream[40] = off(40)                      # one rejected frame
    stream[45] = on(45, 95)                   # one confident jump far ahead
    stream[52] = on(52, 3)                    # one confident jump far back
    stream[70] = on(70, 70, conf=0.1)         # one low-confidence frame
    cues = run(CuePolicy(facts()), stream)
    assert kinds_texts(cues) == CLEAN_EXPECTED


def test_detour_off_then_back_within_bounds():
    rng = np.random.default_rng(7)
    stream = [on(q, q) for q in range(41)]
    first_bad = 41
    for q in range(first_bad, 56):
        # Off route: mostly rejected, sometimes a confident but random match.
        stream.append(on(q, int(rng.integers(0, N))) if q % 4 == 0 else off(q, 0.2))
    first_good = 56
    stream += [on(q, q - 11) for q in range(first_good, N + 11)]
    p = CuePolicy(facts())
    cues = run(p, stream)
    kinds = [k for _, k, _ in cues]
    assert kinds.count(CueKind.OFF_ROUTE) == 1 and kinds.count(CueKind.BACK_ON_ROUTE) == 1
    q_off = next(q for q, k, _ in cues if k is CueKind.OFF_ROUTE)
    q_back = next(q for q, k, _ in cues if k is CueKind.BACK_ON_ROUTE)
    assert q_off - first_bad <= 5, "off route must be announced within 5 frames"
    assert q_back - first_good < 10, "back on route must be announced within 10 frames"
    # Nothing about position while off route (the rejoining frame may add the next
    # landmark right after "back on route").
    assert [k for q, k, _ in cues if q_off < q < q_back] == []
    assert kinds_texts(cues) == [
        (CueKind.LANDMARK_AHEAD, "Main door in about 15 metres."),
        (CueKind.PROGRESS, "A quarter of the way. About 75 metres to go."),
        (CueKind.LANDMARK_REACHED, "Reached main door."),
        (CueKind.OFF_ROUTE, "Off route. Last on route after main door."),
        (CueKind.BACK_ON_ROUTE, "Back on route."),
        (CueKind.LANDMARK_AHEAD, "Crossing in about 10 metres."),
        (CueKind.PROGRESS, "Half way. About 50 metres to go."),
        (CueKind.LANDMARK_REACHED, "Reached crossing."),
        (CueKind.PROGRESS, "Three quarters of the way. About 25 metres to go."),
        (CueKind.ARRIVED, "Arrived."),
    ]
    p2 = CuePolicy(facts())
    urgent = [c for m in stream[:50] for c in p2.update(m) if c.kind is CueKind.OFF_ROUTE]
    assert urgent and urgent[0].priority is Priority.URGENT and urgent[0].earcon == "off_route"


def test_long_detour_reminds_calmly():
    stream = [on(q, q) for q in range(20)] + [off(q) for q in range(20, 120)]
    cues = run(CuePolicy(facts()), stream)
    offs = [(q, t) for q, k, t in cues if k is CueKind.OFF_ROUTE]
    # 100 frames x 0.45 s = 45 s off route: the alarm, then one reminder after 30 s.
    assert [t for _, t in offs] == ["Off route.", "Still off route."]
    assert (offs[1][0] - offs[0][0]) * DT >= 30.0


def test_standing_still_no_chatter():
    rng = np.random.default_rng(3)
    walk = [on(q, q) for q in range(20)]
    stand = [on(q, 20 + int(rng.integers(-1, 2))) for q in range(20, 80)]  # 27 s of jitter
    resume = [on(q, q - 60) for q in range(80, N + 60)]
    cues = run(CuePolicy(facts()), walk + stand + resume)
    assert [c for c in cues if 20 <= c[0] < 80] == []
    assert kinds_texts(cues) == CLEAN_EXPECTED


def test_walking_faster_announces_earlier_in_frames_same_lead_in_time():
    slow = run(CuePolicy(facts()), clean_walk())
    fast_stream = [on(q, min(2 * q, N - 1)) for q in range(N // 2 + 5)]
    p = CuePolicy(facts())
    fast = run(p, fast_stream)
    kinds = [k for _, k, _ in fast]
    assert kinds.count(CueKind.LANDMARK_REACHED) == 2
    assert kinds.count(CueKind.ARRIVED) == 1
    assert kinds.index(CueKind.LANDMARK_AHEAD) < kinds.index(CueKind.LANDMARK_REACHED)

    def lead(cues, label):
        # (at 2x the crossing comes within 8 s of the door: its "ahead" is said in the
        # same utterance as "Reached main door.", not queued behind it)
        q_ahead = next(q for q, k, t in cues if f"{label} in about" in t)
        q_reach = next(q for q, k, t in cues
                       if k is CueKind.LANDMARK_REACHED and t.startswith(f"Reached {label.lower()}"))
        return q_ahead, q_reach

    sa, sr = lead(slow, "Crossing")
    fa, fr = lead(fast, "Crossing")
    # Fast walker: route frames advance 2 per query frame, so the warning comes further
    # (in route frames) from the crossing, but about as many seconds before it.
    assert 2 * fa < 60 - 17 and abs((fr - fa) - (sr - sa)) * DT < 2.0
    fast_ahead = next(t for _, k, t in fast if "Crossing in about" in t)
    assert fast_ahead == "Reached main door. Crossing in about 30 metres."


def test_arrived_once_and_only_when_confident():
    p = CuePolicy(facts())
    stream = clean_walk() + [on(q, N - 1) for q in range(N, N + 20)]
    cues = run(p, stream)
    assert [k for _, k, _ in cues].count(CueKind.ARRIVED) == 1
    assert p.finish(99.0) == []

    p = CuePolicy(facts())
    stream = [on(q, q) for q in range(90)] + [on(q, q, conf=0.2) for q in range(90, N)]
    cues = run(p, stream)
    assert CueKind.ARRIVED not in [k for _, k, _ in cues]
    assert [c.text for c in p.finish(50.0)] == ["Navigation ended."]


def test_quiet_and_detailed_verbosity():
    quiet = run(CuePolicy(facts(), PolicySettings(verbosity="quiet")), clean_walk())
    assert kinds_texts(quiet) == [
        (CueKind.LANDMARK_REACHED, "Reached main door."),
        (CueKind.LANDMARK_REACHED, "Reached crossing."),
        (CueKind.ARRIVED, "Arrived."),
    ]
    detailed_settings = PolicySettings(verbosity="detailed", tick_every_s=3.0)
    detailed = run(CuePolicy(facts(), detailed_settings), clean_walk())
    progress = [t for _, k, t in detailed if k is CueKind.PROGRESS]
    assert progress[0] == "10 percent of the way. About 90 metres to go."
    assert len(progress) >= 6
    assert CueKind.TICK in [k for _, k, _ in detailed]
    assert ("Reached crossing. No more landmarks.") in [t for _, _, t in detailed]


def test_no_distance_says_ahead_and_landmarks_to_go():
    cues = run(CuePolicy(facts(spacing=None)), clean_walk())
    texts = [t for _, _, t in cues]
    assert "Main door ahead." in texts
    assert "A quarter of the way. 2 landmarks to go." in texts


def test_where_am_i_and_repeat():
    p = CuePolicy(facts())
    assert [c.text for c in p.where_am_i(0.0)] == ["Position uncertain."]
    run(p, [on(q, q) for q in range(41)])
    (c,) = p.where_am_i(40 * DT)
    assert c.kind is CueKind.WHERE_AM_I
    assert c.text == ("About 40 percent along. Passed main door. "
                      "Next crossing, in about 20 metres.")
    (r,) = p.repeat_last(41 * DT)
    assert r.text == c.text and r.time == 41 * DT
    run(p, [off(q) for q in range(41, 50)])
    assert [c.text for c in p.where_am_i(50 * DT)] == [
        "Off route. Last known position after main door."]


def test_start_never_says_off_route_before_first_fix():
    """At the start the matcher may not have settled (or it is dark): "off route" would
    be a guess. Say once that the route is not found yet, then "On route." when it is."""
    s = PolicySettings()
    p = CuePolicy(facts(), s)
    cues = run(p, [off(q) for q in range(40)])
    assert [(q, t) for q, _, t in cues] == [(s.not_found_notice_frames - 1,
                                            "Route not found yet.")]
    assert p.state == "unknown"
    assert [c.text for c in p.where_am_i(40 * DT)] == ["Position uncertain."]
    later = run(p, [on(q, q - 30) for q in range(40, 60)])
    assert later[0] == (40 + s.back_on_frames - 1, CueKind.BACK_ON_ROUTE, "On route.")
    assert CueKind.OFF_ROUTE not in [k for _, k, _ in cues + later]


def test_start_alternating_matcher_does_not_flip_flop():
    """A matcher still settling (bursts of 3 matches, 3 rejections) gives no cue storm."""
    stream = [on(q, q) if (q // 3) % 2 else off(q, 0.8) for q in range(60)]
    cues = run(CuePolicy(facts()), stream)
    kinds = [k for _, k, _ in cues]
    assert CueKind.OFF_ROUTE not in kinds and CueKind.BACK_ON_ROUTE not in kinds
    assert kinds.count(CueKind.INFO) == 1  # "Route not found yet." once


def test_camera_lost_is_urgent_and_resets():
    p = CuePolicy(facts())
    run(p, [on(q, q) for q in range(20)])
    (c,) = p.camera_lost(10.0)
    assert c.priority is Priority.URGENT and c.earcon == "camera_lost"
    assert p.position is None
    assert p.where_am_i(10.5)[0].text == "Position uncertain."


def test_route_facts_from_gnss_route_and_bad_input():
    n = 50
    # Walking north 1 m per frame: 1 m is 1/111195 degrees of latitude.
    gnss = [GnssFix(48.0 + i / 111195.0, 11.0) if i % 3 else None for i in range(n)]
    route = Route(name="r", manifest_sha256="x", codes=np.zeros((n, 4), np.uint8),
                  timestamps=np.arange(n) * 0.5, landmarks=[Landmark(10, "door", "door")],
                  gnss=gnss)
    f = RouteFacts.from_route(route)
    assert f.length_m == pytest.approx(n - 1 - 1, abs=1.5)  # first/last fix ends at 1/49
    assert f.distance_m(10, 20) == pytest.approx(10.0, abs=0.5)
    f2 = RouteFacts.from_route(Route(name="r", manifest_sha256="x",
                                     codes=np.zeros((n, 4), np.uint8),
                                     timestamps=np.arange(n) * 0.5), frame_spacing_m=0.8)
    assert f2.distance_m(0, 10) == pytest.approx(8.0)
    # a receiver that held one fix (indoors, or lying still) gives no length, not "1 metre"
    still = [GnssFix(48.0 + 1e-9 * (i % 2), 11.0) for i in range(n)]
    held = RouteFacts.from_route(Route(name="r", manifest_sha256="x", codes=np.zeros((n, 4), np.uint8),
                                       timestamps=np.arange(n) * 0.5, gnss=still))
    assert held.length_m is None and held.distance_m(0, 10) is None
    start = CuePolicy(held, PolicySettings()).start(0.0)[0].text
    assert "metre" not in start, start
    moved = RouteFacts.from_route(route, frame_spacing_m=None)
    assert "about 50 metres" in CuePolicy(moved, PolicySettings()).start(0.0)[0].text
    with pytest.raises(RouteFileError, match="landmark 'gate' at frame 70"):
        RouteFacts(name="r", n_frames=n, landmarks=(Landmark(70, "gate", "gate"),))
    with pytest.raises(ConfigError, match="verbosity"):
        PolicySettings(verbosity="chatty")


@pytest.mark.parametrize("n_bad, conf, flips", [(4, 0.0, False), (5, 0.0, True),
                                                (12, 0.3, False)])
def test_off_route_threshold_is_a_sustained_run(n_bad, conf, flips):
    """Real matchers reject a few frames in a row while truly on route (docs/guidance.md:
    "longest run of rejections while truly on route"), and often answer the right place
    with low confidence: a low-confidence match consistent with the track is neutral,
    never evidence of leaving. "Off route" takes ``off_route_frames`` = 5 rejections."""
    assert PolicySettings().off_route_frames == 5
    stream = clean_walk()
    for q in range(40, 40 + n_bad):
        stream[q] = off(q) if conf == 0.0 else on(q, q, conf=conf)
    kinds = [k for _, k, _ in run(CuePolicy(facts()), stream)]
    assert (CueKind.OFF_ROUTE in kinds) is flips
    assert (CueKind.BACK_ON_ROUTE in kinds) is flips


def unsure(q: int, novelty: float) -> MatchResult:
    """The matcher's cheapest path is on the route, but not where (no position)."""
    return MatchResult(q, None, 0.05, 0.4, q, timestamp=q * DT, unsure=True, novelty=novelty)


@pytest.mark.parametrize("novelty, flips", [(0.05, False), (0.45, False), (0.6, True), (1.0, True)])
def test_standing_still_is_not_leaving(novelty, flips):
    """A walker waiting at a crossing repeats one view: the matcher cannot tell standing
    from walking on without new evidence and grows unsure. Twelve such frames are not
    "off route" (and so no "back on route" when the walk goes on); twelve unsure
    frames whose views change are (``repeat_novelty`` 0.5)."""
    assert PolicySettings().repeat_novelty == 0.5
    stream = clean_walk()
    for q in range(40, 52):
        stream[q] = unsure(q, novelty)
    kinds = [k for _, k, _ in run(CuePolicy(facts()), stream)]
    assert (CueKind.OFF_ROUTE in kinds) is flips
    assert (CueKind.BACK_ON_ROUTE in kinds) is flips


def test_a_repeated_view_the_matcher_places_off_route_still_counts():
    """Only an unsure answer is neutral: a repeated view whose cheapest path goes off
    the route (a walker who stopped after leaving it) still counts against the track."""
    stream = clean_walk()
    for q in range(40, 52):
        stream[q] = MatchResult(q, None, 0.6, -0.1, None, timestamp=q * DT, novelty=0.0)
    kinds = [k for _, k, _ in run(CuePolicy(facts()), stream)]
    assert CueKind.OFF_ROUTE in kinds


def test_stuck_matcher_position_stays_within_tolerance():
    """A matcher that sticks on one route frame while the walker moves on (seen on
    Gardens Point): the stated position follows the walker's pace, not the stuck frame,
    and is within +-2 frames of the truth."""
    stream = [on(q, q) for q in range(20)] + [on(q, 19) for q in range(20, 24)]
    p = CuePolicy(facts())
    run(p, stream)
    assert abs(p.position_at(23 * DT) - 23) <= 2
    text = p.where_am_i(23 * DT)[0].text
    assert text.startswith("About 2") and text != "About 19 percent along."
    run(p, [on(q, q) for q in range(24, 40)])
    assert p.where_am_i(39 * DT)[0].text.startswith("About 39 percent along.")


def test_wildly_jumping_matches_state_no_position():
    """Confident but mutually inconsistent matches (a matcher that does not know):
    never a position claim, and where-am-I stays uncertain."""
    rng = np.random.default_rng(11)
    stream = [on(q, int(rng.integers(0, N))) for q in range(40)]
    p = CuePolicy(facts())
    cues = run(p, stream)
    assert [t for _, _, t in cues] == ["Route not found yet."]
    assert p.where_am_i(40 * DT)[0].text == "Position uncertain."


def test_walking_off_the_end_after_arrival():
    """Past the end of the route only leaving it is news: one "Off route.", then quiet."""
    stream = clean_walk() + [off(q) for q in range(N, N + 80)]
    stream += [on(q, N - 1) for q in range(N + 80, N + 90)]
    cues = run(CuePolicy(facts()), stream)
    after = [(k, t) for q, k, t in cues if q >= N]
    assert after == [(CueKind.OFF_ROUTE, "Off route. Last on route after crossing.")]
    assert [k for _, k, _ in cues].count(CueKind.ARRIVED) == 1


def test_policy_is_deterministic():
    stream = clean_walk()
    stream[40:55] = [off(q) for q in range(40, 55)]
    p1, p2 = CuePolicy(facts()), CuePolicy(facts())
    a = [c for m in stream for c in p1.update(m)]
    b = [c for m in stream for c in p2.update(m)]
    assert a == b and len(a) > 3


def test_gap_in_support_then_resume_is_not_off_route():
    """A stretch of low-confidence answers then a few rejections (the night matcher on
    Gardens Point), then confident matches again further along: no "off route"; the
    position is re-acquired from the new run and the next landmark is announced."""
    stream = [on(q, q) for q in range(31)]
    stream += [on(q, q, conf=0.2) for q in range(31, 41)]  # neutral, 4.5 s
    stream += [off(q) for q in range(41, 45)]  # 4 against: below the threshold
    stream += [on(q, q) for q in range(45, 70)]
    p = CuePolicy(facts())
    cues = run(p, stream)
    kinds = [k for _, k, _ in cues]
    assert CueKind.OFF_ROUTE not in kinds and CueKind.BACK_ON_ROUTE not in kinds
    assert ("Reached crossing." in [t for _, _, t in cues])
    assert abs(p.position - 69) <= 1


def _rejoin_stream(recent_on_rejoin: bool, conf: float = 0.9, pace: int = 1):
    """Walk 0..40 on route, 15 frames rejected, then rejoin at route frame 45 (pace
    route frames per query frame). With ``recent_on_rejoin`` each rejoining answer
    carries the window solution for the last 10 frames, as the online flow matcher
    reports it (``MatchResult.recent``): seen from the rejoining, the four rejected
    frames before it were on the route already."""
    stream = [on(q, q) for q in range(41)] + [off(q) for q in range(41, 56)]

    def at(q: int) -> int | None:
        return 45 + pace * (q - 56) if q >= 52 else None

    for q in range(56, 75):
        recent = tuple(at(q - b) for b in range(9, -1, -1)) if recent_on_rejoin else ()
        stream.append(MatchResult(q, at(q), conf, 0.5, at(q), timestamp=q * DT, recent=recent))
    return stream


def _first(cues, kind):
    return next((q for q, k, _ in cues if k is kind), None)


def test_window_solution_rejoins_sooner_only_when_confident():
    """The matcher's path revises the frames before a rejoining at once: the policy
    counts them towards "back on route" (here on the first rejoining frame, 4 frames
    sooner), but only when the
    newest answer has ``path_min_confidence``."""
    plain = _first(run(CuePolicy(facts()), _rejoin_stream(False)), CueKind.BACK_ON_ROUTE)
    with_path = _first(run(CuePolicy(facts()), _rejoin_stream(True)), CueKind.BACK_ON_ROUTE)
    assert plain == 56 + PolicySettings().back_on_frames - 1
    assert with_path == 56
    weak = _first(run(CuePolicy(facts()), _rejoin_stream(True, conf=0.6)), CueKind.BACK_ON_ROUTE)
    assert weak == plain
    off_setting = CuePolicy(facts(), PolicySettings(path_evidence=False))
    assert _first(run(off_setting, _rejoin_stream(True)), CueKind.BACK_ON_ROUTE) == plain


def test_rejoining_needs_forward_motion():
    """A confident run stuck on one route frame after leaving the route is what a
    sequence matcher does on a look-alike stretch (Nordland); whoever rejoins has just
    walked onto the route, so "back on route" waits for the run to move."""
    stuck = _rejoin_stream(False, pace=0)
    cues = run(CuePolicy(facts()), stuck)
    assert _first(cues, CueKind.BACK_ON_ROUTE) is None
    assert _first(run(CuePolicy(facts(), PolicySettings(min_rejoin_pace=0.0)), stuck),
                  CueKind.BACK_ON_ROUTE) is not None


def test_where_am_i_while_the_route_reappears_is_uncertain():
    """Off route, but confident route matches are arriving: "Off route." may already
    be old news, so the answer claims nothing until "back on route" is said."""
    p = CuePolicy(facts())
    stream = _rejoin_stream(False)
    run(p, stream[:58])  # off route, then two rejoining matches
    assert p.state == "off"
    assert [c.text for c in p.where_am_i(58 * DT)] == ["Position uncertain."]
    p2 = CuePolicy(facts())
    run(p2, stream[:56])
    assert p2.where_am_i(56 * DT)[0].text.startswith("Off route.")


def test_wrong_route_is_said_again_with_growing_intervals():
    """Never localized: "Route not found yet." at 10 frames, then after 30 s, 60 s, 120 s
    (doubling), and once "This may be the wrong route." after 90 s (issue 12.4)."""
    s = PolicySettings()
    p = CuePolicy(facts(), s)
    stream = [MatchResult(q, None, 0.0, -0.1, None, timestamp=q * 1.0) for q in range(400)]
    cues = [(m.timestamp, c.text) for m in stream for c in p.update(m)]
    assert cues == [(9.0, "Route not found yet."), (39.0, "Route not found yet."),
                    (90.0, "Route not found yet. This may be the wrong route."),
                    (210.0, "Route not found yet.")]


def test_missed_landmarks_are_named_after_rejoining_past_them():
    """A detour around the main door (frames 25..45 of the route not walked): back on
    route, the walker hears that the door was missed (issue 12.4)."""
    stream = [on(q, q) for q in range(20)]
    stream += [off(q) for q in range(20, 40)]  # 9 s off the route
    stream += [on(q, q + 6) for q in range(40, 60)]  # rejoins at route frame 46
    cues = run(CuePolicy(facts()), stream)
    texts = [t for _, _, t in cues]
    assert "Off route. Last on route 5 seconds ago." not in texts
    off_text = next(t for _, k, t in cues if k is CueKind.OFF_ROUTE)
    assert off_text == "Off route."  # 2.2 s after the last match, no landmark passed yet
    back = next(t for _, k, t in cues if k is CueKind.BACK_ON_ROUTE)
    assert back == "Back on route. Missed: main door."
    assert not any(t.startswith("Reached main door") for t in texts)


def test_off_route_says_how_long_ago_and_after_what():
    """Low-confidence answers for 10 s after the door, then rejections: "Off route."
    (12.6 s after the last confident match) says when the walk was last on the route,
    rounded to 5 s, and the last landmark passed."""
    stream = [on(q, q) for q in range(35)]
    stream += [on(q, q, conf=0.2) for q in range(35, 58)]  # neutral, 10 s
    stream += [off(q) for q in range(58, 70)]
    cues = run(CuePolicy(facts()), stream)
    off_text = next(t for _, k, t in cues if k is CueKind.OFF_ROUTE)
    assert off_text == "Off route. Last on route 15 seconds ago, after main door."


def test_after_arrival_guidance_resumes_on_a_new_walk_of_the_route():
    """After "Arrived." the walker goes off and walks the route again from the start:
    back on route, they hear where they are and the landmarks again (issue 11.6)."""
    stream = clean_walk() + [off(q) for q in range(N, N + 20)]
    stream += [on(q, q - (N + 20)) for q in range(N + 20, N + 70)]
    cues = run(CuePolicy(facts()), stream)
    after = [(k, t) for q, k, t in cues if q >= N]
    assert after[0] == (CueKind.OFF_ROUTE, "Off route. Last on route after crossing.")
    assert (CueKind.BACK_ON_ROUTE, "Back on route.") in after
    assert any(k is CueKind.INFO and t.startswith("Not at the end: about") for k, t in after)
    assert (CueKind.LANDMARK_REACHED, "Reached main door.") in after


def test_landmark_ahead_carries_a_deadline_before_it_is_reached():
    p = CuePolicy(facts())
    ahead = [c for m in clean_walk() for c in p.update(m) if c.kind is CueKind.LANDMARK_AHEAD]
    reached_gap = PolicySettings().reached_gap_s
    for c in ahead:
        lm_frame = 30 if "door" in c.text else 60
        assert c.deadline == pytest.approx(lm_frame * DT - reached_gap, abs=DT)


def test_a_walker_the_imu_says_stands_is_held_on_the_route_for_a_bounded_time():
    """On route to frame 20, then standing (``MatchResult.standing``) while the view is
    blocked: the frames against the track are neutral for ``imu_hold_s``, "where am I?"
    does not reckon the walker on past where they stopped, and after the bound (or
    without the IMU's verdict) the same frames say "off route"."""
    def stream(standing: bool | None):
        walk = [on(q, q) for q in range(21)]
        return walk + [MatchResult(q, None, 0.0, -0.1, None, timestamp=q * DT, standing=standing)
                       for q in range(21, 61)]

    def off_at(settings: PolicySettings, standing: bool | None):
        cues = run(CuePolicy(facts(), settings), stream(standing))
        return [q for q, k, _ in cues if k is CueKind.OFF_ROUTE]

    assert off_at(PolicySettings(), None) == [25]  # off_route_frames after the track's end
    assert off_at(PolicySettings(), False) == [25]
    assert off_at(PolicySettings(), True) == []
    # the bound: 40 frames x 0.45 s = 18 s of standing; a 5 s hold lets it count after it
    assert off_at(PolicySettings(imu_hold_s=5.0), True) == [21 + int(5.0 / DT) + 5]
    assert off_at(PolicySettings(imu_hold_s=0.0), True) == [25]

    def where(standing: bool | None) -> str:
        p = CuePolicy(facts(), PolicySettings())
        run(p, stream(standing)[:22])  # one frame into the stop
        return p.where_am_i(21 * DT + 2.0)[0].text  # asked 2 s later

    assert where(True) == CuePolicy(facts(), PolicySettings())._position_words(21)  # stopped at 21 * DT
    assert where(True) != where(None)  # the camera alone reckons the walker on
