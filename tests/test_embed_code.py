"""The 8-bit codes and the selection draw (pure functions)."""

import numpy as np

from intoer_app.embed import code


def test_minmax_code_is_eq4_per_row():
    x = np.array([[-1.0, 0.0, 1.0, 3.0], [5.0, 5.0, 5.0, 5.0]], np.float32)
    c = code.minmax_encode(x)
    assert c.dtype == np.uint8
    assert c[0].tolist() == [0, 64, 128, 255]  # 255*(x+1)/4 rounded
    assert c[1].tolist() == [0, 0, 0, 0]  # constant row: no range, no crash
    np.testing.assert_allclose(code.minmax_decode(c[0]), np.array([0, 64, 128, 255]) / 255.0)


def test_affine_round_trip_within_half_step_and_clips():
    rng = np.random.default_rng(3)
    calib = rng.normal(size=(400, 50)).astype(np.float32) * rng.uniform(0.1, 5, size=50)
    lo, hi = code.affine_fit(calib, 1.0, 99.0)
    assert np.all(hi > lo)
    x = np.clip(calib[:10], lo, hi)
    back = code.affine_decode(code.affine_encode(x, lo, hi), lo, hi)
    step = (hi - lo) / 255.0
    assert np.all(np.abs(back - x) <= step / 2 + 1e-5)
    far = code.affine_encode(np.stack([lo - 100, hi + 100]), lo, hi)
    assert far[0].max() == 0 and far[1].min() == 255


def test_affine_fit_constant_dimension_has_positive_span():
    calib = np.zeros((20, 3), np.float32)
    calib[:, 1] = np.linspace(0, 1, 20)
    lo, hi = code.affine_fit(calib)
    assert np.all(hi > lo)
    assert np.all(code.affine_encode(calib, lo, hi)[:, 0] == 0)


def test_selection_sorted_unique_reproducible_and_seed_dependent():
    a = code.draw_selection(37632, 8192, 7)
    assert a.shape == (8192,) and np.all(np.diff(a) > 0) and a.min() >= 0 and a.max() < 37632
    assert np.array_equal(a, code.draw_selection(37632, 8192, 7))
    assert not np.array_equal(a, code.draw_selection(37632, 8192, 8))
