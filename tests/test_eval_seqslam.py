"""SeqSLAM baseline recovers a planted alignment on a synthetic image sequence."""

import cv2
import numpy as np
import pytest

from intoer_app.errors import IntoerError
from intoer_app.match.seqslam import (SeqSLAMMatcher, SeqSLAMParams, enhance_column,
                                      preprocess, seqslam_offline)


def _scenes(n: int, seed: int) -> list[np.ndarray]:
    """Distinct textured 'places': smooth random blobs, 128x256 BGR."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        small = rng.integers(0, 256, size=(8, 16, 3)).astype(np.uint8)
        out.append(cv2.resize(small, (256, 128), interpolation=cv2.INTER_CUBIC))
    return out


def _degrade(img: np.ndarray, rng) -> np.ndarray:
    """Another traverse: darker, lower contrast, noisy, shifted 4 px."""
    x = img.astype(np.float32) * 0.6 + 30 + rng.normal(0, 25, img.shape)
    x = np.roll(x, 4, axis=1)
    return np.clip(x, 0, 255).astype(np.uint8)


def test_preprocess_patch_normalized():
    v = preprocess(_scenes(1, 0)[0])
    assert v.shape == (64 * 32,)
    patches = v.reshape(4, 8, 8, 8).transpose(0, 2, 1, 3).reshape(32, 64)
    np.testing.assert_allclose(patches.mean(axis=1), 0, atol=1e-4)
    np.testing.assert_allclose(patches.std(axis=1), 1, atol=1e-3)


def test_enhance_matches_definition():
    d = np.random.default_rng(1).random(30)
    e = enhance_column(d, 10)
    i = 12
    w = d[7:18]
    assert e[i] == pytest.approx((d[i] - w.mean()) / w.std(ddof=1))
    w0 = d[0:6]
    assert e[0] == pytest.approx((d[0] - w0.mean()) / w0.std(ddof=1))


def test_causal_seqslam_recovers_planted_alignment():
    rng = np.random.default_rng(2)
    route_imgs = _scenes(80, 3)
    offset = 17
    # the query walks the route from frame 17 at speed 1 for 40 frames
    truth = offset + np.arange(40)
    query_imgs = [_degrade(route_imgs[i], rng) for i in truth]
    route = np.stack([preprocess(im) for im in route_imgs])
    m = SeqSLAMMatcher(route)
    res = [m.push(preprocess(im), float(k)) for k, im in enumerate(query_imgs)]
    got = np.array([r.route_index for r in res])
    settled = slice(SeqSLAMParams().ds, None)
    assert np.mean(np.abs(got[settled] - truth[settled]) <= 1) >= 0.95
    # an unrelated walk is far less distinctive than the planted one
    other = [_degrade(im, rng) for im in _scenes(40, 99)]
    m2 = SeqSLAMMatcher(route)
    conf_other = np.array([m2.push(preprocess(im)).confidence for im in other])
    conf_true = np.array([r.confidence for r in res])
    assert np.median(conf_true[settled]) > np.median(conf_other[settled]) + 0.1


def test_offline_seqslam_recovers_alignment_with_speed_change():
    rng = np.random.default_rng(4)
    route_imgs = _scenes(90, 5)
    # query moves at ~0.9 route frames per query frame, from frame 5
    truth = 5 + np.floor(0.9 * np.arange(60)).astype(int)
    query = np.stack([preprocess(_degrade(route_imgs[i], rng)) for i in truth])
    route = np.stack([preprocess(im) for im in route_imgs])
    idx, ratio = seqslam_offline(route, query)
    valid = idx >= 0
    assert valid.sum() == 60 - 10
    assert np.mean(np.abs(idx[valid] - truth[valid]) <= 2) >= 0.9
    assert np.all(ratio[valid] <= 1.0)


def test_bad_params():
    with pytest.raises(IntoerError):
        SeqSLAMParams(width=60)
    with pytest.raises(IntoerError):
        SeqSLAMParams(vmin=1.5, vmax=1.2)
