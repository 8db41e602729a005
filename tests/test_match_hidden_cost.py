"""The route-derived hidden cost and the confidence."""

import numpy as np

from intoer_app.match import FlowParams, make_matcher
from intoer_app.match.hidden_cost import auto_hidden_cost, far_cosine_spread
from intoer_app.match.similarity import l2_normalize


def smooth_route(seed, n, d, shared):
    """Frames = independent noise + ``shared`` x one common pattern: the more they share,
    the more alike far-apart frames are (a corridor), the wider their cosines scatter."""
    rng = np.random.default_rng(seed)
    common = rng.normal(size=(4, d))
    w = rng.normal(size=(n, 4))
    x = rng.normal(size=(n, d)) + shared * w @ common
    x -= x.mean(0)
    return l2_normalize(x / x.std(0))


def test_auto_c_is_lower_for_routes_that_look_alike_everywhere():
    varied = auto_hidden_cost(smooth_route(0, 150, 512, 0.0))
    alike = auto_hidden_cost(smooth_route(0, 150, 512, 3.0))
    assert 0.85 <= alike < varied <= 0.99
    # pure noise in 512 dims: cosines scatter by ~1/sqrt(512), so c ~ 1 - 0.044
    assert abs(varied - (1 - 1 / np.sqrt(512))) < 0.01


def test_auto_c_falls_back_on_very_short_routes():
    assert far_cosine_spread(smooth_route(1, 15, 64, 0.0)) is None
    assert auto_hidden_cost(smooth_route(1, 15, 64, 0.0)) == 0.95


def test_fixed_c_overrides_auto():
    r = np.random.default_rng(2).normal(size=(60, 128)).astype(np.float32)
    m = make_matcher("online", r, r.mean(0), r.std(0), FlowParams(c=0.9))
    assert m.c == 0.9
    assert make_matcher("online", r, r.mean(0), r.std(0)).c != 0.9


def test_confidence_is_higher_for_a_clean_walk_than_for_noise():
    rng = np.random.default_rng(3)
    r = rng.normal(size=(80, 2048)).astype(np.float32)
    clean = r[10:40] + 0.3 * rng.normal(size=(30, 2048)).astype(np.float32)
    noise = rng.normal(size=(30, 2048)).astype(np.float32)
    a = make_matcher("online", r, r.mean(0), r.std(0)).run(clean)
    b = make_matcher("online", r, r.mean(0), r.std(0)).run(noise)
    assert np.mean([x.confidence for x in a[5:]]) > 0.8
    # pure noise: only start-up frames (a short window, little evidence) may look
    # matched, never confidently, and once the window fills the walk is off route
    assert sum(x.on_route for x in b) <= 10
    assert not any(x.on_route for x in b[12:])
    assert max(x.confidence for x in b if x.on_route) < 0.5
    assert all(0 <= x.confidence <= 1 for x in a + b)


def test_auto_c_keeps_to_its_declared_bounds_and_short_route_value():
    import pytest

    from intoer_app.errors import ConfigError

    r = np.random.default_rng(4).normal(size=(60, 128)).astype(np.float32)
    natural = make_matcher("online", r, r.mean(0), r.std(0)).c  # noise in 128 dims: ~0.91
    assert 0.85 < natural < 0.99
    low = make_matcher("online", r, r.mean(0), r.std(0), FlowParams(c_ceil=natural - 0.05)).c
    high = make_matcher("online", r, r.mean(0), r.std(0), FlowParams(c_floor=natural + 0.05)).c
    assert low == pytest.approx(natural - 0.05) and high == pytest.approx(natural + 0.05)
    short = r[:15]
    assert make_matcher("online", short, short.mean(0), short.std(0), FlowParams(c_short=0.9)).c == 0.9
    assert make_matcher("offline", r, r.mean(0), r.std(0), FlowParams(c_ceil=0.8, c_floor=0.8)).c == 0.8
    with pytest.raises(ConfigError, match="c_floor"):
        FlowParams(c_floor=0.95, c_ceil=0.9)
