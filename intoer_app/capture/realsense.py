"""Intel RealSense D4xx through pyrealsense2 (the optional ``realsense`` extra).

The module is imported only when this camera is opened, so the app installs and runs
without librealsense; asking for it without the package is a one-line CaptureError.
Depth is aligned to colour with ``rs.align`` and converted to millimetres.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.capture.reconnect import Backoff, LiveCamera
from intoer_app.errors import CameraLibraryMissing

INSTALL_HINT = "pip install 'intoer_app[realsense]'"
LINK_ERROR_MARKERS = ("didn't arrive", "no device connected", "disconnected", "device_lost",
                      "failed to set power state", "usb", "xioctl", "frame didn't arrive")


def import_pyrealsense2() -> Any:
    try:
        import pyrealsense2  # noqa: PLC0415 - optional extra
    except ImportError:
        raise CameraLibraryMissing(f"realsense: pyrealsense2 is not installed; {INSTALL_HINT}") from None
    return pyrealsense2


class RealSenseCamera(LiveCamera):
    """Colour (+ optional aligned depth) frames from a RealSense; ``serial`` picks one."""

    def __init__(self, serial: str | None = None, *, width: int = 640, height: int = 480,
                 fps: float = 10.0, depth: bool = False, read_timeout_s: float = 3.0,
                 backoff: Backoff | None = None, on_event=None, rs_module: Any = None) -> None:
        super().__init__(backoff=backoff, on_event=on_event, width=width, height=height, fps=fps)
        self.serial = serial or None
        self.want_depth = depth
        self.read_timeout_s = read_timeout_s
        self.name = f"realsense:{self.serial}" if self.serial else "realsense"
        self._rs = rs_module
        self._pipe = None
        self._align = None
        self._depth_mm_per_unit = 1.0

    def _connect(self) -> None:
        rs = self._rs = self._rs or import_pyrealsense2()
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        fps = int(round(self.fps))
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.bgr8, fps)
        if self.want_depth:
            config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, fps)
        pipe = rs.pipeline()
        profile = pipe.start(config)
        self._pipe = pipe
        if self.want_depth:
            scale = profile.get_device().first_depth_sensor().get_depth_scale()  # m per unit
            self._depth_mm_per_unit = float(scale) * 1000.0
            self._align = rs.align(rs.stream.color)

    def _grab(self) -> Frame | None:
        frames = self._pipe.wait_for_frames(int(self.read_timeout_s * 1000))
        if self._align is not None:
            frames = self._align.process(frames)
        color = frames.get_color_frame()
        if not color:
            raise RuntimeError("frame didn't arrive: frameset had no colour frame")
        image = np.asanyarray(color.get_data()).copy()
        frame = Frame(seq=0, timestamp=color.get_timestamp() / 1000.0, image=image,
                      source=self.name, extra={"device_seq": int(color.get_frame_number())})
        if self._align is not None:
            depth = frames.get_depth_frame()
            if depth:
                raw = np.asanyarray(depth.get_data()).astype(np.float32) * self._depth_mm_per_unit
                frame.depth = np.clip(raw, 0, 65535).astype(np.uint16)
        return frame

    def _disconnect(self) -> None:
        pipe, self._pipe, self._align = self._pipe, None, None
        if pipe is not None:
            pipe.stop()

    def _is_link_error(self, exc: BaseException) -> bool:
        rs_error = getattr(self._rs, "error", None)
        if isinstance(rs_error, type) and isinstance(exc, rs_error):
            return True
        return isinstance(exc, RuntimeError) and any(m in str(exc).lower()
                                                      for m in LINK_ERROR_MARKERS)


def list_realsense_devices(rs_module: Any = None) -> list[dict[str, str]]:
    """Connected RealSense devices (serial, name); [] when pyrealsense2 is absent
    (``intoer devices`` asks ``library_installed`` first to tell the two apart)."""
    try:
        rs = rs_module or import_pyrealsense2()
    except CameraLibraryMissing:
        return []
    found = []
    for dev in rs.context().query_devices():
        found.append({"id": str(dev.get_info(rs.camera_info.serial_number)),
                      "name": str(dev.get_info(rs.camera_info.name))})
    return found
