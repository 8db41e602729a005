"""The embedded demo walk: deterministic, well-formed, and a real place-recognition task."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from intoer_app.capture.replay import list_images, read_image
from intoer_app.demo.synthetic import SyntheticWalk, WalkPlan, generate_walk, ground_truth, query_positions
from intoer_app.errors import ConfigError
from intoer_app.evaluation.metrics import load_gt
from intoer_app.route.landmarks import read_landmarks

N_ROUTE = 40


@pytest.fixture(scope="module")
def walk() -> SyntheticWalk:
    return generate_walk(seed=5, n_route=N_ROUTE)


def _grey(img: np.ndarray) -> np.ndarray:
    g = cv2.resize(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), (64, 48), interpolation=cv2.INTER_AREA)
    return g.astype(np.float32)


def test_same_seed_gives_identical_bytes(walk: SyntheticWalk) -> None:
    again = generate_walk(seed=5, n_route=N_ROUTE)
    assert len(again.route_frames) == len(walk.route_frames)
    assert len(again.query_frames) == len(walk.query_frames)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(again.route_frames, walk.route_frames))
    assert all(a.tobytes() == b.tobytes() for a, b in zip(again.query_frames, walk.query_frames))
    assert again.gt == walk.gt and again.landmarks == walk.landmarks


def test_shapes_and_dtypes(walk: SyntheticWalk) -> None:
    assert len(walk.route_frames) == N_ROUTE
    assert len(walk.gt) == len(walk.query_frames) > N_ROUTE * 0.8
    for img in walk.route_frames + walk.query_frames:
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert walk.fps > 0


def test_other_seed_and_size_give_another_street(walk: SyntheticWalk) -> None:
    other = generate_walk(seed=6, n_route=30, width=160, height=120)
    assert other.route_frames[0].shape == (120, 160, 3)
    diff = np.mean([np.abs(_grey(a) - _grey(b)).mean() for a, b in zip(other.route_frames, walk.route_frames)])
    assert diff > 10.0


def test_too_short_a_route_is_refused() -> None:
    with pytest.raises(ConfigError, match="n_route"):
        generate_walk(n_route=10)


def test_ground_truth_is_consistent(walk: SyntheticWalk) -> None:
    gt = np.array(walk.gt)
    on = gt[:, 0] >= 0
    assert np.all(gt[~on] == -1)
    assert np.all((gt[on, 0] <= gt[on, 1]) & (gt[on, 1] < N_ROUTE) & (gt[on, 1] - gt[on, 0] <= 4))
    assert np.all(np.diff(gt[on, 0]) >= 0), "route position never goes backwards"
    assert gt[0, 0] == 0 and gt[-1, 1] == N_ROUTE - 1, "the walk covers the whole route"
    first, last = walk.detour
    assert last - first + 1 == WalkPlan().detour_frames
    assert np.all(gt[first : last + 1, 0] == -1), "the detour is one contiguous off-route block"
    # after the detour the walker rejoins further along: route frames were skipped
    assert gt[last + 1, 0] - gt[first - 1, 0] > 4


def test_walk_has_speed_changes_and_a_stop() -> None:
    s = np.array(query_positions(120, 1.25, WalkPlan()))
    steps = np.diff(s[~np.isnan(s)]) / 1.25
    steps = steps[steps < 3]  # drop the jump over the detour
    assert np.sum(steps == 0) >= WalkPlan().stop_frames - 1
    assert np.any(np.isclose(steps, WalkPlan().slow_speed)) and np.any(np.isclose(steps, WalkPlan().fast_speed))
    assert np.any(np.isclose(steps, 1.0))


def test_ground_truth_tolerance_and_clipping() -> None:
    assert ground_truth([0.0, 2.5, math.nan, 10.0], 9, 1.25, 2) == [(0, 2), (0, 4), (-1, -1), (6, 8)]


def test_neighbouring_frames_look_alike_distant_ones_do_not(walk: SyntheticWalk) -> None:
    g = [_grey(f) for f in walk.route_frames]
    near = np.array([np.abs(g[i] - g[i + 1]).mean() for i in range(len(g) - 15)])
    far = np.array([np.abs(g[i] - g[i + 15]).mean() for i in range(len(g) - 15)])
    assert np.mean(near < far) > 0.9
    assert np.median(near) < 0.7 * np.median(far)


def test_repeat_walk_really_differs_from_the_route(walk: SyntheticWalk) -> None:
    """Same place, other light and viewpoint: not a copy of the route frame."""
    gt = np.array(walk.gt)
    diffs, bright_q, bright_r = [], [], []
    for q, (lo, hi) in enumerate(walk.gt):
        if lo < 0:
            continue
        r = walk.route_frames[(lo + hi) // 2]
        diffs.append(np.abs(_grey(walk.query_frames[q]) - _grey(r)).mean())
        bright_q.append(walk.query_frames[q].mean())
        bright_r.append(r.mean())
    assert np.min(diffs) > 8.0
    assert np.mean(bright_q) < 0.9 * np.mean(bright_r), "the repeat walk is darker"
    # and the detour shows another street, not the route
    first, last = walk.detour
    assert gt[first, 0] == -1
    d_off = np.mean([np.abs(_grey(walk.query_frames[q]) - _grey(walk.route_frames[gt[first - 1, 0] + 2])).mean()
                     for q in range(first + 2, last + 1)])
    assert d_off > np.median(diffs)


def test_landmarks_point_into_the_route(walk: SyntheticWalk) -> None:
    assert walk.landmarks, "the demo route has landmarks to announce"
    kinds = {k for _, k, _ in walk.landmarks}
    assert "crossing" in kinds and "door" in kinds
    for i, kind, label in walk.landmarks:
        assert 0 <= i < N_ROUTE and label
    idx = [i for i, _, _ in walk.landmarks]
    assert idx == sorted(idx)


def test_write_folders_round_trip(walk: SyntheticWalk, tmp_path) -> None:
    route_dir, query_dir = walk.write_folders(tmp_path / "demo")
    route, query = list_images(route_dir), list_images(query_dir)
    assert len(route) == N_ROUTE and len(query) == len(walk.query_frames)
    assert np.array_equal(read_image(query[7]), walk.query_frames[7]), "PNG is lossless"
    gt = load_gt(walk.write_gt_csv(tmp_path / "gt.csv"))
    assert list(zip(gt.lo.tolist(), gt.hi.tolist())) == walk.gt
    assert (tmp_path / "gt.csv").read_text().splitlines()[0] == "query_index,db_index_lo,db_index_hi"
    marks = read_landmarks(walk.write_landmarks_csv(tmp_path / "landmarks.csv"))
    assert [(m.frame_index, m.kind, m.label) for m in marks] == walk.landmarks
