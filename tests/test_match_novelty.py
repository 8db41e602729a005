"""A camera that does not move repeats one view: repeats are not new evidence."""

from __future__ import annotations

import numpy as np

from conftest import dataset, embedded, folder_images
from intoer_app.embed.embedder import Embedder
from intoer_app.match import FlowParams, make_matcher
from intoer_app.route.store import route_statistics
from intoer_app.match.similarity import discount_evidence, novelty, novelty_weights, route_stats, standing


def unit(v):
    return v / np.linalg.norm(v)


def test_novelty_is_one_for_a_new_view_and_zero_for_a_repeat():
    rng = np.random.default_rng(0)
    a, b = unit(rng.normal(size=64)), unit(rng.normal(size=64))
    assert novelty(None, a, 0.8) == 1.0
    assert novelty(a, a, 0.8) == 0.0
    assert novelty(a, b, 0.8) == 1.0  # unrelated frames: cosine about 0
    mid = unit(0.9 * a + np.sqrt(1 - 0.9**2) * unit(b - np.dot(a, b) * a))  # cosine 0.9
    assert abs(novelty(a, mid, 0.8) - 0.5) < 1e-6
    assert novelty(a, a, 1.0) == 1.0  # switched off
    assert list(novelty_weights(np.stack([a, a, b]), 0.8)) == [1.0, 0.0, 1.0]


def test_discounted_evidence_moves_towards_the_hidden_cost():
    row = np.array([0.5, 0.9, 1.3], np.float32)
    assert np.allclose(discount_evidence(row, 0.9, 1.0), row)
    assert np.allclose(discount_evidence(row, 0.9, 0.0), 0.9)
    assert np.allclose(discount_evidence(row, 0.9, 0.5), [0.7, 0.9, 1.1])
    rows = np.stack([row, row])
    assert np.allclose(discount_evidence(rows, 0.9, np.array([1.0, 0.0]))[1], 0.9)


def smooth_walk(rng, m, d=512):
    x = rng.normal(size=(m + 2, d)).astype(np.float32)
    return (x[:-2] + x[1:-1] + x[2:]) + 5.0


def walk_through_a_still_stretch(rng, route, frozen_at, still_frames, rejoin_at):
    """On the route for frames 0..14, then ``still_frames`` identical views that look
    like route frame ``frozen_at`` (a featureless stretch off the route), then back on
    the route at ``rejoin_at``."""
    noise = lambda: 0.9 * rng.normal(size=route.shape[1]).astype(np.float32)  # noqa: E731
    q = [route[i] + noise() for i in range(15)]
    still = 0.6 * route[frozen_at] + 0.4 * smooth_walk(rng, 1, route.shape[1])[0]
    q += [still + 0.05 * noise() for _ in range(still_frames)]
    q += [route[i] + noise() for i in range(rejoin_at, rejoin_at + 12)]
    return np.stack(q)


def test_a_still_stretch_does_not_hold_a_look_alike_past_the_rejoining():
    rng = np.random.default_rng(3)
    route = smooth_walk(rng, 60)
    m, s = route_stats(route)
    q = walk_through_a_still_stretch(rng, route, frozen_at=45, still_frames=25, rejoin_at=30)
    first_back = 15 + 25

    def answers(params):
        return [r.route_index for r in make_matcher("online", route, m, s, params).run(q)]

    shipped, counted = answers(FlowParams()), answers(FlowParams(still_cosine=1.0))
    def late(a):
        """Frames after the rejoining until the first right answer (len(a) = never)."""
        right = [i for i in range(first_back, len(a))
                 if a[i] is not None and abs(a[i] - (30 + i - first_back)) <= 2]
        return (right[0] if right else len(a)) - first_back

    assert late(shipped) <= 3
    assert late(counted) > 6  # every repeat counted: the look-alike holds on
    assert 45 in counted and 45 not in shipped


def test_a_stop_on_the_route_is_held_where_it_is():
    rng = np.random.default_rng(5)
    route = smooth_walk(rng, 40)
    m, s = route_stats(route)
    noise = lambda k=0.9: k * rng.normal(size=route.shape[1]).astype(np.float32)  # noqa: E731
    view = route[15] + noise()
    q = np.stack([route[i] + noise() for i in range(16)] + [view + noise(0.05) for _ in range(8)]
                 + [route[i] + noise() for i in range(16, 30)])
    res = make_matcher("online", route, m, s, FlowParams()).run(q)
    during = [r.route_index for r in res[16:24]]
    # held (or "not sure"), never walked on along the route: walking on at the slowest
    # pace would reach 19 by the end of the stop; the route's sub-frame columns may
    # answer the neighbouring frame, and a frame either side is within any tolerance
    assert all(j is None or abs(j - 15) <= 2 for j in during), during
    assert during[-1] is None or during[-1] <= 17, during
    assert sum(j is not None for j in during) >= 5, during
    assert res[-1].route_index is not None and abs(res[-1].route_index - 29) <= 2
    # the stop's repeated views bring almost no new evidence, and a stop answered
    # without a position is "unsure" (on the route, not where), not "off route", which
    # the cue policy does not count against the track (PolicySettings.repeat_novelty)
    assert all(r.novelty < 0.1 for r in res[17:24]), [r.novelty for r in res[16:24]]
    assert all(r.novelty == 1.0 for r in res[25:]), [r.novelty for r in res[25:]]
    unplaced = [r for r in res[16:24] if r.route_index is None]
    assert unplaced and all(r.unsure for r in unplaced)  # the stop's last frames
    assert not any(r.unsure for r in res if r.route_index is not None)


