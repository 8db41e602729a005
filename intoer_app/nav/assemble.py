"""Build the navigation core from files and settings (the one place that wires parts).

What goes through here: ``intoer navigate`` and ``intoer replay`` (live and replayed
walks), ``intoer demo``, ``intoer bench``'s loop, and every evaluation of the shipped
matchers -- ``intoer eval`` (online, offline, single), ``benchmarks/match_accuracy.py``,
the studies (``benchmarks/study_common``) and the guidance walks -- through
``evaluation/product_walk.py``, which records the route with ``record_route`` and
navigates it with ``build_pipeline`` + ``run_walk``. So a replay, an evaluation and a
live walk localize with the same code. Two things evaluate without a route file and say
so: ``product_walk.walk_rows`` (descriptors a route file cannot hold, via
:func:`assemble` on an in-memory route) and SeqSLAM (``evaluation/runner.py``, not a
product matcher).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from intoer_app.embed.embedder import Embedder
from intoer_app.match import make_matcher
from intoer_app.match.params import FlowParams
from intoer_app.nav.core import NavigationCore
from intoer_app.nav.policy import CuePolicy, PolicySettings, RouteFacts
from intoer_app.route.model import Route
from intoer_app.route.store import load_route


@dataclass
class Pipeline:
    embedder: Embedder
    route: Route
    core: NavigationCore


def route_matcher(route: Route, embedder: Embedder, kind: str, params: FlowParams):
    """The matcher for ``route``: the route's own stats and recording times, and its
    descriptors -- as stored (8-bit codes) for the online matcher, which never expands
    the route to floats, decoded for the others."""
    if kind == "online" and route.codes.dtype == np.uint8:
        return make_matcher(kind, route.codes, route.mean, route.std, params,
                            route_times=route.timestamps, code_map=embedder.code_map(),
                            prepared=route.index)
    return make_matcher(kind, embedder.decode(route.codes), route.mean, route.std, params,
                        route_times=route.timestamps)


def assemble(route: Route, embedder: Embedder, *, matcher: str = "online",
             params: FlowParams | None = None, policy: PolicySettings | None = None,
             frame_spacing_m: float | None = None) -> Pipeline:
    """Matcher, cue policy and core for a loaded ``route``."""
    m = route_matcher(route, embedder, matcher, params or FlowParams())
    # the matcher holds the stored index in its own 8-bit form: the file's floats go
    # (18 MB on a one-hour route)
    route = replace(route, index=None)
    spacing = frame_spacing_m if frame_spacing_m is not None else route.meta.get("frame_spacing_m")
    facts = RouteFacts.from_route(route, frame_spacing_m=spacing)
    core = NavigationCore(route, embedder, m, CuePolicy(facts, policy or PolicySettings()))
    return Pipeline(embedder, route, core)


def build_pipeline(route_path: Path, *, model_dir: Path | None = None, matcher: str = "online",
                   params: FlowParams | None = None, policy: PolicySettings | None = None,
                   frame_spacing_m: float | None = None, embedder: Embedder | None = None) -> Pipeline:
    """Load the route file (refusing another model's) and :func:`assemble` its pipeline."""
    embedder = embedder or Embedder(model_dir)
    route = load_route(Path(route_path), expected_manifest_sha256=embedder.manifest_sha256)
    return assemble(route, embedder, matcher=matcher, params=params, policy=policy,
                    frame_spacing_m=frame_spacing_m)
