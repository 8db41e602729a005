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


def _drifting_route(n: int, d: int, seed: int = 6) -> np.ndarray:
    """Views that change gradually along the walk (a frame is 0.8 of the one before plus
    new detail): neighbours look alike, frames 10 apart hardly."""
    rng = np.random.default_rng(seed)
    x = np.empty((n, d))
    x[0] = rng.normal(size=d)
    for t in range(1, n):
        x[t] = 0.8 * x[t - 1] + 0.6 * rng.normal(size=d)
    return x


def _standardized(x: np.ndarray) -> np.ndarray:
    x = x - x.mean(0)
    return l2_normalize(x / x.std(0))


def test_the_far_gap_is_in_seconds_so_the_recording_rate_does_not_move_c():
    """The same walk recorded at 1 and at 10 frames/s (each view 10 times, with sensor
    noise) gets the same c; a gap of 10 frames at 10 frames/s would count views 1 s
    apart as unrelated and lower it."""
    from intoer_app.match.hidden_cost import far_gap, hidden_cost_from_spread

    x = _drifting_route(150, 256)
    slow = _standardized(x)
    fast = _standardized(np.repeat(x, 10, axis=0) + 0.05 * np.random.default_rng(7).normal(size=(1500, 256)))
    t_slow, t_fast = np.arange(150) * 1.0, np.arange(1500) * 0.1
    assert far_gap(t_slow) == 10 and far_gap(t_fast) == 100 and far_gap(None) == 10
    c = lambda z, gap: hidden_cost_from_spread(far_cosine_spread(z, gap))  # noqa: E731
    assert abs(c(fast, far_gap(t_fast)) - c(slow, far_gap(t_slow))) < 0.003
    assert c(fast, 10) < c(slow, far_gap(t_slow)) - 0.005


def test_a_route_file_measures_its_spread_over_its_own_seconds(tmp_path):
    """finish_route stores the spread of frames 10 s apart at the file's frame rate: the
    matcher built from the file and one built from the same codes and times agree."""
    from intoer_app.match.hidden_cost import far_cosine_spread_vectors
    from intoer_app.match.route_vectors import CodeMap, RouteVectors
    from intoer_app.route.store import RouteWriter, load_route

    x = _drifting_route(400, 64)
    codes = np.clip(np.rint(128 + 40 * x / x.std()), 0, 255).astype(np.uint8)
    decode = lambda c: c.astype(np.float32) / 255.0  # noqa: E731
    path = tmp_path / "r.sqlite"
    w = RouteWriter(path, manifest_sha256="a" * 64, dim=64, camera="test", name="walk")
    for i, code in enumerate(codes):
        w.add_frame(i * 0.1, code, None)
    w.finish(decode)
    route = load_route(path)
    fresh = RouteVectors(codes, route.mean, route.std, CodeMap.of(decode, 64))
    assert route.index.spread == far_cosine_spread_vectors(fresh, 100)
    assert route.index.spread != far_cosine_spread_vectors(fresh, 10)
    m = make_matcher("online", codes, route.mean, route.std, route_times=route.timestamps,
                     code_map=CodeMap.of(decode, 64))
    assert m.route.spread == route.index.spread
