"""The two additions to the paper's sliding window: a window that remembers where the
walk was, and a route time axis with unrecorded columns where the recording has gaps."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.match import FlowParams, make_matcher
from intoer_app.match.flow import motion_step_cost, solve_dp_paces, solve_ortools
from intoer_app.match.online import OnlineFlowMatcher, RECENT_ROWS
from intoer_app.match.route_axis import RouteAxis
from intoer_app.match.similarity import route_stats


def smooth_walk(rng, m, d=1024):
    x = rng.normal(size=(m + 2, d)).astype(np.float32)
    return (x[:-2] + x[1:-1] + x[2:]) + 5.0  # neighbours alike, far frames independent


# ------------------------------------------------------------------ seeded first row
def test_seeded_dp_equals_seeded_ortools_and_a_free_start_is_the_paper():
    """Start costs on the first row are source-edge costs in the flow graph: the DP and
    OR-Tools find the same optimum with them, and zero seeds change nothing."""
    rng = np.random.default_rng(4)
    step = motion_step_cost(4, 0.2)
    for _ in range(12):
        t, n = int(rng.integers(2, 9)), int(rng.integers(4, 30))
        cost = rng.random((t, n)) * 1.2
        sm, sh = rng.integers(0, 2000, n), rng.integers(0, 2000, n)
        dp = solve_dp_paces(cost, 0.9, 4, 1000, [step], 0.3, None, (sm[None], sh[None]))
        ot = solve_ortools(cost, 0.9, 4, 1, 1000, step, 0.3, (sm, sh))
        assert dp.path.cost == ot.cost
        zero = (np.zeros((1, n), np.int64),) * 2
        free = solve_dp_paces(cost, 0.9, 4, 1000, [step], 0.3)
        assert solve_dp_paces(cost, 0.9, 4, 1000, [step], 0.3, None, zero).path.rows() == free.path.rows()


def test_a_seed_pulls_an_ambiguous_window_to_where_the_walk_was():
    """Two equally good diagonals: a free start picks either, a seed that says "the walk
    was on the second one" picks that one."""
    t, n = 6, 40
    cost = np.ones((t, n))
    for i in range(t):
        cost[i, 5 + i] = cost[i, 25 + i] = 0.3
    sm = np.full(n, 3000, np.int64)
    sm[24:27] = 0
    sh = np.full(n, 3000, np.int64)
    path = solve_dp_paces(cost, 0.9, 4, 1000, [motion_step_cost(4, 0.2)], 0.3, None,
                          (sm[None], sh[None])).path
    assert path.columns[0] == 25 and path.matched.all()


def test_window_memory_relocalizes_after_a_jump_at_a_bounded_price():
    """The walker jumps back 50 frames (the cap is the price of "anywhere else"): the
    memoryful matcher still finds the new place within a couple of windows."""
    rng = np.random.default_rng(2)
    route = smooth_walk(rng, 120)
    idx = np.r_[np.arange(10, 90), np.arange(40, 100)]
    query = route[idx] + 2.0 + 0.6 * rng.normal(size=(idx.size, route.shape[1])).astype(np.float32)
    m, s = route_stats(route)
    res = make_matcher("online", route, m, s, FlowParams()).run(query)
    after = [(r.route_index, int(t)) for r, t in zip(res[80:], idx[80:])]
    good = [ri is not None and abs(ri - t) <= 2 for ri, t in after]
    first = next(i for i in range(len(good)) if all(good[i:i + 10]))
    assert first <= 2 * FlowParams().window
    assert all(good[first:])


def test_recent_is_the_window_solution_for_the_newest_frames():
    rng = np.random.default_rng(1)
    route = smooth_walk(rng, 80)
    query = route[10:60] + 2.0 + 0.6 * rng.normal(size=(50, route.shape[1])).astype(np.float32)
    m, s = route_stats(route)
    res = make_matcher("online", route, m, s, FlowParams()).run(query)
    for k, r in enumerate(res):
        assert len(r.recent) == min(k + 1, RECENT_ROWS)
        assert r.recent[-1] == r.route_index
    # a steady walk: the window solution is the walk itself, one frame per frame
    assert res[-1].recent == tuple(range(50, 60))


