"""The plain data that leaves the capture stage."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GnssFix:
    """Latest GNSS fix attached to a frame; ``age_s`` says how stale it is."""

    lat: float
    lon: float
    quality: int = 1
    satellites: int = 0
    hdop: float | None = None
    age_s: float = 0.0


@dataclass
class Frame:
    """One camera frame.

    ``timestamp`` is seconds on the source's clock (monotonic for live cameras, the
    recorded time for replays), so a replayed walk keeps its original pacing.
    """

    seq: int
    timestamp: float
    image: np.ndarray  # HxWx3 uint8, BGR (OpenCV order)
    depth: np.ndarray | None = None  # HxW uint16 millimetres, aligned to image
    gnss: GnssFix | None = None
    source: str = ""
    extra: dict = field(default_factory=dict)
