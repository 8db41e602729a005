"""The off-route row kept as a step function, and the sparse matcher built on it.

``HiddenRow.step`` must give, column for column, what the dense recursion gives a hidden
node far from any matched track (``stream.window_min`` per pace, the hidden cost, the
pace take-over, the cap), and the sparse matcher (``candidates="auto"``) must answer as
stepping every column does, also on the walks the first sparse version got wrong: a walk
that begins before the route, and one that leaves the route and comes back.
"""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.match import FlowParams, make_matcher
from intoer_app.match.hidden_row import HiddenRow, _range_min, sorted_union
from intoer_app.match.stream import window_min


def _dense(row: HiddenRow) -> np.ndarray:
    return row.at(np.arange(row.n))


def _random_row(rng, n: int, paces: int) -> HiddenRow:
    starts = np.unique(np.concatenate([[0], rng.integers(1, n, rng.integers(0, 8))]))
    values = rng.integers(0, 40, (paces, starts.size))
    return HiddenRow(starts.astype(np.int64), values.astype(np.int64), n)


@pytest.mark.parametrize("seed", range(20))
def test_a_step_of_the_row_is_the_dense_recursion(seed):
    rng = np.random.default_rng(seed)
    n, paces, k = int(rng.integers(5, 80)), int(rng.integers(1, 4)), int(rng.integers(1, 12))
    row = _random_row(rng, n, paces)
    add = rng.integers(-5, 20, paces)
    switch = rng.integers(0, 10, (paces, paces))
    np.fill_diagonal(switch, 0)
    cap = int(rng.integers(10, 60))
    dense, _ = window_min(_dense(row), k)
    dense = dense + add[:, None]
    dense = (dense[:, None, :] + switch[:, :, None]).min(axis=0)
    dense = np.minimum(dense, cap)
    stepped = row.step(k, add, cap, switch)
    assert np.array_equal(_dense(stepped), dense)
    assert np.all(np.diff(stepped.starts) > 0) and stepped.starts[0] == 0


@pytest.mark.parametrize("seed", range(10))
def test_folding_columns_in_keeps_the_cheaper_cost_of_each(seed):
    rng = np.random.default_rng(100 + seed)
    n, paces = 60, 2
    row = _random_row(rng, n, paces)
    cols = np.unique(rng.integers(0, n, 15))
    vals = rng.integers(0, 40, (paces, cols.size))
    want = _dense(row).copy()
    want[:, cols] = np.minimum(want[:, cols], vals)
    assert np.array_equal(_dense(row.fold(cols, vals)), want)
    assert row.cheapest_column() in range(n) and row.min() == _dense(row).min()


@pytest.mark.parametrize("seed", range(10))
def test_range_minima_and_sorted_unions_are_the_plain_ones(seed):
    """The sparse table of minima gives each window's plain minimum (windows of one
    piece to many, any start), and the merged union of sorted arrays is np.unique's."""
    rng = np.random.default_rng(seed)
    p, s = int(rng.integers(1, 10)), int(rng.integers(1, 300))
    values = rng.integers(0, 1000, (p, s)).astype(np.int32)
    lo = rng.integers(0, s, 60)
    hi = np.minimum(lo + rng.integers(0, 45, 60), s - 1)
    want = np.stack([values[:, a:b + 1].min(axis=1) for a, b in zip(lo, hi)], axis=1)
    assert np.array_equal(_range_min(values, lo, hi), want)
    parts = [np.sort(rng.integers(0, 100, rng.integers(0, 30))) for _ in range(3)]
    assert np.array_equal(sorted_union(*parts), np.unique(np.concatenate(parts)))


def _route_and_walk(rng, n=400, dim=256):
    route = (np.cumsum(rng.normal(0, 1, (n, dim)), axis=0) * 0.3).astype(np.float32)
    return route, route.mean(0), route.std(0) + 1e-3


def _both(route, mean, std, query, times, **params):
    p = FlowParams(c=0.9, still_cosine=1.0, **params)  # a smooth synthetic: every frame counts
    every = make_matcher("online", route, mean, std, p.with_(candidates="all"),
                         route_times=np.arange(len(route), dtype=float))
    some = make_matcher("online", route, mean, std, p.with_(candidates="auto"),
                        route_times=np.arange(len(route), dtype=float))
    assert some._sparse and not every._sparse
    a = [every.push(q, t) for q, t in zip(query, times)]
    b = [some.push(q, t) for q, t in zip(query, times)]
    return a, b, some


def test_sparse_answers_a_walk_begun_before_the_route_as_every_column_does():
    rng = np.random.default_rng(7)
    route, mean, std = _route_and_walk(rng)
    before = rng.normal(0, 1, (60, route.shape[1])).astype(np.float32) * route.std(0) + mean
    truth = np.arange(0, 150)
    query = np.concatenate([before, route[truth] + rng.normal(0, 0.3, (truth.size, route.shape[1]))])
    a, b, some = _both(route, mean, std, query.astype(np.float32), np.arange(len(query), dtype=float))
    assert [r.route_index for r in a] == [r.route_index for r in b]
    # never more confident than the exact margins (a lower bound stands in for the
    # columns not stepped), and not far below them
    assert all(y.confidence <= x.confidence + 1e-9 for x, y in zip(a, b))
    assert max(x.confidence - y.confidence for x, y in zip(a, b)) < 0.25
    on = [r.route_index for r in b[60:]]
    assert sum(x is not None and abs(x - t) <= 2 for x, t in zip(on, truth)) >= 0.9 * truth.size
    assert some._state.m.shape[1] < some._sub.n_sub / 4  # it really steps few columns


SLOW, AWAY = 120, 25  # frames of the walk below at half pace, then off the route


def slow_detour_walk(rng):
    """A synthetic route, and a walk along it at half the recording's pace for ``SLOW``
    frames, ``AWAY`` frames off it, then back at the recording's pace."""
    route, mean, std = _route_and_walk(rng)
    away = rng.normal(0, 1, (AWAY, route.shape[1])).astype(np.float32) * route.std(0) + mean
    query = np.concatenate([route[np.repeat(np.arange(100, 100 + SLOW // 2), 2)], away, route[200:300]])
    return route, mean, std, (query + rng.normal(0, 0.3, query.shape)).astype(np.float32)


def test_sparse_answers_a_detour_and_a_slower_pace_as_every_column_does():
    route, mean, std, query = slow_detour_walk(np.random.default_rng(8))
    a, b, some = _both(route, mean, std, query, np.arange(len(query), dtype=float))
    assert [r.route_index for r in a] == [r.route_index for r in b]
    # the same recent paths, though the sparse rows keep pointers of kept positions only
    assert [r.recent for r in a] == [r.recent for r in b]
    assert any(p.slot is not None and p.s_m.shape[1] < p.cols.size for p in some._ptrs)
    off = [r.route_index for r in b[SLOW + 8:SLOW + AWAY]]
    assert off.count(None) >= len(off) - 2  # the detour is answered "off route"
