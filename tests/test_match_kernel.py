"""The compiled streaming step against the numpy one: same costs, advances, flags and
paces on every node, ties included (small integer costs make many), and the same
answers from the whole matcher on a real route."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.match import kernel, route_vectors, stream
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
@pytest.mark.parametrize("n0,dim", [(10.0, 8192), (0.0, 9), (2.5, 1), (1.0, 1000), (3.0, 129), (0.5, 300)])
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
    scale, with a per-value float32 scale or without, ties to even, all zeros, empty, the
    largest value past the last whole block of 16 or in any lane of one."""
    from intoer_app.match.route_vectors import quantize16

    rng = np.random.default_rng(11)
    cases = [(np.array([32767.0, 2.5, 3.5, -2.5, -3.5, 0.5], np.float32), None),
             (np.zeros(8, np.float32), None), (np.zeros(0, np.float32), None)]
    for t in range(60):
        d = int(rng.integers(1, 9000))
        x = (rng.normal(0, 1, d) * 10 ** rng.uniform(-6, 3)).astype(np.float32)
        cases.append((x, rng.uniform(0, 5, d).astype(np.float32) if t % 2 else None))
    for d, at in ((8193, 8192), (8192, 17), (40, 33), (15, 14)):  # the largest value in the tail, in a lane
        x = rng.normal(0, 1, d).astype(np.float32)
        x[at] = -50.0
        cases += [(x, None), (x, np.full(d, 0.5, np.float32))]
    for x, scale in cases:
        got = quantize16(x, scale)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = quantize16(x, scale)
        np.testing.assert_array_equal(got[0], want[0])
        assert got[0].dtype == np.int16 and got[1] == want[1]
    assert quantize16(cases[0][0])[0][1:].tolist() == [2, 4, -2, -4, 0]


@needs_kernel
def test_compiled_margins_are_numpys(monkeypatch):
    """The answer's confidence through the C terms against numpy's, on rows with ties,
    blockers, unrecorded columns, answers on and off the route, and a cost for the
    columns not held: the same confidence to the bit, and each term the same."""
    from intoer_app.match.online import confidence_from_margins, margin_terms

    rng = np.random.default_rng(11)
    for trial in range(300):
        n_p, n = int(rng.integers(1, 10)), int(rng.integers(1, 60))
        m = rng.integers(0, int(rng.choice([3, 40, 5000])), (n_p, n)).astype(np.int32)
        h = rng.integers(0, 40, (n_p, n)).astype(np.int32)
        cols = None if trial % 3 == 0 else np.where(rng.random(n) < 0.2, -1, np.sort(rng.choice(4 * n, n, replace=False)))
        real = None if trial % 4 == 0 else rng.random(n) < 0.8
        column = int(rng.choice(np.flatnonzero(cols >= 0))) if cols is not None and (cols >= 0).any() else 0
        if cols is not None and cols[column] < 0:
            continue
        matched, elsewhere = bool(rng.random() < 0.7), None if trial % 2 else int(rng.integers(0, 60))
        args = (m, h, column, matched, int(rng.integers(1, 5)), 1000, 0.2, real, cols, elsewhere)
        got = confidence_from_margins(*args)
        c_terms = kernel.margin_terms(m, h, column, 6, real, cols)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = confidence_from_margins(*args)
        assert got == want, f"trial {trial}"
        assert c_terms[:2] == margin_terms(m, h, column, 6, real, cols)[:2]
        assert c_terms[4] == margin_terms(m, h, column, 6, real, cols)[4]
        if c_terms[4]:
            assert c_terms == margin_terms(m, h, column, 6, real, cols), f"trial {trial}"


