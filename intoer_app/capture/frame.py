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


@dataclass(frozen=True)
class Motion:
    """How the camera moved over the ``window_s`` seconds up to a frame, from its IMU:
    the spread (standard deviation, m/s^2) of the acceleration's magnitude over
    ``samples`` accelerometer readings. A walker's steps shake a body-worn camera by
    metres a second squared at about two steps a second; standing, what is left is the
    body's sway and the sensor's noise (``match/standing.py`` decides which)."""

    accel_std: float
    samples: int
    window_s: float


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
    motion: Motion | None = None  # from the camera's IMU, where it has one
    source: str = ""
    extra: dict = field(default_factory=dict)
