"""The online matcher on a real traverse: feeding frames one by one == one call."""

from __future__ import annotations

import numpy as np

from conftest import dataset, embedded, folder_images
from intoer_app.embed.embedder import Embedder
from intoer_app.match import FlowParams, make_matcher
from intoer_app.route.store import route_statistics


def _descs(embedder: Embedder, folder, limit=None) -> np.ndarray:
    return embedded(embedder, folder_images(folder, slice(limit)))


def test_online_prefix_of_real_traverse_push_equals_run():
    corridor = dataset("corridor")
    embedder = Embedder()
    route = _descs(embedder, corridor / "ref")
    query = _descs(embedder, corridor / "query", limit=45)
    mean, std = route_statistics(route)
    batch = make_matcher("online", route, mean, std, FlowParams()).run(query)
    live = make_matcher("online", route, mean, std, FlowParams())
    one_by_one = [live.push(q) for q in query]
    assert one_by_one == batch
    # and the answers are real positions, not a constant
    positions = [r.route_index for r in batch if r.route_index is not None]
    assert len(set(positions)) > 10
