"""The route as plain data, as the matcher and cue policy consume it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from intoer_app.capture.frame import GnssFix


@dataclass(frozen=True)
class Landmark:
    """A recorded landmark: ``kind`` is a category (door, crossing, turn...), ``label``
    the words spoken for it ("main door")."""

    frame_index: int
    kind: str
    label: str


@dataclass
class Route:
    """A recorded route loaded from its SQLite file.

    ``codes`` are the stored uint8 descriptors, one row per route frame; ``mean`` and
    ``std`` are the per-dimension statistics of the decoded descriptors over the whole
    route (seed 004 Eq. 5), used to standardize the route side of every similarity.
    """

    name: str
    manifest_sha256: str
    codes: np.ndarray  # (N, D) uint8
    timestamps: np.ndarray  # (N,) float64 seconds
    landmarks: list[Landmark] = field(default_factory=list)
    gnss: list[GnssFix | None] = field(default_factory=list)
    mean: np.ndarray | None = None  # (D,) float32
    std: np.ndarray | None = None  # (D,) float32
    camera: str = ""
    created: str = ""
    meta: dict = field(default_factory=dict)
    # the matcher's index stored when the recording finished (match.route_vectors.
    # RouteIndex); None for older files, where the matcher computes it at start
    index: object = None

    def __len__(self) -> int:
        return int(self.codes.shape[0])