@needs_kernel
def test_compiled_prune_keeps_numpys_columns_and_pointers(monkeypatch):
    """``_prune_unworthy`` with the compiled pass against numpy's: the same kept columns, costs and
    newest pointers (compacted in place), the same slots, with and without a cap; and a
    row where every column is worth keeping gives no new pointers."""
    from intoer_app.match.online import OnlineFlowMatcher

    rng = np.random.default_rng(12)
    matcher = OnlineFlowMatcher.__new__(OnlineFlowMatcher)
    for trial in range(200):
        n_p, n = int(rng.integers(1, 10)), int(rng.integers(1, 80))
        matcher._sw, matcher._cap = int(rng.integers(0, 30)), None if trial % 2 else int(rng.integers(5, 60))
        cols = np.where(rng.random(n) < 0.15, -1, np.arange(n) * 2)
        m = rng.integers(0, 60, (n_p, n)).astype(np.int32)
        h = rng.integers(0, 60, (n_p, n)).astype(np.int32)
        if trial % 10 == 0:
            m[:] = 0
            h[:] = 50
            cols = np.arange(n)
            matcher._cap = None
        ahead = rng.integers(0, 20, n).astype(np.int32)
        ptr_arrays = [rng.integers(0, 255, (n_p, n)).astype(np.uint8) for _ in range(4)]

        def run():
            st = stream.StreamState(m.copy(), h.copy(), 7, cols)
            ptr = stream.Pointers(*(a.copy() for a in ptr_arrays), (0, 1, True), cols, np.ones(n, bool))
            return matcher._prune_unworthy(st, ahead, ptr)

        got, got_ptr = run()
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want, want_ptr = run()
        for a, b in ((got.m, want.m), (got.h, want.h), (got.cols, want.cols)):
            np.testing.assert_array_equal(a, b, err_msg=f"trial {trial}")
        assert got.base == want.base == 7
        assert (got_ptr is None) == (want_ptr is None), f"trial {trial}"
        if trial % 10 == 0:
            assert got_ptr is None and got.cols.size == n
        if want_ptr is not None:
            for name in ("s_m", "s_h", "flags", "paces", "slot"):
                np.testing.assert_array_equal(getattr(got_ptr, name), getattr(want_ptr, name), err_msg=name)
            assert got_ptr.index_of(int(got.cols[0])) == want_ptr.index_of(int(got.cols[0])) if got.cols.size else True


@needs_kernel
@pytest.mark.parametrize("subdivide", [1, 6])
def test_compiled_matching_costs_are_numpys_to_the_bit(subdivide, monkeypatch):
    """A frame's cosines, column costs, matched costs and off-route costs through the C
    pass against numpy's, on 8-bit route codes: every frame and every sub-column, and
    layouts of some sub-columns with blockers and some frames, with full and discounted
    evidence (a repeated view), to the bit."""
    from intoer_app.match import FlowParams
    from intoer_app.match.online import OnlineFlowMatcher
    from intoer_app.match.route_vectors import CodeMap

    rng = np.random.default_rng(13 + subdivide)
    n, dim = 40, 96
    codes = rng.integers(0, 256, (n, dim)).astype(np.uint8)
    cmap = CodeMap(rng.normal(0, 1, dim).astype(np.float32), rng.uniform(0.01, 0.05, dim).astype(np.float32))
    floats = cmap.lo + codes * cmap.step
    mean, std = floats.mean(axis=0), floats.std(axis=0) + 1e-3
    matcher = OnlineFlowMatcher(codes, mean, std, FlowParams(subdivide=subdivide), code_map=cmap)
    n_sub = matcher._sub.n_sub
    for trial in range(60):
        z = rng.normal(0, 1, dim).astype(np.float32)
        if trial % 5 == 0:  # a query very like one route frame: costs near 0, some clipped
            z = ((floats[trial % n] - mean) / std).astype(np.float32)
        z /= np.linalg.norm(z)
        new = 1.0 if trial % 3 else float(rng.uniform(0, 1))
        if trial % 2:
            real, frames = None, None
        else:
            real = np.sort(rng.choice(n_sub, min(n_sub, 25), replace=False)).astype(np.int64)
            real[rng.random(real.size) < 0.2] = -1
            stepped = real[real >= 0]
            frames = np.union1d(matcher._sub.lo[stepped], matcher._sub.hi[stepped])
        got = matcher._matching_costs(z, frames, real, new)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            # numpy's dot products as exact integers, as the compiled loop's are (its own
            # float32 sums round in their last bits: test_compiled_dot_product_...)
            numpy_only.setattr(route_vectors, "_float_dots", lambda rows, at, w: (
                rows if at is None else rows[at]).astype(np.int64) @ w.astype(np.int64))
            want = matcher._matching_costs(z, frames, real, new)
        for name, a, b in zip(("sim", "col_cost", "d", "hid"), got, want):
            assert a.dtype == b.dtype, name
            np.testing.assert_array_equal(a, b, err_msg=f"{name}, trial {trial}")
        assert (got[2] < stream.BIG).any()  # some matched nodes are within reach


