"""``make_matcher``: one entry point for the app to build a matcher by name."""

from __future__ import annotations

import numpy as np

from intoer_app.errors import ConfigError
from intoer_app.match.base import Matcher
from intoer_app.match.offline import OfflineFlowMatcher
from intoer_app.match.online import OnlineFlowMatcher
from intoer_app.match.params import FlowParams
from intoer_app.match.single import SingleFrameMatcher

KINDS = {"online": OnlineFlowMatcher, "offline": OfflineFlowMatcher, "single": SingleFrameMatcher}


def make_matcher(kind: str, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None, route_times: np.ndarray | None = None,
                 code_map=None, prepared=None) -> Matcher:
    """``kind``: online (live walks), offline (whole recorded walk, the paper), single
    (nearest neighbour + ratio test, the paper's baseline). ``route_times``: the route
    frames' recording timestamps, for the flow matchers' time axis (``FlowParams.fill_gaps``).
    ``code_map``: ``route_desc`` are the stored uint8 codes (online matcher only);
    ``prepared``: the route file's stored index (``route_vectors.RouteIndex``)."""
    if kind not in KINDS:
        raise ConfigError(f"matcher: unknown kind {kind!r}, choose one of {', '.join(KINDS)}")
    extra = {k: v for k, v in (("code_map", code_map), ("prepared", prepared)) if v is not None}
    if extra and kind != "online":
        raise ConfigError(f"matcher: {kind} takes decoded descriptors, not codes")
    return KINDS[kind](route_desc, np.asarray(route_mean, np.float32), np.asarray(route_std, np.float32),
                       params or FlowParams(), route_times=route_times, **extra)
