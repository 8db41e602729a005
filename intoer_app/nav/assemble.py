"""Build the navigation core from files and settings (the one place that wires parts).

``intoer navigate``, ``intoer replay``, ``intoer demo`` and ``intoer eval`` all go
through here, so a replay, an evaluation and a live walk localize with the same code.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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
    """The matcher for ``route``: decoded route descriptors + the route's own stats and
    recording times."""
    return make_matcher(kind, embedder.decode(route.codes), route.mean, route.std, params,
                        route_times=route.timestamps)


def build_pipeline(route_path: Path, *, model_dir: Path | None = None, matcher: str = "online",
                   params: FlowParams | None = None, policy: PolicySettings | None = None,
                   frame_spacing_m: float | None = None, embedder: Embedder | None = None) -> Pipeline:
    embedder = embedder or Embedder(model_dir)
    route = load_route(Path(route_path), expected_manifest_sha256=embedder.manifest_sha256)
    m = route_matcher(route, embedder, matcher, params or FlowParams())
    spacing = frame_spacing_m if frame_spacing_m is not None else route.meta.get("frame_spacing_m")
    facts = RouteFacts.from_route(route, frame_spacing_m=spacing)
    core = NavigationCore(route, embedder, m, CuePolicy(facts, policy or PolicySettings()))
    return Pipeline(embedder, route, core)