@needs_kernel
def test_compiled_settle_is_numpys(monkeypatch):
    """The new row made relative and capped, with its flags, through the C pass against
    numpy's; and the cheapest nodes of the row it leaves (``StreamState.best``)."""
    rng = np.random.default_rng(14)
    for trial in range(200):
        n_p, n = int(rng.integers(1, 10)), int(rng.integers(1, 70))
        m = rng.integers(3, int(rng.choice([6, 50, 3000])), (n_p, n)).astype(np.int32)
        h = rng.integers(3, 50, (n_p, n)).astype(np.int32)
        flags = rng.integers(0, 4, (n_p, n)).astype(np.uint8)
        cap = None if trial % 3 == 0 else int(rng.integers(0, 40))
        runs = []
        for compiled in (True, False):
            with monkeypatch.context() as ctx:
                if not compiled:
                    ctx.setattr(kernel, "available", lambda: False)
                mm, hh, ff = m.copy(), h.copy(), flags.copy()
                lo = stream.settle(mm, hh, ff, cap)
                runs.append((lo, mm, hh, ff, stream.StreamState(mm, hh).best(), stream.StreamState(m, h).best()))
        (lo, mm, hh, ff, b1, b2), (lo_, mm_, hh_, ff_, b1_, b2_) = runs
        assert lo == lo_ == min(int(m.min()), int(h.min()))
        for a, b in ((mm, mm_), (hh, hh_), (ff, ff_)):
            np.testing.assert_array_equal(a, b, err_msg=f"trial {trial}")
        assert b1 == b1_ and b2 == b2_, f"trial {trial}"
    assert (ff & (stream.JUMP_M | stream.JUMP_H)).any()  # the cap was reached somewhere


@needs_kernel
@pytest.mark.parametrize("subdivide", [1, 6])
def test_compiled_motion_prior_is_numpys(subdivide, monkeypatch):
    """The frame's motion prior through the C pass against numpy's ``expected_steps`` and
    ``step_costs``: frame gaps from none to far beyond the longest step, repeated and
    new views, standing or not, to the bit and at the same width."""
    from intoer_app.match import FlowParams
    from intoer_app.match.online import OnlineFlowMatcher

    rng = np.random.default_rng(15)
    route = rng.normal(0, 1, (30, 16)).astype(np.float32)
    matcher = OnlineFlowMatcher(route, route.mean(axis=0), route.std(axis=0) + 0.1,
                                FlowParams(subdivide=subdivide, still_stand=0.3))
    widths = set()
    for trial in range(300):
        dt = float(rng.choice([0.0, -0.1, rng.uniform(0, 0.3), rng.uniform(0, 3), rng.uniform(5, 80)]))
        spacing = float(rng.choice([1.0, rng.uniform(0.05, 2.0)]))
        novelty_, standing_ = float(rng.choice([1.0, 0.0, rng.uniform(0, 1)])), bool(trial % 2)
        got = matcher._steps(dt, spacing, novelty_, standing_)
        with monkeypatch.context() as numpy_only:
            numpy_only.setattr(kernel, "available", lambda: False)
            want = matcher._steps(dt, spacing, novelty_, standing_)
        assert got.dtype == want.dtype and got.shape == want.shape, f"trial {trial}"
        np.testing.assert_array_equal(got, want, err_msg=f"trial {trial}")
        widths.add(got.shape[1])
    assert len(widths) > 2  # short and long steps, the widest capped


