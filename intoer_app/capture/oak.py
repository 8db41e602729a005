"""Luxonis OAK-D family through the DepthAI v3 API.

Pipeline: ``Camera`` node on CAM_A -> ``requestOutput((w, h), BGR888i, fps)`` -> host
queue of size 1 (only the newest frame matters for navigation). With ``depth=True`` a
``StereoDepth`` node built on the two mono cameras is aligned to CAM_A and scaled to
the colour size, so ``Frame.depth`` pixels correspond to ``Frame.image`` pixels. With
``imu=True`` (the default) an ``IMU`` node streams the accelerometer at ``IMU_HZ``, and
each frame carries the last second's summary (``Frame.motion``, ``capture/motion.py``):
it tells a walker standing at a crossing from one walking over featureless ground. A
device without an IMU (or whose IMU fails to start, whatever the error says, as long as
colour alone starts) streams without it, once warned.

The SDK module is injectable (``dai_module=``) so the link-loss handling is tested
against a fake of the calls used here; on the device it is ``import depthai``.
"""

from __future__ import annotations

import logging
import os
from datetime import timedelta
from typing import Any

from intoer_app.capture.frame import Frame
from intoer_app.capture.motion import MotionWindow, warn_without_imu
from intoer_app.capture.reconnect import Backoff, LinkLost, LiveCamera
from intoer_app.errors import CameraLibraryMissing

log = logging.getLogger(__name__)

INSTALL_HINT = "pip install 'intoer_app[oak]'"
IMU_HZ = 100  # accelerometer readings a second: 50 a step, ample for telling steps from standing

# Text of the RuntimeErrors depthai raises when the USB link dies mid-stream.
LINK_ERROR_MARKERS = ("X_LINK", "XLINK", "Communication exception", "disconnected",
                      "Device already closed", "Couldn't read data from stream",
                      "Couldn't write data", "Device was disconnected")


def import_depthai(quiet: bool = False) -> Any:
    """``import depthai``, or a one-line error saying how to install it.

    ``quiet`` keeps depthai's own import-time log lines (e.g. "USB protocol not available
    - If running in a container ...") off the console, for ``intoer devices``, which says
    in its own words what it found; a camera being opened keeps them for the journal."""
    quieted = quiet and "DEPTHAI_LEVEL" not in os.environ
    if quieted:
        os.environ["DEPTHAI_LEVEL"] = "error"  # read once, when the module loads
    try:
        import depthai  # noqa: PLC0415 - heavy native module, only for the live camera
    except ImportError:
        raise CameraLibraryMissing(f"oak: depthai is not installed; {INSTALL_HINT}") from None
    finally:
        if quieted:
            del os.environ["DEPTHAI_LEVEL"]
    return depthai


