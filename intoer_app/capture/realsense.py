"""Intel RealSense D4xx through pyrealsense2 (the optional ``realsense`` extra).

The module is imported only when this camera is opened, so the app installs and runs
without librealsense; asking for it without the package is a one-line CaptureError.
Depth is aligned to colour with ``rs.align`` and converted to millimetres.

With ``imu=True`` (the default) a D435i/D455 also streams its accelerometer, and each
frame carries the last second's summary (``Frame.motion``, ``capture/motion.py``), as
the OAK backend does. One pipeline carries both, started with a callback (librealsense's
own advice, its ``rs-callback`` example: a second pipeline on the same D435i fails to
resolve or starves one of the two, librealsense issues 6404, 6370, 5628). The pipeline
never syncs motion with colour, so the callback gets every accelerometer reading as its
own frame (63-250 a second) and the colour framesets apart; those go through the SDK's
``frame_queue`` (which keeps them past the callback and drops the oldest when full) to
``_grab``. Motion and colour timestamps share the device's clock domain (global time,
ms); were they ever apart, the window would hold no reading at a frame's time and give
no summary, so the view decides. A device without a motion module (D415, D435) or whose
accelerometer fails to start streams colour without it, once warned.
"""

from __future__ import annotations

import logging
from collections import deque
from typing import Any, Callable

import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.capture.motion import MotionWindow, warn_without_imu
from intoer_app.capture.reconnect import Backoff, LiveCamera
from intoer_app.errors import CameraLibraryMissing

log = logging.getLogger(__name__)

INSTALL_HINT = "pip install 'intoer_app[realsense]'"
LINK_ERROR_MARKERS = ("didn't arrive", "no device connected", "disconnected", "device_lost",
                      "failed to set power state", "usb", "xioctl", "frame didn't arrive",
                      "did not arrive")  # the last: a frame queue's timeout
ACCEL_BUFFER = 1024  # readings between two grabs: 4 s at 250 Hz, so a slow frame loses none
FRAME_QUEUE = 2  # colour framesets held for _grab: the newest, and one being taken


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
        self._frames = None  # the callback's colour framesets (with the IMU), else None
        self._accel: deque[tuple[float, float, float, float]] = deque(maxlen=ACCEL_BUFFER)
        self._motion = MotionWindow()
        self._align = None
        self._depth_mm_per_unit = 1.0

    def _config(self, rs: Any, accel: bool) -> Any:
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        fps = int(round(self.fps))
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.bgr8, fps)
        if self.want_depth:
            config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, fps)
        if accel:  # its rate left to the device: 63/250 Hz on a D435i, 100/200 on a D455
            config.enable_stream(rs.stream.accel)
        return config

    def _connect(self) -> None:
        rs = self._rs = self._rs or import_pyrealsense2()
        if self.want_imu and not self._has_motion_module(rs):
            self._without_imu("this camera has none")
        pipe, profile, imu_error = rs.pipeline(), None, None
        if self.want_imu:
            frames, readings = rs.frame_queue(FRAME_QUEUE, keep_frames=True), deque(maxlen=ACCEL_BUFFER)
            try:
                profile = pipe.start(self._config(rs, True), _sorter(frames, readings))
                self._frames, self._accel = frames, readings
            except Exception as exc:  # noqa: BLE001 - colour alone decides, below
                imu_error = exc
        if profile is None:
            # Colour alone: the IMU is a help, the camera is the product. A D435i on a
            # USB 2 link may fail to start with its accelerometer with an error that reads
            # like a lost link; if colour alone fails too, the link is lost: raised, and
            # the next connection tries the IMU again.
            self._frames = None
            profile = pipe.start(self._config(rs, False))
            if imu_error is not None:
                self._without_imu(str(imu_error))
        self._pipe = pipe
        if self.want_depth:
            scale = profile.get_device().first_depth_sensor().get_depth_scale()  # m per unit
            self._depth_mm_per_unit = float(scale) * 1000.0
            self._align = rs.align(rs.stream.color)
        self._motion = MotionWindow()
        accel_hz = int(profile.get_stream(rs.stream.accel).fps()) if self._frames is not None else None
        log.info("%s: streaming %dx%d @ %d fps%s%s", self.name, self.width, self.height,
                 int(round(self.fps)), " + aligned depth" if self.want_depth else "",
                 f" + IMU at {accel_hz} Hz" if accel_hz else "")

    def _has_motion_module(self, rs: Any) -> bool:
        """Does the camera to be opened have an IMU? (True when it is not listed yet:
        starting then tells.)"""
        for dev in rs.context().query_devices():
            if self.serial is None or str(dev.get_info(rs.camera_info.serial_number)) == self.serial:
                return any(s.is_motion_sensor() for s in dev.query_sensors())
        return True

    def _without_imu(self, why: str) -> None:
        warn_without_imu(self.name, why)
        self.want_imu = False

    def _grab(self) -> Frame | None:
        timeout_ms = int(self.read_timeout_s * 1000)
        if self._frames is None:
            frames = self._pipe.wait_for_frames(timeout_ms)
        else:  # a frameset (colour with depth is synced into one); colour alone may come bare
            got = self._frames.wait_for_frame(timeout_ms)
            frames = got.as_frameset() if got.is_frameset() else _Bare(got)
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
        if self._frames is not None:
            while self._accel:  # the callback only appends, this thread only takes
                self._motion.add(*self._accel.popleft())
            frame.motion = self._motion.at(ts)
        return frame

    def _disconnect(self) -> None:
        pipe, self._pipe, self._align, self._frames = self._pipe, None, None, None
        if pipe is not None:
            pipe.stop()

    def _is_link_error(self, exc: BaseException) -> bool:
        rs_error = getattr(self._rs, "error", None)
        if isinstance(rs_error, type) and isinstance(exc, rs_error):
            return True
        return isinstance(exc, RuntimeError) and any(m in str(exc).lower()
                                                      for m in LINK_ERROR_MARKERS)


class _Bare:
    """A lone colour frame read as the frameset ``_grab`` expects."""

    def __init__(self, frame: Any) -> None:
        self._frame = frame

    def get_color_frame(self) -> Any:
        return self._frame.as_video_frame()

    def get_depth_frame(self) -> None:
        return None


def _sorter(frames: Any, readings: deque) -> Callable[[Any], None]:
    """The pipeline's callback, on librealsense's thread: an accelerometer reading is
    copied out at once (frames belong to the SDK's pool) as (seconds, x, y, z in m/s^2);
    a colour frameset goes to the frame queue. Each connection has its own queue and
    deque, so a late frame of a stopped pipeline goes nowhere."""
    def on_frame(frame) -> None:
        if frame.is_motion_frame():
            a = frame.as_motion_frame().get_motion_data()
            readings.append((frame.get_timestamp() / 1000.0, a.x, a.y, a.z))
        else:
            frames.enqueue(frame)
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