@needs_kernel
def test_compiled_held_layout_is_the_layout_of_all_its_spans():
    """The layout merged from the held columns' spans (sorted) and a few others (any
    order, past the route's ends, empty) is ``spans_layout`` of all of them."""
    from intoer_app.match.online import spans_layout

    rng = np.random.default_rng(16)
    for trial in range(300):
        n, k = int(rng.integers(1, 500)), int(rng.integers(1, 25))
        held = np.sort(rng.choice(n, int(rng.integers(0, min(n, 60) + 1)), replace=False)).astype(np.int64)
        count = int(rng.integers(0, 8))
        starts = rng.integers(-20, n + 20, count)
        ends = starts + rng.integers(-3, 40, count)
        if held.size + count == 0:
            continue
        got = kernel.held_layout(held, k, starts, ends, k, n)
        want = spans_layout(np.concatenate([starts, held]), np.concatenate([ends, held + k]), k, n)
        np.testing.assert_array_equal(got, want, err_msg=f"trial {trial}")
    none = np.zeros(0, np.int64)
    for bad in ([5, 3], [-1, 4], [4, 10], [2, 7, 6]):  # out of order, or outside the route's 10 columns
        with pytest.raises(ValueError, match="not sorted inside the route"):
            kernel.held_layout(np.array(bad), 2, none, none, 2, 10)
        with pytest.raises(ValueError, match="not sorted inside the route"):  # with spans of its own
            kernel.held_layout(np.array(bad), 2, np.array([0, 8]), np.array([1, 9]), 2, 10)


def test_pointer_is_numpys_address():
    """``kernel._ptr`` (the buffer protocol, numpy's own ``ctypes.data`` where that cannot
    serve) gives every array's first value: writable, read-only, empty, offset and strided
    views, as the compiled passes are handed them."""
    a = np.arange(40, dtype=np.int32)
    cases = [a, a[7:], a.reshape(4, 10)[1:, 2:], np.frombuffer(a.tobytes(), np.int32), np.zeros(0, np.int64),
             np.broadcast_to(a, (3, 40)), a.astype(np.uint8)[5:], a > 20, a.astype(np.float64)[::-1],
             np.zeros((2, 3), np.float32, order="F")]
    for x in cases:
        assert kernel._ptr(x) == x.ctypes.data


@needs_kernel
def test_compiled_costs_refuse_arrays_that_do_not_agree():
    """The route side of the compiled costs is checked once, when the matcher is built:
    codes that are not 8-bit, norms of another length, a query vector of another length or
    type, a layout past the route's sub-columns."""
    rng = np.random.default_rng(5)
    n, dim = 12, 16
    codes = rng.integers(0, 256, (n, dim)).astype(np.uint8)
    cols = np.arange(n, dtype=np.int64)
    args = dict(norm=np.ones(n, np.float32), col_of_frame=cols, n_cols=n, lo=cols, hi=cols,
                fr=np.zeros(n), u=1, hid=np.full(n, 900, np.int32), c=0.9, scale=1000, switch=300)
    costs = kernel.RouteCosts(codes, **args)
    w = rng.integers(-300, 300, dim).astype(np.int16)
    sim, col_cost, d, hid = costs(None, w, 1.0, 0.0, 1.0, None)
    assert sim.shape == (n,) and col_cost.shape == (n,) and d.shape == (n,) and hid is costs.hid
    with pytest.raises(ValueError, match="uint8"):
        kernel.RouteCosts(codes.astype(np.int16), **args)
    with pytest.raises(ValueError, match="do not agree"):
        kernel.RouteCosts(codes, **dict(args, norm=np.ones(n + 1, np.float32)))
    with pytest.raises(ValueError, match="int16"):
        costs(None, w.astype(np.int32), 1.0, 0.0, 1.0, None)
    with pytest.raises(ValueError, match="int16"):
        costs(None, w[:-1], 1.0, 0.0, 1.0, None)
    with pytest.raises(ValueError, match="sub-columns"):
        costs(np.arange(3), w, 1.0, 0.0, 1.0, np.array([0, 1, n]))
    with pytest.raises(IndexError, match="outside the route"):
        costs(np.array([0, n]), w, 1.0, 0.0, 1.0, np.array([0, 1]))
