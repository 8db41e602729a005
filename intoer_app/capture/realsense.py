"""Intel RealSense D4xx through pyrealsense2 (the optional ``realsense`` extra).

The module is imported only when this camera is opened, so the app installs and runs
without librealsense; asking for it without the package is a one-line CaptureError.
Depth is aligned to colour with ``rs.align`` and converted to millimetres.

With ``imu=True`` (the default) a D435i/D455 also streams its accelerometer, and each
frame carries the last second's summary (``Frame.motion``, ``capture/motion.py``), as
the OAK backend does. The accelerometer runs in a second ``rs.pipeline`` on the same
device, started with a callback: librealsense never syncs motion streams with colour,
and a pipeline's output queue holds one frameset, so ``wait_for_frames`` or
``poll_for_frames`` would hand over one reading per colour frame (10 a second, too few
for a verdict) and drop the rest; the callback sees every reading (63-250 a second).
Motion and colour timestamps share the device's clock domain (global time, ms); were
they ever apart, the window would hold no reading at a frame's time and give no
summary, so the view decides. A device without a motion module (D415, D435) or whose
motion stream fails to start streams colour without it, once warned.
"""

from __future__ import annotations

import logging
from collections import deque
from typing import Any, Callable

import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.capture.motion import MotionWindow
from intoer_app.capture.reconnect import Backoff, LiveCamera
from intoer_app.errors import CameraLibraryMissing

log = logging.getLogger(__name__)

INSTALL_HINT = "pip install 'intoer_app[realsense]'"
LINK_ERROR_MARKERS = ("didn't arrive", "no device connected", "disconnected", "device_lost",
                      "failed to set power state", "usb", "xioctl", "frame didn't arrive")
ACCEL_BUFFER = 1024  # readings between two grabs: 4 s at 250 Hz, so a slow frame loses none


def import_pyrealsense2() -> Any:
    try:
        import pyrealsense2  # noqa: PLC0415 - optional extra
    except ImportError:
        raise CameraLibraryMissing(f"realsense: pyrealsense2 is not installed; {INSTALL_HINT}") from None
    return pyrealsense2


class RealSenseCamera(LiveCamera):
    """Colour (+ optional aligned depth) frames from a RealSense; ``serial`` picks one."""

    def __init__(self, serial: str | None = None, *, width: int = 640, height: int = 480,
                 fps: float = 10.0, depth: bool = False, imu: bool = True, read_timeout_s: float = 3.0,
                 backoff: Backoff | None = None, on_event=None, rs_module: Any = None) -> None:
        super().__init__(backoff=backoff, on_event=on_event, width=width, height=height, fps=fps)
        self.serial = serial or None
        self.want_depth = depth
        self.want_imu = imu
        self.read_timeout_s = read_timeout_s
        self.name = f"realsense:{self.serial}" if self.serial else "realsense"
        self._rs = rs_module
        self._pipe = None
        self._motion_pipe = None
        self._accel: deque[tuple[float, float, float, float]] = deque(maxlen=ACCEL_BUFFER)
        self._motion = MotionWindow()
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
        device = profile.get_device()
        if self.want_depth:
            scale = device.first_depth_sensor().get_depth_scale()  # m per unit
            self._depth_mm_per_unit = float(scale) * 1000.0
            self._align = rs.align(rs.stream.color)
        accel_hz = self._start_accel(device) if self.want_imu else None
        self._motion = MotionWindow()
        log.info("%s: streaming %dx%d @ %d fps%s%s", self.name, self.width, self.height, fps,
                 " + aligned depth" if self.want_depth else "",
                 f" + IMU at {accel_hz} Hz" if accel_hz else "")

    def _start_accel(self, device) -> int | None:
        """The accelerometer in its own pipeline (its rate left to the device: 63/250 Hz
        on a D435i, 100/200 on a D455); None, once warned, where there is none."""
        rs = self._rs
        if not any(s.is_motion_sensor() for s in device.query_sensors()):
            return self._without_imu(f"this {device.get_info(rs.camera_info.name)} has none")
        config = rs.config()
        config.enable_device(self.serial or device.get_info(rs.camera_info.serial_number))
        config.enable_stream(rs.stream.accel)
        readings: deque[tuple[float, float, float, float]] = deque(maxlen=ACCEL_BUFFER)
        pipe = rs.pipeline()
        try:
            profile = pipe.start(config, _accel_sink(readings))
        except Exception as exc:
            if self._is_link_error(exc):
                raise
            return self._without_imu(str(exc))
        self._motion_pipe, self._accel = pipe, readings
        return int(profile.get_stream(rs.stream.accel).fps())

    def _without_imu(self, why: str) -> None:
        log.warning("%s: starting without the IMU (%s); standing is judged from the view",
                    self.name, why)
        self.want_imu = False

    def _grab(self) -> Frame | None:
        frames = self._pipe.wait_for_frames(int(self.read_timeout_s * 1000))
        if self._align is not None:
            frames = self._align.process(frames)
        color = frames.get_color_frame()
        if not color:
            raise RuntimeError("frame didn't arrive: frameset had no colour frame")
        image = np.asanyarray(color.get_data()).copy()
        ts = color.get_timestamp() / 1000.0
        frame = Frame(seq=0, timestamp=ts, image=image,
                      source=self.name, extra={"device_seq": int(color.get_frame_number())})
        if self._align is not None:
            depth = frames.get_depth_frame()
            if depth:
                raw = np.asanyarray(depth.get_data()).astype(np.float32) * self._depth_mm_per_unit
                frame.depth = np.clip(raw, 0, 65535).astype(np.uint16)
        if self._motion_pipe is not None:
            while self._accel:  # the callback only appends, this thread only takes
                self._motion.add(*self._accel.popleft())
            frame.motion = self._motion.at(ts)
        return frame

    def _disconnect(self) -> None:
        pipe, motion_pipe = self._pipe, self._motion_pipe
        self._pipe = self._motion_pipe = self._align = None
        try:
            if motion_pipe is not None:
                motion_pipe.stop()
        finally:
            if pipe is not None:
                pipe.stop()

    def _is_link_error(self, exc: BaseException) -> bool:
        rs_error = getattr(self._rs, "error", None)
        if isinstance(rs_error, type) and isinstance(exc, rs_error):
            return True
        return isinstance(exc, RuntimeError) and any(m in str(exc).lower()
                                                      for m in LINK_ERROR_MARKERS)


def _accel_sink(readings: deque) -> Callable[[Any], None]:
    """The motion pipeline's callback, on librealsense's thread: each reading copied out
    at once (frames belong to the SDK's pool) as (seconds, x, y, z in m/s^2). Each
    connection has its own deque, so a late reading of a stopped pipeline goes nowhere."""
    def on_frame(frame) -> None:
        if frame.is_motion_frame():
            a = frame.as_motion_frame().get_motion_data()
            readings.append((frame.get_timestamp() / 1000.0, a.x, a.y, a.z))
    return on_frame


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