class OakCamera(LiveCamera):
    """An OAK-D (any RVC2/RVC4 model) as a ``Camera``; ``device_id`` picks one of several."""

    def __init__(self, device_id: str | None = None, *, width: int = 640, height: int = 480,
                 fps: float = 10.0, depth: bool = False, imu: bool = True, read_timeout_s: float = 3.0,
                 backoff: Backoff | None = None, on_event=None, dai_module: Any = None) -> None:
        super().__init__(backoff=backoff, on_event=on_event, width=width, height=height, fps=fps)
        self.device_id = device_id or None
        self.want_depth = depth
        self.want_imu = imu
        self.read_timeout_s = read_timeout_s
        self.name = f"oak:{self.device_id}" if self.device_id else "oak"
        self._dai = dai_module
        self._device = None
        self._pipeline = None
        self._rgb_q = None
        self._depth_q = None
        self._imu_q = None
        self._motion = MotionWindow()
        self._last_depth = None  # (timestamp_s, array)

    def _connect(self) -> None:
        dai = self._dai = self._dai or import_depthai()
        if self.device_id:
            self._device = dai.Device(dai.DeviceInfo(self.device_id))
            pipeline = dai.Pipeline(self._device)
        else:
            pipeline = dai.Pipeline()
        self._pipeline = pipeline
        cam = pipeline.create(dai.node.Camera).build(dai.CameraBoardSocket.CAM_A)
        out = cam.requestOutput((self.width, self.height), type=dai.ImgFrame.Type.BGR888i,
                                fps=self.fps)
        self._rgb_q = out.createOutputQueue(maxSize=1, blocking=False)
        self._depth_q = None
        if self.want_depth:
            stereo = pipeline.create(dai.node.StereoDepth).build(
                autoCreateCameras=True, presetMode=dai.node.StereoDepth.PresetMode.DEFAULT,
                fps=self.fps)
            stereo.setDepthAlign(dai.CameraBoardSocket.CAM_A)
            stereo.setOutputSize(self.width, self.height)
            self._depth_q = stereo.depth.createOutputQueue(maxSize=1, blocking=False)
        try:
            self._imu_q = self._imu_queue(pipeline) if self.want_imu else None
            pipeline.start()
        except Exception as exc:
            if not self.want_imu:
                raise
            self._colour_alone(exc)
            return
        self._motion = MotionWindow()
        self._last_depth = None
        log.info("%s: streaming %dx%d @ %.1f fps%s%s", self.name, self.width, self.height,
                 self.fps, " + aligned depth" if self.want_depth else "",
                 f" + IMU at {IMU_HZ} Hz" if self._imu_q is not None else "")

    def _colour_alone(self, imu_error: Exception) -> None:
        """Start again without the IMU node after a start with it failed.

        The IMU is a help, the camera is the product. A start with the IMU may fail with
        an error that reads like a lost link (a device whose IMU firmware does not answer
        on a weak USB link), so the error's text decides nothing: colour alone is tried.
        If that fails too, the link is lost: raised, and the next connection tries the
        IMU again (as ``capture/realsense.py`` does)."""
        try:
            self._disconnect()  # the pipeline that did not start
        except Exception as stop_exc:  # noqa: BLE001 - it is being dropped either way
            log.debug("%s: closing the failed pipeline: %s", self.name, stop_exc)
        self.want_imu = False
        try:
            self._connect()
        except Exception:
            self.want_imu = True
            raise
        warn_without_imu(self.name, imu_error)

    def _imu_queue(self, pipeline):
        """The accelerometer's queue (raw readings, m/s^2; batches of 5, so a frame at 10
        frames/s finds about 2 batches waiting)."""
        dai = self._dai
        imu = pipeline.create(dai.node.IMU)
        imu.enableIMUSensor(dai.IMUSensor.ACCELEROMETER_RAW, IMU_HZ)
        imu.setBatchReportThreshold(5)
        imu.setMaxBatchReports(20)
        return imu.out.createOutputQueue(maxSize=50, blocking=False)

    def _grab(self) -> Frame | None:
        msg = self._rgb_q.get(timedelta(seconds=self.read_timeout_s))
        if msg is None:  # get(timeout) returns None on timeout: the device stalled
            raise LinkLost(f"{self.name}: no frame within {self.read_timeout_s:.1f} s")
        ts = msg.getTimestamp().total_seconds()
        frame = Frame(seq=0, timestamp=ts, image=msg.getCvFrame(), source=self.name,
                      extra={"device_seq": int(msg.getSequenceNum())})
        if self._depth_q is not None:
            dmsg = self._depth_q.tryGet()
            if dmsg is not None:
                self._last_depth = (dmsg.getTimestamp().total_seconds(), dmsg.getFrame())
            # Depth and colour are not hardware-synchronised; attach only a close one.
            if self._last_depth is not None and abs(self._last_depth[0] - ts) <= 1.5 / self.fps:
                frame.depth = self._last_depth[1]
        if self._imu_q is not None:
            for data in self._imu_q.tryGetAll():
                for packet in data.packets:
                    a = packet.acceleroMeter
                    self._motion.add(a.getTimestamp().total_seconds(), a.x, a.y, a.z)
            frame.motion = self._motion.at(ts)
        return frame

    def _disconnect(self) -> None:
        pipeline, device = self._pipeline, self._device
        self._pipeline = self._device = self._rgb_q = self._depth_q = self._imu_q = None
        if pipeline is not None:
            pipeline.stop()
        if device is not None:
            device.close()

    def _is_link_error(self, exc: BaseException) -> bool:
        if isinstance(exc, LinkLost):
            return True
        xlink = getattr(self._dai, "XLinkError", None)
        if isinstance(xlink, type) and isinstance(exc, xlink):
            return True
        return isinstance(exc, RuntimeError) and any(m.lower() in str(exc).lower()
                                                      for m in LINK_ERROR_MARKERS)


def list_oak_devices(dai_module: Any = None) -> list[dict[str, str]]:
    """Connected OAK devices as plain dicts (id, name, state); [] when depthai is absent
    (``intoer devices`` asks ``library_installed`` first to tell the two apart)."""
    try:
        dai = dai_module or import_depthai(quiet=True)
    except CameraLibraryMissing:
        return []
    found = []
    for info in dai.Device.getAllAvailableDevices():
        found.append({"id": str(info.getDeviceId()), "name": str(info.name),
                      "state": str(getattr(info.state, "name", info.state))})
    return found
