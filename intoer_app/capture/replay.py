"""Replay backends: sorted image folders and video files.

Every walk can be replayed through the same Camera interface a live device uses, which
is what lets tests and benchmarks run the real navigation core without hardware.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import cv2
import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.errors import CaptureError

log = logging.getLogger(__name__)

# Frame.extra key: why the source could not decode this frame. Such a frame carries no
# image and goes down the same skip-and-count path as a blank one (embed.quality), so
# one bad file never stops a recording or a walk.
UNREADABLE = "unreadable"

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".ppm", ".pgm", ".tif", ".tiff", ".webp"}


def list_images(folder: Path) -> list[Path]:
    """Image files of ``folder`` in lexicographic order (= traverse order for padded names)."""
    if not folder.is_dir():
        raise CaptureError(f"{folder}: not a folder of images")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise CaptureError(f"{folder}: folder has no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return files


def read_image(path: Path) -> np.ndarray:
    """Decode one image as BGR uint8, failing with a message naming the file."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise CaptureError(f"{path}: not a readable image")
    return image


def decoded_frame(seq: int, timestamp: float, path: Path, **fields) -> Frame:
    """The frame stored in ``path``; a 0-byte, truncated or non-image file gives a frame
    with no image and the reason under ``extra[UNREADABLE]`` (logged), not an exception."""
    try:
        if _truncated_jpeg(path):
            # OpenCV decodes the part that arrived and fills the rest with grey: a frame
            # that would be matched as if it were a real view
            raise CaptureError(f"{path}: truncated JPEG (no end-of-image marker)")
        image = read_image(path)
    except CaptureError as exc:
        log.warning("%s; frame %d skipped", exc, seq)
        return Frame(seq=seq, timestamp=timestamp, image=None, source=path.name,
                     extra={UNREADABLE: str(exc)}, **fields)
    return Frame(seq=seq, timestamp=timestamp, image=image, source=path.name, **fields)


def _truncated_jpeg(path: Path) -> bool:
    """A JPEG whose end-of-image marker (FFD9, after any zero padding) is missing."""
    try:
        with path.open("rb") as fh:
            if fh.read(2) != b"\xff\xd8":
                return False
            fh.seek(0, 2)
            fh.seek(max(0, fh.tell() - 4096))
            return not fh.read().rstrip(b"\0").endswith(b"\xff\xd9")
    except OSError:
        return False  # read_image names the problem


class _Pacer:
    """Sleeps so that frames are delivered at their recorded rate when asked to."""

    def __init__(self, paced: bool) -> None:
        self.paced = paced
        self._t0_wall: float | None = None
        self._t0_src = 0.0

    def wait(self, src_time: float) -> None:
        if not self.paced:
            return
        now = time.monotonic()
        if self._t0_wall is None:
            self._t0_wall, self._t0_src = now, src_time
            return
        delay = (src_time - self._t0_src) - (now - self._t0_wall)
        if delay > 0:
            time.sleep(delay)


class ImageFolderCamera:
    """Frames from a folder of images, sorted by name, at a nominal ``fps``."""

    def __init__(self, folder: Path, fps: float = 10.0, paced: bool = False) -> None:
        self.folder = Path(folder)
        self.fps = fps
        self.name = f"folder:{self.folder}"
        self._pacer = _Pacer(paced)
        self._files: list[Path] = []
        self._i = 0

    def open(self) -> None:
        self._files = list_images(self.folder)
        self._i = 0

    def __len__(self) -> int:
        return len(self._files or list_images(self.folder))

    def read(self) -> Frame | None:
        if self._i >= len(self._files):
            return None
        path = self._files[self._i]
        ts = self._i / self.fps
        self._pacer.wait(ts)
        frame = decoded_frame(self._i, ts, path)
        self._i += 1
        return frame

    def close(self) -> None:
        self._files = []


class VideoFileCamera:
    """Frames decoded from a video file with OpenCV, timestamps from the container."""

    def __init__(self, path: Path, paced: bool = False) -> None:
        self.path = Path(path)
        self.name = f"video:{self.path}"
        self._pacer = _Pacer(paced)
        self._cap: cv2.VideoCapture | None = None
        self._seq = 0
        self._fps = 30.0

    def open(self) -> None:
        if not self.path.is_file():
            raise CaptureError(f"{self.path}: video file not found")
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise CaptureError(f"{self.path}: cannot decode video")
        self._fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
        self._cap, self._seq = cap, 0

    def read(self) -> Frame | None:
        assert self._cap is not None, "open() first"
        ok, image = self._cap.read()
        if not ok:
            if self._seq == 0:
                raise CaptureError(f"{self.path}: video has no frames")
            return None
        ts = self._seq / self._fps
        self._pacer.wait(ts)
        frame = Frame(seq=self._seq, timestamp=ts, image=image, source=self.path.name)
        self._seq += 1
        return frame

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