# ------------------------------------------------------------------ route time axis
def test_route_axis_puts_unrecorded_columns_into_gaps_only():
    ax = RouteAxis(7, np.array([0.0, 1.0, 2.0, 3.0, 10.0, 11.0, 12.0]))
    assert ax.frame_of.tolist() == [0, 1, 2, 3, -1, -1, -1, -1, -1, -1, 4, 5, 6]
    assert ax.route_index(4, True) is None and ax.route_index(10, True) == 4
    assert ax.route_index(10, False) is None
    assert RouteAxis(5, None).frame_of.tolist() == [0, 1, 2, 3, 4]
    jitter = RouteAxis(5, np.array([0.0, 0.1, 0.22, 0.3, 0.41]))  # live frame jitter
    assert not jitter.has_gaps
    assert not RouteAxis(4, np.zeros(4)).has_gaps  # no clock at all: left alone
    long = RouteAxis(4, np.array([0.0, 1.0, 2.0, 600.0]))  # 10 min away: a pause, mostly
    assert int((~long.real).sum()) == 60
    rows = ax.expand(np.zeros((2, 7), np.float32), 0.9)
    assert rows.shape == (2, 13) and np.all(rows[:, 4:10] == np.float32(0.9))
    h = ax.hidden_costs(0.9)
    assert np.all(h[ax.real] == 0.9) and np.all(h[~ax.real] > 2.0)


def test_a_cut_out_part_that_looks_like_what_follows_is_off_route_with_the_time_axis():
    """The route misses frames 30..59 (camera drop-out, or a part cut out as the
    Gardens Point detour walks do); the walker's frames there resemble the route after
    the cut (a long uniform facade). Without times the graph steps over the cut onto
    those look-alikes at once; with the recording's times it must cross 30 s of
    unrecorded route first and says "off route" meanwhile (it may reach the look-alikes
    early: at most 3 route frames per frame, or by relocalizing, at the bounded price
    ``relocalize_cost``, once they have been consistent for long enough)."""
    rng = np.random.default_rng(6)
    full = smooth_walk(rng, 100)
    kept = np.r_[np.arange(0, 30), np.arange(60, 100)]
    route = full[kept]
    q_idx = np.arange(0, 100)
    src = np.where((q_idx >= 30) & (q_idx < 60), q_idx + 30, q_idx)  # look-alikes of 60..89
    noise = np.where(((q_idx >= 30) & (q_idx < 60))[:, None], 1.6, 0.6)
    query = full[src] + 2.0 + noise * rng.normal(size=(100, full.shape[1])).astype(np.float32)
    m, s = route_stats(route)

    def answers(times):
        res = OnlineFlowMatcher(route, m, s, FlowParams(), route_times=times).run(query)
        return [None if r.route_index is None else int(kept[r.route_index]) for r in res]

    with_axis, without = answers(kept.astype(float)), answers(None)
    first = range(30, 40)  # the first 10 frames off the recorded route
    assert all(without[q] is not None for q in first)  # straight onto the look-alikes
    assert all(with_axis[q] is None for q in first)
    # before the cut and once the look-alikes have been walked past, the route is found
    for answers_ in (with_axis, without):
        assert all(a is not None and abs(a - q) <= 2 for q, a in enumerate(answers_) if q < 28 or q >= 76)


@pytest.mark.parametrize("kind", ["online", "offline"])
def test_unrecorded_columns_are_never_reported_as_positions(kind):
    rng = np.random.default_rng(8)
    route = smooth_walk(rng, 40)
    times = np.r_[np.arange(20), np.arange(20) + 40].astype(float)
    query = route + 2.0 + 0.6 * rng.normal(size=route.shape).astype(np.float32)
    m, s = route_stats(route)
    res = make_matcher(kind, route, m, s, FlowParams(), route_times=times).run(query)
    assert all(r.route_index is None or 0 <= r.route_index < 40 for r in res)
    # the walk is found on both sides of the hole (crossing it takes a few frames)
    answers = [r.route_index for r in res if r.route_index is not None]
    assert sum(j < 20 for j in answers) >= 10 and sum(j >= 20 for j in answers) >= 8
