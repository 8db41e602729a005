"""Matchers: causality, run == push, planted routes, errors."""

import numpy as np
import pytest

from intoer_app.errors import ConfigError, IntoerError
from intoer_app.match import FlowParams, make_matcher
from intoer_app.match.similarity import RunningStandardizer, distance_matrix, route_stats


def synthetic_walk(seed=0, n=120, d=2048, noise=0.6, gap=(40, 55)):
    """Route = smooth sequence in descriptor space; query = the same places with a global
    shift (another condition) plus noise, except a stretch of unrelated frames."""
    rng = np.random.default_rng(seed)
    def walk(m):
        x = rng.normal(size=(m + 2, d)).astype(np.float32)
        return (x[:-2] + x[1:-1] + x[2:]) + 5.0  # neighbours alike, far frames independent
    route, elsewhere = walk(n), walk(n)
    idx = np.arange(10, 10 + 80)
    query = route[idx] + 2.0 + noise * rng.normal(size=(idx.size, d)).astype(np.float32)
    truth = idx.copy()
    a, b = gap
    query[a:b] = elsewhere[a:b] + 2.0 + noise * rng.normal(size=(b - a, d)).astype(np.float32)
    truth[a:b] = -1
    return route, query, truth


@pytest.mark.parametrize("solver", ["ortools", "dp"])
def test_online_run_equals_push_one_by_one(solver):
    route, query, _ = synthetic_walk()
    m, s = route_stats(route)
    p = FlowParams(solver=solver)
    batch = make_matcher("online", route, m, s, p).run(query)
    live = make_matcher("online", route, m, s, p)
    assert [live.push(x, timestamp=0.0) for x in query] == batch


def test_online_finds_the_route_and_the_off_route_stretch():
    route, query, truth = synthetic_walk()
    m, s = route_stats(route)
    res = make_matcher("online", route, m, s, FlowParams(c=0.85)).run(query)
    on = truth >= 0
    pred = np.array([-1 if r.route_index is None else r.route_index for r in res])
    assert np.mean(np.abs(pred[on] - truth[on]) <= 2) > 0.9
    assert np.mean(pred[~on] == -1) > 0.8
    assert all(0.0 <= r.confidence <= 1.0 for r in res)


def test_offline_and_single_run():
    route, query, truth = synthetic_walk(seed=1)
    m, s = route_stats(route)
    off = make_matcher("offline", route, m, s, FlowParams(c=0.85)).run(query)
    on = truth >= 0
    pred = np.array([-1 if r.route_index is None else r.route_index for r in off])
    assert np.mean(np.abs(pred[on] - truth[on]) <= 2) > 0.9
    single = make_matcher("single", route, m, s)
    assert [single.push(x) for x in query] == make_matcher("single", route, m, s).run(query)


def test_standardizer_is_causal():
    route, query, _ = synthetic_walk()
    m, s = route_stats(route)
    a = distance_matrix(query, route, m, s)
    changed = query.copy()
    changed[50:] = -changed[50:] * 3
    b = distance_matrix(changed, route, m, s)
    assert np.array_equal(a[:50], b[:50])
    assert not np.allclose(a[50:], b[50:])
    online_a = make_matcher("online", route, m, s).run(query)
    online_b = make_matcher("online", route, m, s).run(changed)
    assert online_a[:50] == online_b[:50]


def test_prior_fades_into_the_running_statistics():
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, size=(400, 8))
    st = RunningStandardizer(np.zeros(8), np.ones(8), prior_frames=10)
    m0, s0 = st.stats()
    assert np.allclose(m0, 0) and np.allclose(s0, 1)
    for v in x:
        st.update(v)
    mean, std = st.stats()
    assert np.allclose(mean, x.mean(0) * 400 / 410, atol=1e-4)
    assert np.all(np.abs(std - 2.0) < 0.4)


def test_pooled_statistics_are_the_pooled_formula_and_leave_the_frames_alone():
    """The in-place arithmetic of ``stats``/``update``: the prior counted as n0 frames
    pooled with the frames seen (between-group term included), to float rounding, and a
    float64 frame handed in is not written over."""
    rng = np.random.default_rng(3)
    m0, s0 = rng.normal(0, 1, 16), rng.uniform(0.5, 2.0, 16)
    st = RunningStandardizer(m0, s0, prior_frames=4)
    x = rng.normal(2.0, 3.0, size=(30, 16))
    seen = x.copy()
    for v in x:
        st.update(v)
    np.testing.assert_array_equal(x, seen)
    pooled = np.concatenate([x, m0 + s0 * np.array([[1.0], [-1.0], [1.0], [-1.0]])])  # 4 frames: mean m0, var s0^2
    mean, std = st.stats()
    np.testing.assert_allclose(mean, pooled.mean(0), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(std, pooled.std(0), rtol=1e-5)


def test_bad_input_gives_clear_errors():
    route, query, _ = synthetic_walk()
    m, s = route_stats(route)
    with pytest.raises(ConfigError, match="unknown kind"):
        make_matcher("fast", route, m, s)
    mt = make_matcher("online", route, m, s)
    with pytest.raises(IntoerError, match="values"):
        mt.push(query[0][:10])
    with pytest.raises(ConfigError, match="k_plus_1"):
        FlowParams(k_plus_1=0)


@pytest.mark.parametrize("pace", [0.5, 1.0, 2.0])
def test_online_tracks_walks_slower_or_faster_than_the_recording(pace):
    rng = np.random.default_rng(4)
    route, _, _ = synthetic_walk(seed=4)
    truth = (5 + np.arange(0, 100 if pace < 1 else 50) * pace).astype(int)
    truth = truth[truth < len(route)]
    query = route[truth] + 2.0 + 0.6 * rng.normal(size=(truth.size, route.shape[1])).astype(np.float32)
    m, s = route_stats(route)
    res = make_matcher("online", route, m, s).run(query)
    pred = np.array([-1 if r.route_index is None else r.route_index for r in res])
    assert np.mean(np.abs(pred - truth) <= 2) > 0.9


def test_reset_forgets_the_window_so_position_is_found_from_new_frames_only():
    """After a camera gap the window restarts: the answer for the first new frame must not
    lean on frames seen before the gap (the core calls reset on "camera back")."""
    route, query, _ = synthetic_walk()
    m, s = route_stats(route)
    a = make_matcher("online", route, m, s, FlowParams())
    for x in query[:30]:
        a.push(x)
    a.reset()
    after = [a.push(x) for x in query[60:70]]
    b = make_matcher("online", route, m, s, FlowParams())
    for x in query[:30]:
        b._std.push(x)  # same running statistics, empty window
    fresh = [b.push(x) for x in query[60:70]]
    assert [r.route_index for r in after] == [r.route_index for r in fresh]
    assert [r.confidence for r in after] == [r.confidence for r in fresh]
