"""The growth-law figure: a log-log plot drawn with OpenCV, read back from disk."""

from __future__ import annotations

import cv2
import numpy as np

from intoer_app.evaluation.plots import loglog_png


def test_loglog_plot_draws_each_series_where_its_values_lie(tmp_path):
    x = np.array([200.0, 1000.0, 10000.0])
    out = loglog_png(tmp_path / "g.png", {"linear": (x, x / 50.0), "flat": (x, np.full(3, 3.0))},
                     "route frames", "ms")
    img = cv2.imread(str(out))
    assert img is not None and img.shape == (440, 560, 3)
    red = (img[:, :, 2] > 180) & (img[:, :, 1] < 80) & (img[:, :, 0] < 80)  # first series
    blue = (img[:, :, 0] > 150) & (img[:, :, 2] < 60)  # second series
    ys_red, xs_red = np.nonzero(red[90:, 60:])  # below the legend
    ys_blue, _ = np.nonzero(blue[90:, 60:])
    assert xs_red.size > 50 and ys_blue.size > 50
    # the linear series rises across the plot; the flat one stays on one row band
    right = xs_red > np.percentile(xs_red, 90)
    left = xs_red < np.percentile(xs_red, 10)
    assert ys_red[right].mean() < ys_red[left].mean() - 100
    assert np.ptp(ys_blue) < 40
