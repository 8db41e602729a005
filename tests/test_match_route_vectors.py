"""The route kept as stored 8-bit codes (match/route_vectors.py), its stored index, and the
candidate-column mode, against the float computations they replace."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.match import FlowParams, kernel, make_matcher
from intoer_app.match.hidden_cost import far_cosine_spread, far_cosine_spread_vectors
from intoer_app.match.route_vectors import CodeMap, RouteIndex, RouteVectors
from intoer_app.match.similarity import standardize
from intoer_app.route.store import RouteWriter, load_route, route_statistics


@pytest.fixture(scope="module")
def embedder():
    from intoer_app.embed.embedder import Embedder
    from intoer_app.errors import IntoerError

    try:
        return Embedder()
    except IntoerError as exc:
        pytest.skip(f"no shipped model: {exc}")


def _codes(n: int, dim: int, seed: int = 0) -> np.ndarray:
    """Codes of a smooth walk: neighbouring frames alike, far ones not."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(0, 6, (n, dim)), axis=0) + rng.normal(128, 20, dim)
    return np.clip(walk, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_cosines_from_codes_equal_the_decoded_float_route(embedder, compiled, monkeypatch):
    if compiled and not kernel.available():
        pytest.skip("the compiled dot product was not built")
    if not compiled:
        monkeypatch.setattr(kernel, "available", lambda: False)
    codes = _codes(60, embedder.dim)
    desc = embedder.decode(codes)
    mean, std = route_statistics(desc)
    rv = RouteVectors(codes, mean, std, embedder.code_map())
    z = standardize(desc, mean, std)
    q = standardize(desc[17:18] + 0.01, mean, std)[0]
    assert np.allclose(rv.cos(q), z @ q, atol=2e-5)
    assert np.allclose(rv.cos(q, np.array([3, 40])), (z @ q)[[3, 40]], atol=2e-5)
    assert np.allclose(rv.z(np.array([5])), z[5:6], atol=2e-5)
    # the index ranks the true frame first for a query that is a route frame
    assert 17 in rv.nearest(q, 3)
    assert far_cosine_spread_vectors(rv) == pytest.approx(far_cosine_spread(z), abs=1e-5)


def test_the_index_is_stored_when_the_route_finishes_and_used_as_is(tmp_path, embedder, monkeypatch):
    codes = _codes(80, embedder.dim, seed=1)
    path = tmp_path / "r.sqlite"
    w = RouteWriter(path, manifest_sha256=embedder.manifest_sha256, dim=embedder.dim)
    for i, c in enumerate(codes):
        w.add_frame(float(i), c, b"", None)
    w.finish(embedder.decode)
    route = load_route(path)
    assert isinstance(route.index, RouteIndex)
    fresh = RouteVectors(codes, route.mean, route.std, embedder.code_map())
    assert np.allclose(route.index.norm, fresh.norm, rtol=1e-5)
    # the same index up to the signs of the axes (SVD): the same approximate cosines
    assert np.allclose(route.index.proj @ route.index.proj.T, fresh.index @ fresh.index.T, atol=1e-4)
    assert route.index.spread == pytest.approx(fresh.spread, abs=1e-4)
    monkeypatch.setattr(RouteVectors, "_principal_axes", lambda self: pytest.fail("recomputed"))
    stored = RouteVectors(codes, route.mean, route.std, embedder.code_map(), route.index)
    assert np.allclose(stored.index, route.index.proj, rtol=1e-6, atol=0)  # held in 8 bits, as stored
    q = fresh.z(np.array([33]))[0]
    assert np.array_equal(stored.nearest(q, 5), np.sort(fresh.nearest(q, 5)))


def test_online_matcher_on_codes_answers_as_on_decoded_floats(embedder):
    codes = _codes(50, embedder.dim, seed=2)
    desc = embedder.decode(codes)
    mean, std = route_statistics(desc)
    rng = np.random.default_rng(3)
    query = desc[5:45] + rng.normal(0, 0.02, desc[5:45].shape).astype(np.float32)
    on_floats = make_matcher("online", desc, mean, std).run(query)
    on_codes = make_matcher("online", codes, mean, std, code_map=embedder.code_map()).run(query)
    a = [r.route_index for r in on_floats]
    b = [r.route_index for r in on_codes]
    assert sum(x == y for x, y in zip(a, b)) >= len(a) - 1
    assert sum(x is not None and abs(x - (5 + i)) <= 2 for i, x in enumerate(b)) >= 35


def test_candidate_columns_follow_a_walk_as_every_column_does():
    """On a long route (sparse mode on), a walk along it gets the same answers."""
    rng = np.random.default_rng(4)
    n, dim = 400, 256
    route = (np.cumsum(rng.normal(0, 1, (n, dim)), axis=0) * 0.3).astype(np.float32)
    mean, std = route.mean(0), route.std(0) + 1e-3
    truth = np.arange(120, 260)
    query = route[truth] + rng.normal(0, 0.3, (truth.size, dim)).astype(np.float32)
    p = FlowParams(c=0.9, still_cosine=1.0)  # a smooth synthetic: every frame counts
    every = make_matcher("online", route, mean, std, p).run(query)
    some_m = make_matcher("online", route, mean, std, p.with_(candidates="auto"))
    assert some_m._sparse
    some = some_m.run(query)
    same = sum(a.route_index == b.route_index for a, b in zip(every, some))
    assert same >= len(every) - 2
    held = some_m._state.m.shape[1]
    assert held < some_m._sub.n_sub / 2  # it really steps fewer columns


def test_a_code_map_only_goes_with_the_online_matcher(embedder):
    from intoer_app.errors import ConfigError

    codes = _codes(30, embedder.dim)
    mean, std = route_statistics(embedder.decode(codes))
    with pytest.raises(ConfigError, match="decoded"):
        make_matcher("offline", codes, mean, std, code_map=embedder.code_map())
    assert isinstance(embedder.code_map(), CodeMap)
