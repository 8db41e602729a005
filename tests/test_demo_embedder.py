"""The demo walk is a real place-recognition task for the shipped embedder and matcher.

Measured with the int8 ONNX model (skipped when ``models/`` has none): single frames
already find their place, the detour's frames look unlike any route frame, and the
online network-flow matcher meets the demo's quality bar against the ground truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.demo.check import matcher_report, single_frame_report, standardized_similarity
from intoer_app.demo.synthetic import generate_walk
from intoer_app.errors import IntoerError


@pytest.fixture(scope="module")
def described():
    from intoer_app.embed.embedder import Embedder

    try:
        embedder = Embedder()
    except IntoerError as exc:
        pytest.skip(f"no shipped model to describe frames with: {exc}")
    walk = generate_walk(seed=0, n_route=60)
    route = embedder.decode(embedder.embed_batch(walk.route_frames))
    query = embedder.decode(embedder.embed_batch(walk.query_frames))
    return walk, route, query


def test_single_frames_find_their_place_and_the_detour_stands_out(described) -> None:
    walk, route, query = described
    rep = single_frame_report(standardized_similarity(route, query), walk.gt)
    assert rep["recall_at_1"] >= 0.9
    assert rep["detour_best_sim_median"] < rep["on_route_best_sim_p10"]
    assert rep["detour_best_sim_max"] < rep["on_route_best_sim_median"]


def test_online_matcher_meets_the_demo_bar(described) -> None:
    walk, route, query = described
    rep = matcher_report(route, query, walk, ["online"])["online"]
    assert rep["precision"] >= 0.95 and rep["recall"] >= 0.9, rep
    assert rep["detour_frames_matched"] <= 2, rep
