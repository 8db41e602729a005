"""The matcher interface shared by the online, offline and single-frame matchers."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from intoer_app.errors import ConfigError
from intoer_app.match.result import MatchResult


class Matcher(Protocol):
    """Feeds query descriptors (decoded float32, one per frame) and answers per frame."""

    def push(self, desc: np.ndarray, timestamp: float = 0.0, motion=None) -> MatchResult:
        """``motion``: the camera's ``Frame.motion`` (IMU), used by the online matcher
        to tell standing from walking; the others take it and ignore it."""

    def run(self, descs: np.ndarray) -> list[MatchResult]: ...


def check_route(route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray) -> np.ndarray:
    """Validated float32 (N, D) route descriptors; the statistics must match D."""
    return _checked(np.asarray(route_desc, np.float32), route_mean, route_std)


def _checked(r: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray) -> np.ndarray:
    if r.ndim != 2 or r.shape[0] == 0:
        raise ConfigError(f"matcher: route descriptors must be a non-empty (N, D) array, got shape {r.shape}")
    for name, v in (("mean", route_mean), ("std", route_std)):
        if np.shape(v) != (r.shape[1],):
            raise ConfigError(f"matcher: route {name} has shape {np.shape(v)}, expected ({r.shape[1]},)")
    return r


def check_query(desc: np.ndarray, dim: int) -> np.ndarray:
    """One query descriptor as float32 (D,), or a clear error."""
    x = np.asarray(desc, np.float32).reshape(-1)
    if x.size != dim:
        raise ConfigError(f"matcher: query descriptor has {x.size} values, the route has {dim}")
    if not np.all(np.isfinite(x)):
        raise ConfigError("matcher: query descriptor contains NaN or inf")
    return x


def check_route_rows(route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray) -> np.ndarray:
    """``check_route`` that keeps uint8 codes as they are (no float copy of the route)."""
    r = np.asarray(route_desc)
    return _checked(r, route_mean, route_std) if r.dtype == np.uint8 else check_route(r, route_mean, route_std)