def test_per_row_motion_prior_gives_the_same_optimum_in_dp_and_ortools():
    """Rows that repeat their view carry the stand-still prior: the DP and the OR-Tools
    graph take per-row step costs and agree on every window."""
    from intoer_app.match.offline import solve_window

    rng = np.random.default_rng(11)
    for _ in range(8):
        t, n = int(rng.integers(3, 9)), int(rng.integers(5, 25))
        cost = rng.random((t, n)) * 1.2
        new = rng.choice([0.0, 0.3, 1.0], size=t)
        dp = solve_window(cost, 0.9, FlowParams(), None, new)[1]
        ot = solve_window(cost, 0.9, FlowParams(solver="ortools"), None, new)[1]
        assert dp.cost == ot.cost


def noisy(view, rng, k):
    return unit(view + k * rng.normal(size=view.size))


def test_standing_tells_a_camera_that_stands_from_one_whose_view_drifts():
    """A standing camera's views differ by its noise alone, so the view two baselines
    back differs no more than the one a baseline back; a camera moving over featureless
    ground sees the same small change grow with time."""
    rng = np.random.default_rng(7)
    view, heading = rng.normal(size=256), rng.normal(size=256)
    stand = [noisy(view, rng, 0.1) for _ in range(3)]
    assert standing(stand[2], stand[1], stand[0], 1.2)
    drift = [noisy(view + 0.15 * t * heading, rng, 0.05) for t in range(3)]
    assert float(np.dot(drift[2], drift[1])) > 0.9  # a repeated view by novelty's measure
    assert not standing(drift[2], drift[1], drift[0], 1.2)
    assert not standing(stand[2], stand[1], stand[0], 0.0)  # off
    assert not standing(stand[2], stand[1], None, 1.2)  # not two baselines of views yet


def test_standing_drift_holds_a_real_stop_that_the_shipped_prior_walks_on_through():
    """Gardens Point day_right on a day_left route, standing 12 frames at frame 40 (the
    frame repeated with sensor noise, sigma 2 grey levels, as the honest stop walks do):
    the shipped motion prior (``standing_drift`` off: its docstring says why) walks on
    through the stop, 6 frames by its end; with ``standing_drift`` 1.2 the stop is held
    where it is (ground truth: day_right frame i is day_left frame i, +-2)."""
    gp = dataset("gardens_point_walking")
    embedder = Embedder()
    route = embedded(embedder, folder_images(gp / "day_left", slice(100)))
    images = folder_images(gp / "day_right", slice(60))
    rng = np.random.default_rng(0)
    at, still = 40, 12
    stop = [np.clip(images[at] + rng.normal(0, 2, images[at].shape), 0, 255).astype(np.uint8) for _ in range(still)]
    walk = embedded(embedder, images[:at + 1] + stop + images[at + 1:])
    mean, std = route_statistics(route)

    def during(params):
        matcher = make_matcher("online", route, mean, std, params, route_times=np.arange(100.0))
        return [matcher.push(x, float(t)).route_index for t, x in enumerate(walk)][at:at + still + 1]

    held, shipped = during(FlowParams(standing_drift=1.2)), during(FlowParams())
    assert all(j is None or abs(j - at) <= 2 for j in held), held
    assert sum(j is not None for j in held) >= still - 2, held
    assert max(j for j in shipped if j is not None) >= at + 4, shipped


def test_a_board_that_keeps_every_2nd_frame_does_not_make_a_moving_train_stand():
    """Frames 2 s apart (a board that processes half of a 1 frame/s recording's rate):
    the views one and two baselines back must be two different frames, else every
    repeated-looking view of Nordland's snow passes for standing (25 of these 100
    answers changed when both were the previous frame). Moving all along, the walk
    gets the same answers with ``standing_drift`` as without."""
    nordland = dataset("nordland_seqslam_64x32")
    embedder = Embedder()
    route = embedded(embedder, folder_images(nordland / "summer", slice(200, 400)))
    walk = embedded(embedder, folder_images(nordland / "winter", slice(200, 400, 2)))
    mean, std = route_statistics(route)

    def answers(params):
        matcher = make_matcher("online", route, mean, std, params, route_times=np.arange(200.0))
        return [matcher.push(x, 2.0 * t).route_index for t, x in enumerate(walk)]

    assert answers(FlowParams(standing_drift=1.2)) == answers(FlowParams())
