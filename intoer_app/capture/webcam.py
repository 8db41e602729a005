"""USB/V4L2 webcams (and, for development, any path or URL OpenCV can open).

``cv2.VideoCapture`` accepts a device index, a file path or a stream URL alike, so the
same backend serves a cheap UVC camera on the device and a recorded clip in a test.
A device or stream that stops delivering is treated as a lost link and reopened; a
regular file simply ends.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2

from intoer_app.capture.frame import Frame
from intoer_app.capture.reconnect import Backoff, LinkLost, LiveCamera
from intoer_app.errors import CaptureError


def parse_webcam_source(arg: str | int | None) -> int | str:
    """``"2"`` -> device 2, ``""``/None -> device 0, anything else is a path or URL."""
    if arg is None or arg == "":
        return 0
    if isinstance(arg, int):
        return arg
    return int(arg) if arg.isdigit() else arg


class WebcamCamera(LiveCamera):
    """Frames from ``cv2.VideoCapture(source)``; BGR, resized to ``width`` x ``height``."""

    def __init__(self, source: int | str = 0, *, width: int = 640, height: int = 480,
                 fps: float = 10.0, backoff: Backoff | None = None, on_event=None,
                 max_failed_reads: int = 5) -> None:
        super().__init__(backoff=backoff, on_event=on_event, width=width, height=height, fps=fps)
        self.source = parse_webcam_source(source)
        self.is_file = isinstance(self.source, str) and Path(self.source).is_file()
        self.live = not self.is_file  # a video file replays with its own timestamps
        self.name = f"webcam:{self.source}"
        self.max_failed_reads = max_failed_reads
        self._cap: cv2.VideoCapture | None = None

    def _connect(self) -> None:
        if isinstance(self.source, str) and "://" not in self.source and not self.is_file:
            raise CaptureError(f"{self.source}: no such video device or file")
        cap = cv2.VideoCapture(self.source)
        if not cap.isOpened():
            cap.release()
            raise CaptureError(f"{self.name}: cannot open (is the camera plugged in and free?)")
        if not self.is_file:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            cap.set(cv2.CAP_PROP_FPS, self.fps)
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # newest frame, not a backlog
        self._cap = cap

    def _grab(self) -> Frame | None:
        assert self._cap is not None
        for _ in range(self.max_failed_reads):
            ok, image = self._cap.read()
            if ok and image is not None and image.size:
                break
            if self.is_file:
                return None
            time.sleep(0.02)
        else:
            raise LinkLost(f"{self.name}: no frames after {self.max_failed_reads} reads")
        if self.is_file:
            ts = self._cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
        else:
            ts = time.monotonic()
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        if image.shape[1] != self.width or image.shape[0] != self.height:
            image = cv2.resize(image, (self.width, self.height), interpolation=cv2.INTER_AREA)
        return Frame(seq=0, timestamp=ts, image=image, source=self.name)

    def _disconnect(self) -> None:
        if self._cap is not None:
            cap, self._cap = self._cap, None
            cap.release()
