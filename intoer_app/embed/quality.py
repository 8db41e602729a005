"""Frames that must not be matched, caught before they reach the network.

A covered lens, a dropped USB frame (all zeros) or a mis-sized buffer gives a descriptor
that matches nothing in particular yet may still land near some route place; the
navigation loop skips such frames with a message instead of cueing on them.
"""

from __future__ import annotations

import numpy as np

from intoer_app.errors import CaptureError

MIN_SIDE = 16  # px; smaller frames hold no usable structure
MIN_STD = 2.0  # grey-level std (0..255) below which a frame is treated as blank
MIN_MEAN = 4.0  # grey-level mean below which a frame is black but for a few specks (tunnel, night)


class FrameError(CaptureError):
    """A frame cannot be embedded (wrong type/shape, empty)."""


def frame_problem(image: object) -> str | None:
    """A short reason why ``image`` must not be embedded/matched, or None when it is fine.

    Expects the capture contract: HxWx3 uint8 BGR.
    """
    if image is None:
        return "no image"
    if not isinstance(image, np.ndarray):
        return f"not an image array ({type(image).__name__})"
    if image.dtype != np.uint8:
        return f"wrong pixel type {image.dtype} (expected uint8)"
    if image.ndim != 3 or image.shape[2] != 3:
        return f"wrong shape {image.shape} (expected HxWx3 BGR)"
    if image.size == 0:
        return "empty image"
    if min(image.shape[:2]) < MIN_SIDE:
        return f"image too small {image.shape[1]}x{image.shape[0]} (under {MIN_SIDE} px)"
    # subsample: a blank check needs no full-resolution pass
    step = max(1, min(image.shape[:2]) // 64)
    sample = image[::step, ::step].astype(np.float32)
    if float(sample.max()) == 0.0:
        return "all-black frame (camera not delivering or lens covered)"
    grey = sample.mean(axis=2)
    if float(grey.mean()) < MIN_MEAN:
        return "too dark to match (mean grey level under 4 of 255)"
    if float(grey.std()) < MIN_STD:
        return "near-constant frame (lens covered, glare or dark)"
    return None
