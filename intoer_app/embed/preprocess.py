"""Frame -> network input, shared by the runtime embedder and the model build.

One function, so calibration frames at build time and camera frames at run time go
through exactly the same resize and colour handling. The ImageNet mean/std normalization
lives inside the ONNX graph, so the runtime only resizes, reorders and casts.
"""

from __future__ import annotations

import cv2
import numpy as np

#: ImageNet statistics in 0..1 RGB; applied inside the exported graph.
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

#: Written into the manifest so a reader knows how frames were prepared.
RESIZE_RULE = "cv2.resize of the whole frame to HxW (no crop); INTER_AREA when shrinking both sides, else INTER_LINEAR"


def input_size_hw(size: int | tuple[int, int] | list[int]) -> tuple[int, int]:
    """Normalize an input size (int = square) to (height, width)."""
    if isinstance(size, int):
        return (size, size)
    h, w = (int(v) for v in size)
    return (h, w)


def to_input(image_bgr: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """HxWx3 uint8 BGR frame -> float32 (3, H, W) RGB in 0..255 for the graph's input."""
    h, w = size_hw
    src_h, src_w = image_bgr.shape[:2]
    interp = cv2.INTER_AREA if (src_h >= h and src_w >= w) else cv2.INTER_LINEAR
    resized = cv2.resize(image_bgr, (w, h), interpolation=interp)
    rgb = resized[:, :, ::-1]
    return np.ascontiguousarray(rgb.transpose(2, 0, 1), dtype=np.float32)
