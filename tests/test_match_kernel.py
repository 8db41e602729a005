"""The compiled streaming step against the numpy one: same costs, advances, flags and
paces on every node, ties included (small integer costs make many), and the same
answers from the whole matcher on a real route."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.match import kernel, stream
from intoer_app.match.hidden_row import HiddenRow
from intoer_app.match.route_vectors import _float_dots, _top
from intoer_app.match.similarity import RunningStandardizer

needs_kernel = pytest.mark.skipif(not kernel.available(), reason="the compiled step was not built "
                                  "(no C compiler at install, or INTOER_KERNEL=numpy)")


def _row(rng, n_p, n, k, hi, with_big):
    m = rng.integers(0, hi, (n_p, n)).astype(np.int32)
    h = rng.integers(0, hi, (n_p, n)).astype(np.int32)
    if with_big:
        m[rng.random((n_p, n)) < 0.2] = stream.BIG
        h[rng.random((n_p, n)) < 0.1] = stream.BIG
    d = rng.integers(0, hi, n).astype(np.int32)
    if with_big:
        d[rng.random(n) < 0.2] = stream.BIG
    c = rng.integers(0, hi, n).astype(np.int32)
    sc = rng.integers(0, hi, (n_p, k)).astype(np.int32)
    entry = rng.integers(0, 3, n).astype(np.int32)
    pace_cost = rng.integers(0, 3, n_p).astype(np.int32)
    return m, h, d, c, sc, entry, pace_cost


def _pace_prices(rng, trial: int, n_p: int, hi: int) -> np.ndarray | None:
    """Prices of changing pace: none, any (a pass per pair of paces in C), or on a line
    like the shipped ``|dv| x price`` (the C loops' two sweeps; zero steps make ties)."""
    if trial % 3 == 0:
        return None
    if trial % 3 == 1:
        prices = rng.integers(0, hi, (n_p, n_p)).astype(np.int32)
        np.fill_diagonal(prices, 0)
        return prices
    at = np.concatenate([[0], np.cumsum(rng.integers(0, max(hi // 4, 2), n_p - 1))])
    return np.abs(at[:, None] - at[None, :]).astype(np.int32)


@needs_kernel
@pytest.mark.parametrize("n_p,n,k", [(1, 1, 1), (1, 7, 3), (2, 5, 9), (9, 60, 19), (16, 40, 4), (9, 3, 19)])
@pytest.mark.parametrize("hi,with_big", [(4, False), (50, True), (10_000, False)])
def test_compiled_step_equals_numpy(n_p, n, k, hi, with_big):
    rng = np.random.default_rng(n_p * 1000 + n * 10 + k + hi)
    for trial in range(20):
        m, h, d, c, sc, entry, pace_cost = _row(rng, n_p, n, k, hi, with_big)
        switch = int(rng.integers(0, hi))
        pace_switch = _pace_prices(rng, trial, n_p, hi)
        want = stream._step_columns(m.copy(), h.copy(), d, c, sc, switch, entry, pace_cost, pace_switch)
        got = kernel.step_columns(m.copy(), h.copy(), d, c, sc, switch, entry, pace_cost, pace_switch)
        for name, w, g in zip(("m", "h", "s_m", "s_h", "flags", "paces"), want, got):
            np.testing.assert_array_equal(g, w, err_msg=f"{name}, trial {trial}")


@needs_kernel
def test_compiled_step_refuses_what_it_cannot_hold():
    rng = np.random.default_rng(0)
    m, h, d, c, sc, entry, pace_cost = _row(rng, 17, 5, 3, 10, False)
    with pytest.raises(ValueError, match="out of its range"):
        kernel.step_columns(m, h, d, c, sc, 1, entry, pace_cost, None)
    m, h, d, c, sc, entry, pace_cost = _row(rng, 2, 5, 3, 10, False)
    with pytest.raises(ValueError, match="shapes"):
        kernel.step_columns(m, h, d[:4], c, sc, 1, entry, pace_cost, None)


@needs_kernel
def test_compiled_dot_product_of_codes_is_the_exact_integer_sum_and_checks_its_rows():
    rng = np.random.default_rng(3)
    rows = rng.integers(0, 256, (50, 8200)).astype(np.uint8)  # not a multiple of its blocks
    w = rng.integers(-32767, 32768, 8200).astype(np.int16)
    rows[0], w[:4096] = 255, -32767  # the largest sums a block may hold stay exact
    want = rows.astype(object) @ w.astype(object)  # Python integers: no rounding, no overflow
    assert np.array_equal(kernel.dot_u8(rows, None, w), want.astype(np.int64))
    np.testing.assert_allclose(_float_dots(rows, None, w), want.astype(np.float64), rtol=1e-6)  # numpy's
    at = np.array([49, 0, 7, 7])
    assert np.array_equal(kernel.dot_u8(rows, at, w), want[at].astype(np.int64))
    assert kernel.dot_u8(rows, np.zeros(0, np.int64), w).shape == (0,)
    with pytest.raises(IndexError, match="outside the route"):
        kernel.dot_u8(rows, np.array([50]), w)
    with pytest.raises(ValueError, match="shapes"):
        kernel.dot_u8(rows, None, w[:-1])
    with pytest.raises(ValueError, match="int16"):
        kernel.dot_u8(rows, None, w.astype(np.float32))


@needs_kernel
def test_compiled_index_search_keeps_the_numpy_ranking_ties_included():
    rng = np.random.default_rng(4)
    index = rng.integers(-127, 128, (3000, 128)).astype(np.int8)
    w = rng.integers(-32767, 32768, 128).astype(np.int16)
    index[[40, 900, 2999, 7]] = index[1234]  # five equal best rows: the earlier ones win
    w_big = np.where(index[1234] >= 0, 32767, -32767).astype(np.int16)
    for q in (w, w_big):
        sums = index.astype(np.int64) @ q.astype(np.int64)
        assert np.array_equal(kernel.dot_i8(index, q), sums)
        for k in (1, 3, 20):
            want = np.sort(np.argsort(-sums, kind="stable")[:k])
            assert np.array_equal(kernel.top_i8(index, q, k), want)
    assert np.array_equal(kernel.top_i8(index, w_big, 3), [7, 40, 900])
    assert np.array_equal(kernel.top_i8(index[:5], w, 20), np.arange(5))  # k above the route's length
    assert kernel.top_i8(index, w, 0).shape == (0,)
    with pytest.raises(ValueError, match="int8"):  # unsigned codes would wrap silently
        kernel.top_i8(index.view(np.uint8), w, 3)
    for _ in range(50):  # numpy's search (without the compiled loops) keeps the same rows
        small = rng.integers(-2, 3, (int(rng.integers(1, 300)), 4)).astype(np.int8)  # ties everywhere
        q = rng.integers(-2, 3, 4).astype(np.int16)
        k = int(rng.integers(0, 25))
        sums = small.astype(np.int64) @ q.astype(np.int64)
        assert np.array_equal(_top(sums.astype(np.float32), k), kernel.top_i8(small, q, k))


def _random_row(rng, n_p, n, hi):
    """A hidden row of a few random pieces (some neighbours equal, as after a fold)."""
    s = int(rng.integers(1, min(n, 40) + 1))
    starts = np.concatenate([[0], np.sort(rng.choice(np.arange(1, n), s - 1, replace=False))]) if s > 1 \
        else np.zeros(1, np.int64)
    values = rng.integers(0, hi, (n_p, starts.size)).astype(np.int32)
    return HiddenRow(starts.astype(np.int64), values, n)


def _same_row(a: HiddenRow, b: HiddenRow) -> None:
    np.testing.assert_array_equal(a.starts, b.starts)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.starts.dtype == b.starts.dtype and a.values.dtype == b.values.dtype and a.n == b.n


@needs_kernel
@pytest.mark.parametrize("n_p,n,hi", [(1, 5, 3), (2, 60, 5), (9, 300, 40), (9, 2000, 5000)])
def test_compiled_off_route_row_equals_numpy(n_p, n, hi, monkeypatch):
    rng = np.random.default_rng(n_p + n + hi)
    for trial in range(25):
        row = _random_row(rng, n_p, n, hi)
        k = int(rng.integers(1, 25))
        add = rng.integers(-hi, hi, n_p).astype(np.int32)
        cap = None if trial % 2 else int(rng.integers(0, hi))
        switch = _pace_prices(rng, trial, n_p, hi)
        cols = np.sort(rng.choice(n, int(rng.integers(1, min(n, 50) + 1)), replace=False)).astype(np.int64)
        cols[rng.random(cols.size) < 0.2] = -1  # a layout's blockers
        vals = rng.integers(0, hi, (n_p, cols.size)).astype(np.int32)
        h = rng.integers(0, 2 * hi, (n_p, cols.size)).astype(np.int32)
        h[:, cols < 0] = stream.BIG + int(rng.integers(0, 3))  # a blocker may sit above BIG
        flags = rng.integers(0, 8, (n_p, cols.size)).astype(np.uint8)
        where = None if trial % 4 == 1 else rng.random(cols.size) < 0.8

        def run():
            out = (row.step(k, add, cap, switch), row.fold(cols, vals, where), h.copy(), flags.copy())
            row.offer(cols, out[2], out[3], stream.JUMP_H)
            return out

        got = run()
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = run()
        _same_row(got[0], want[0])
        _same_row(got[1], want[1])
        np.testing.assert_array_equal(got[2], want[2])
        np.testing.assert_array_equal(got[3], want[3])
    assert row.fold(cols[:0], vals[:, :0], None) is row  # nothing to fold in: the row itself


def test_the_sparse_matcher_answers_the_same_with_and_without_the_compiled_parts(monkeypatch):
    """End to end, every compiled part at once (step, off-route row, gather), on a walk
    that slows down, leaves the route and comes back: the same answers, confidences and
    recent paths as the numpy matcher."""
    if not kernel.available():
        pytest.skip("the compiled step was not built")
    from intoer_app.match import FlowParams, make_matcher
    from test_match_hidden_row import slow_detour_walk

    route, mean, std, query = slow_detour_walk(np.random.default_rng(8))
    params = FlowParams(c=0.9, still_cosine=1.0)
    times = np.arange(len(route), dtype=float)

    def walk():
        m = make_matcher("online", route, mean, std, params, route_times=times)
        assert m._sparse
        return [(r.route_index, r.confidence, r.recent) for r in (m.push(q, float(t)) for t, q in enumerate(query))]

    compiled = walk()
    monkeypatch.setattr(kernel, "available", lambda: False)
    assert walk() == compiled
    assert sum(r[0] is None for r in compiled) >= 20  # the detour is there to be answered


@needs_kernel
@pytest.mark.parametrize("n0,dim", [(10.0, 8192), (0.0, 9), (2.5, 1)])
def test_compiled_query_statistics_are_numpys_to_the_bit(n0, dim, monkeypatch):
    """``RunningStandardizer.push`` through the C pass against numpy's stats, standardize
    and update: the same standardized frame and the same Welford state, frame after frame
    (a near-zero std hits the floor, the first frame uses the prior alone)."""
    rng = np.random.default_rng(int(n0 * 10) + dim)
    mean, std = rng.normal(0, 1, dim).astype(np.float32), rng.uniform(0.1, 2.0, dim).astype(np.float32)
    std[0] = 1e-9
    compiled, plain = RunningStandardizer(mean, std, n0), RunningStandardizer(mean, std, n0)
    for t in range(40):
        x = (rng.normal(1.0, 3.0, dim) * rng.uniform(0.1, 10.0)).astype(np.float32)
        got = compiled.push(x)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = plain.push(x)
        np.testing.assert_array_equal(got, want, err_msg=f"frame {t}")
        np.testing.assert_array_equal(compiled._mean, plain._mean)
        np.testing.assert_array_equal(compiled._m2, plain._m2)
    assert compiled.n == plain.n == 40


@needs_kernel
def test_compiled_layout_is_numpys(monkeypatch):
    """``online.spans_layout`` with the compiled join against numpy's, on spans that
    overlap, nest, lie less than / exactly / more than k apart, and reach past the route
    or are empty; and every column of every span is in the layout, with k blockers
    between runs."""
    from intoer_app.match.online import spans_layout

    rng = np.random.default_rng(5)
    for trial in range(200):
        n, k = int(rng.integers(1, 400)), int(rng.integers(1, 25))
        count = int(rng.integers(1, 30))
        starts = rng.integers(-20, n + 20, count)
        ends = starts + rng.integers(-3, 40, count)
        got = spans_layout(starts, ends, k, n)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = spans_layout(starts, ends, k, n)
        np.testing.assert_array_equal(got, want, err_msg=f"trial {trial}")
        assert got.dtype == np.int64
        cols = got[got >= 0]
        assert np.all(np.diff(cols) > 0)
        covered = {c for a, b in zip(np.clip(starts, 0, n), np.clip(ends, 0, n)) for c in range(a, b)}
        assert covered <= set(cols.tolist())
        gaps = np.flatnonzero(np.diff(cols) > 1)
        assert (got < 0).sum() == k * gaps.size


@needs_kernel
def test_compiled_16_bit_query_is_numpys(monkeypatch):
    """``route_vectors.quantize16`` through C against numpy: the same int16 values and
    scale, with a per-value float32 scale or without, ties to even, all zeros, empty."""
    from intoer_app.match.route_vectors import quantize16

    rng = np.random.default_rng(11)
    cases = [(np.array([32767.0, 2.5, 3.5, -2.5, -3.5, 0.5], np.float32), None),
             (np.zeros(8, np.float32), None), (np.zeros(0, np.float32), None)]
    for t in range(60):
        d = int(rng.integers(1, 9000))
        x = (rng.normal(0, 1, d) * 10 ** rng.uniform(-6, 3)).astype(np.float32)
        cases.append((x, rng.uniform(0, 5, d).astype(np.float32) if t % 2 else None))
    for x, scale in cases:
        got = quantize16(x, scale)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = quantize16(x, scale)
        np.testing.assert_array_equal(got[0], want[0])
        assert got[0].dtype == np.int16 and got[1] == want[1]
    assert quantize16(cases[0][0])[0][1:].tolist() == [2, 4, -2, -4, 0]
