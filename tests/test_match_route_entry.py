"""The entry prior: a walk that began away from the route is expected to join it at its
start; a walk that starts on the route is matched exactly as without it."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import dataset
from intoer_app.match import FlowParams
from intoer_app.match.flow import motion_step_cost, solve_dp_paces, solve_ortools
from intoer_app.match.online import OnlineFlowMatcher
from intoer_app.match.route_entry import FIX_CONFIDENCE, OFF_CONFIDENCE, RouteEntry
from intoer_app.match.similarity import route_stats


# ------------------------------------------------------------------ the state, alone
def entry(**kw) -> RouteEntry:
    return RouteEntry(**{"entry_prior": 0.5, "entry_free": 10, "entry_after": 4, "window": 6, **kw})


def test_armed_only_by_a_run_of_confident_off_route_answers_before_any_fix():
    e = entry()
    for _ in range(3):
        e.observe(False, OFF_CONFIDENCE)
    e.observe(False, OFF_CONFIDENCE - 0.1)  # an unsure answer breaks the run
    for _ in range(3):
        e.observe(False, 0.9)
    assert e.costs(40) is None
    e.observe(False, 0.9)
    costs = e.costs(40)
    assert costs is not None and costs.shape == (40,)
    assert np.all(costs[:11] == 0.0) and costs[15] == pytest.approx(0.25) and np.all(costs[20:] == 0.5)


def test_a_walk_that_starts_on_the_route_never_arms_it():
    e = entry()
    e.observe(True, FIX_CONFIDENCE)  # first fix, wherever it is
    for _ in range(30):
        e.observe(False, 0.99)  # later leaving the route: rejoining may happen anywhere
    assert e.costs(40) is None


def test_the_prior_ends_one_window_after_the_first_fix_and_never_returns():
    e = entry()
    for _ in range(4):
        e.observe(False, 0.9)
    e.observe(True, FIX_CONFIDENCE - 0.05)  # not yet a fix
    assert e.costs(40) is not None
    e.observe(True, FIX_CONFIDENCE)
    for _ in range(5):
        assert e.costs(40) is not None
        e.observe(True, 0.9)
    e.observe(True, 0.9)
    assert e.costs(40) is None
    for _ in range(10):
        e.observe(False, 0.9)
    assert e.costs(40) is None


# ------------------------------------------------------------------ the graph
def test_entry_costs_dp_equals_ortools_and_zero_costs_change_nothing():
    """Joining costs sit on hidden->matching edges and on the free start's first-row
    matching nodes: the DP and OR-Tools agree with them, seeded or not."""
    rng = np.random.default_rng(11)
    step = motion_step_cost(4, 0.2)
    for trial in range(16):
        t, n = int(rng.integers(2, 9)), int(rng.integers(4, 30))
        cost = rng.random((t, n)) * 1.2
        join = rng.integers(0, 800, n)
        seeds = None if trial % 2 else (rng.integers(0, 2000, n), rng.integers(0, 2000, n))
        dp = solve_dp_paces(cost, 0.9, 4, 1000, [step], 0.3, None,
                            None if seeds is None else (seeds[0][None], seeds[1][None]), join)
        ot = solve_ortools(cost, 0.9, 4, 1, 1000, step, 0.3, seeds, join)
        assert dp.path.cost == ot.cost
        free = solve_dp_paces(cost, 0.9, 4, 1000, [step], 0.3)
        assert solve_dp_paces(cost, 0.9, 4, 1000, [step], 0.3, None, None,
                              np.zeros(n, np.int64)).path.rows() == free.path.rows()


def test_joining_far_along_costs_what_the_entry_says():
    """One good diagonal far along the route: without entry costs the path joins there,
    with a high enough cost there it stays off route."""
    t, n = 6, 40
    cost = np.ones((t, n))
    for i in range(t):
        cost[i, 25 + i] = 0.7
    step = [motion_step_cost(4, 0.2)]
    assert solve_dp_paces(cost, 0.9, 4, 1000, step, 0.1).path.matched.all()
    far = np.where(np.arange(n) > 10, 2000, 0)
    assert not solve_dp_paces(cost, 0.9, 4, 1000, step, 0.1, None, None, far).path.matched.any()


# ------------------------------------------------------------------ the matcher
def look_alike_route(rng, n=100, d=256):
    """A route whose frames 50..79 repeat frames 0..29 (a street that looks the same
    twice): only where the walk came from can tell them apart."""
    x = rng.normal(size=(n, d)).astype(np.float32)
    x[50:80] = x[0:30]
    return x


def walk_in_from_outside(rng, route, off=25, on=30, signal=0.55):
    d = route.shape[1]
    outside = rng.normal(size=(off, d)).astype(np.float32)
    inside = signal * route[:on] + rng.normal(size=(on, d)).astype(np.float32)
    return np.concatenate([outside, inside])


def first_confident(results, start):
    for r in results[start:]:
        if r.route_index is not None and r.confidence >= FIX_CONFIDENCE:
            return r.query_index, r.route_index
    return None


def test_a_walk_that_begins_off_the_route_is_found_at_the_start_not_at_its_look_alike():
    rng = np.random.default_rng(3)
    route = look_alike_route(rng)
    query = walk_in_from_outside(rng, route)
    mean, std = route_stats(route)
    p = FlowParams(c=0.8, fill_gaps=False)
    with_prior = OnlineFlowMatcher(route, mean, std, p).run(query)
    without = OnlineFlowMatcher(route, mean, std, p.with_(entry_prior=0.0)).run(query)
    assert with_prior[:10] == without[:10]  # the same until the walk has shown where it began
    q, j = first_confident(with_prior, 25)
    assert abs(j - (q - 25)) <= 2  # at the start's track, within 2 frames
    # every confident answer in the walk is on the true track, none on the look-alike
    for r in with_prior[25:]:
        if r.route_index is not None and r.confidence >= 0.5:
            assert abs(r.route_index - (r.query_index - 25)) <= 2
    assert first_confident(without, 25) is None  # a free entry cannot tell the two apart


def test_a_walk_that_starts_on_the_route_mid_way_is_matched_exactly_as_without_the_prior():
    rng = np.random.default_rng(5)
    route = look_alike_route(rng)
    d = route.shape[1]
    query = 0.8 * route[82:100] + rng.normal(size=(18, d)).astype(np.float32)
    mean, std = route_stats(route)
    p = FlowParams(c=0.8, fill_gaps=False)
    assert OnlineFlowMatcher(route, mean, std, p).run(query) == \
        OnlineFlowMatcher(route, mean, std, p.with_(entry_prior=0.0)).run(query)


def test_real_night_walk_that_starts_before_the_route_is_found_sooner():
    """Gardens Point: route = day_left without its first 66 frames, walk = night_right
    from its start (it reaches the route at query 64). Shipped defaults: the first
    confident position comes at least 10 frames sooner than with a free entry, and every
    confident position is right."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.metrics import load_gt
    from test_match_real import _descs

    gp = dataset("gardens_point_walking")
    emb = Embedder()
    route = _descs(emb, gp / "day_left")[66:]
    query = _descs(emb, gp / "night_right")
    gt = load_gt(gp / "gt_aligned_pm2.csv").drop_db(0, 66, 200)
    mean, std = route_stats(route)
    times = np.arange(66, 200, dtype=np.float64)
    shipped = OnlineFlowMatcher(route, mean, std, FlowParams(), route_times=times).run(query)
    free = OnlineFlowMatcher(route, mean, std, FlowParams(entry_prior=0.0), route_times=times).run(query)
    for results in (shipped, free):
        for r in results:
            if r.route_index is not None and r.confidence >= FIX_CONFIDENCE:
                assert gt.lo[r.query_index] <= r.route_index <= gt.hi[r.query_index]
    q_shipped = first_confident(shipped, 0)[0]
    q_free = first_confident(free, 0)[0]
    assert q_shipped + 10 <= q_free
