"""The OR-Tools min-cost flow over the paper's graph vs. brute force and the DP."""

import itertools

import numpy as np
import pytest

from intoer_app.match.flow import (
    best_over_paces,
    integer_costs,
    motion_step_cost,
    solve_dp,
    solve_dp_paces,
    solve_ortools,
)


def brute_force(match_cost, c, k_plus_1, scale=1000, step=None, switch=0.0):
    """Cheapest cost over every path: start column, per row matched/hidden, steps 0..k."""
    mi, hi = integer_costs(match_cost, c, scale)
    t, n = mi.shape
    best = None
    for j0 in range(n):
        for steps in itertools.product(range(k_plus_1), repeat=t - 1):
            cols = j0 + np.concatenate([[0], np.cumsum(steps)]).astype(int)
            if cols[-1] >= n:
                continue
            for states in itertools.product((True, False), repeat=t):
                cost = sum(int(mi[i, j]) if m else int(hi[i, j]) for i, (j, m) in enumerate(zip(cols, states)))
                for i, s in enumerate(steps):
                    if step is not None and states[i] and states[i + 1]:
                        cost += int(round(step[s] * scale))
                    if states[i] != states[i + 1]:
                        cost += int(round(switch * scale))
                best = cost if best is None else min(best, cost)
    return best


def brute_force_path_cost(path, match_cost, c, step, switch, scale=1000):
    mi, hi = integer_costs(match_cost, c, scale)
    rows = path.rows()
    cost = sum(int(mi[i, j]) if m else int(hi[i, j]) for i, (j, m) in enumerate(rows))
    for (j0, m0), (j1, m1) in zip(rows, rows[1:]):
        assert 0 <= j1 - j0 < len(step)
        cost += int(round(step[j1 - j0] * scale)) if (m0 and m1) else 0
        cost += int(round(switch * scale)) if m0 != m1 else 0
    return cost


def path_cost(path, match_cost, c, scale=1000):
    mi, hi = integer_costs(match_cost, c, scale)
    return sum(int(mi[i, j]) if m else int(hi[i, j]) for i, (j, m) in enumerate(path.rows()))


@pytest.mark.parametrize("seed,t,n,k1,c", [(0, 3, 5, 2, 0.5), (1, 4, 5, 3, 0.4), (2, 4, 6, 2, 0.6),
                                          (3, 3, 7, 4, 0.3), (4, 5, 4, 2, 0.5), (5, 2, 6, 1, 0.5)])
def test_ortools_equals_exhaustive_enumeration(seed, t, n, k1, c):
    cost = np.random.default_rng(seed).random((t, n))
    best = brute_force(cost, c, k1)
    path = solve_ortools(cost, c, k1)
    assert path.cost == best
    assert path_cost(path, cost, c) == best  # the reported path really costs that
    steps = np.diff(path.columns)
    assert np.all((steps >= 0) & (steps < k1))
    assert solve_dp(cost, c, k1).path.cost == best


@pytest.mark.parametrize("seed,switch", [(0, 0.0), (1, 0.1), (2, 0.3), (3, 0.05)])
def test_ortools_with_motion_and_switch_costs_equals_exhaustive_enumeration(seed, switch):
    cost = np.random.default_rng(seed + 20).random((4, 6))
    step = motion_step_cost(3, 0.15)
    best = brute_force(cost, 0.5, 3, step=step, switch=switch)
    p = solve_ortools(cost, 0.5, 3, step_cost=step, switch_cost=switch)
    assert p.cost == best
    dp = solve_dp(cost, 0.5, 3, step_cost=step, switch_cost=switch).path
    assert dp.cost == best
    # the DP's back-tracked path really costs its optimum
    assert brute_force_path_cost(dp, cost, 0.5, step, switch) == best


def test_negative_costs_are_handled_by_the_row_shift():
    cost = np.random.default_rng(7).normal(size=(4, 5))
    assert solve_ortools(cost, -0.3, 3).cost == brute_force(cost, -0.3, 3)


def test_dp_equals_ortools_on_larger_graphs():
    rng = np.random.default_rng(11)
    for t, n in [(10, 60), (15, 200)]:
        cost = rng.random((t, n)) * 1.2
        assert solve_dp(cost, 0.9, 4).path.cost == solve_ortools(cost, 0.9, 4).cost


def test_flow_above_one_unit_still_solves():
    cost = np.random.default_rng(3).random((6, 20))
    p1, p2 = solve_ortools(cost, 0.5, 4, f=1), solve_ortools(cost, 0.5, 4, f=2)
    assert p2.cost >= p1.cost  # two units can never be cheaper than one
    assert len(p2.columns) == 6


def test_follows_planted_diagonal_and_leaves_it_where_it_is_absent():
    rng = np.random.default_rng(5)
    t, n = 40, 80
    cost = 0.9 + 0.1 * rng.random((t, n))  # noise around "unrelated" (d ~ 1)
    truth = 10 + np.arange(t)
    on = np.ones(t, bool)
    on[15:25] = False  # the walk leaves the route for 10 frames
    cost[np.arange(t)[on], truth[on]] = 0.3
    path = solve_ortools(cost, 0.8, 4)
    assert np.array_equal(path.matched, on)
    assert np.array_equal(path.columns[on], truth[on])
    # and without a hidden option (c huge) every row is forced onto a match
    assert solve_ortools(cost, 5.0, 4).matched.all()


def test_vectorized_multi_pace_dp_equals_one_dp_per_pace():
    rng = np.random.default_rng(9)
    steps = [motion_step_cost(4, 0.2, v) for v in (0.5, 1.0, 1.5, 2.0)]
    offsets = [750, 0, 750, 750]
    for _ in range(20):
        t, n = rng.integers(2, 12), rng.integers(3, 40)
        cost = rng.random((t, n)) * 1.2
        a = best_over_paces([solve_dp(cost, 0.9, 4, 1000, sc, 0.3) for sc in steps], offsets)
        b = solve_dp_paces(cost, 0.9, 4, 1000, steps, 0.3, offsets)
        assert np.array_equal(a.best_m, b.best_m) and np.array_equal(a.best_h, b.best_h)
        assert a.path.rows() == b.path.rows() and a.path.cost == b.path.cost
    # and a single pace equals brute force
    cost = rng.random((4, 6))
    assert solve_dp_paces(cost, 0.5, 3, 1000, [motion_step_cost(3, 0.15)], 0.1).path.cost == brute_force(
        cost, 0.5, 3, step=motion_step_cost(3, 0.15), switch=0.1)


def test_a_pedestrian_stop_stays_put_with_the_shipped_motion_prior():
    """A walker who stops for 6 frames at route frame 15 (its frames match it best, the
    next frames only a little worse) is answered at 15 through the stop, not walked on
    at pace 0.5 (which charging the pace-0.5 hypothesis for standing still did)."""
    from intoer_app.match.offline import solve_window
    from intoer_app.match.params import FlowParams

    t, n = 24, 40
    cols = np.r_[np.arange(18) - 2, [15] * 6]  # walking at the recorded pace, then a stop
    cols[:3] = [0, 0, 0]
    cost = np.full((t, n), 1.0)
    for i, j in enumerate(cols):
        cost[i, max(j - 3, 0):j + 4] = 0.75  # neighbours of the true frame look alike
        cost[i, j] = 0.60
    stop = solve_window(cost, 0.93, FlowParams())[1]
    assert list(stop.columns[-6:]) == [15] * 6 and stop.matched.all()
