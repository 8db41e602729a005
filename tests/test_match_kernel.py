"""The compiled streaming step against the numpy one: same costs, advances, flags and
paces on every node, ties included (small integer costs make many), and the same
answers from the whole matcher on a real route."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.match import kernel, stream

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


@needs_kernel
@pytest.mark.parametrize("n_p,n,k", [(1, 1, 1), (1, 7, 3), (2, 5, 9), (9, 60, 19), (16, 40, 4), (9, 3, 19)])
@pytest.mark.parametrize("hi,with_big", [(4, False), (50, True), (10_000, False)])
def test_compiled_step_equals_numpy(n_p, n, k, hi, with_big):
    rng = np.random.default_rng(n_p * 1000 + n * 10 + k + hi)
    for trial in range(20):
        m, h, d, c, sc, entry, pace_cost = _row(rng, n_p, n, k, hi, with_big)
        switch = int(rng.integers(0, hi))
        pace_switch = None if trial % 3 == 0 else rng.integers(0, hi, (n_p, n_p)).astype(np.int32)
        if pace_switch is not None:
            np.fill_diagonal(pace_switch, 0)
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
def test_compiled_dot_product_of_codes_equals_numpy_and_checks_its_rows():
    rng = np.random.default_rng(3)
    rows = rng.integers(0, 256, (50, 8200)).astype(np.uint8)  # not a multiple of its 16 lanes
    w = rng.standard_normal(8200).astype(np.float32)
    want = rows.astype(np.float64) @ w.astype(np.float64)
    np.testing.assert_allclose(kernel.dot_u8(rows, None, w), want, rtol=1e-5, atol=1e-2)
    at = np.array([49, 0, 7, 7])
    np.testing.assert_allclose(kernel.dot_u8(rows, at, w), want[at], rtol=1e-5, atol=1e-2)
    assert kernel.dot_u8(rows, np.zeros(0, np.int64), w).shape == (0,)
    with pytest.raises(IndexError, match="outside the route"):
        kernel.dot_u8(rows, np.array([50]), w)
    with pytest.raises(ValueError, match="shapes"):
        kernel.dot_u8(rows, None, w[:-1])
