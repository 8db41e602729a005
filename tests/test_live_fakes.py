"""Fakes of the camera SDK modules (depthai, pyrealsense2) for hardware not attached.

They implement exactly the calls the backends use, plus fault injection: raise an
X_LINK error after N frames, refuse the next K connections, stall (get() -> None).
"""

from __future__ import annotations

import types
from datetime import timedelta

import numpy as np


class FakeXLinkError(RuntimeError):
    pass


class _Msg:
    def __init__(self, seq: int, ts: float, frame: np.ndarray) -> None:
        self._seq, self._ts, self._frame = seq, ts, frame

    def getTimestamp(self):
        return timedelta(seconds=self._ts)

    def getCvFrame(self):
        return self._frame

    def getFrame(self):
        return self._frame

    def getSequenceNum(self):
        return self._seq


class FakeDai:
    """A depthai-shaped module. ``script`` per connection: list of 'ok' | 'xlink' | 'stall'
    | 'comm' actions for successive get() calls (then frames forever)."""

    def __init__(self, *, connect_failures: int = 0, scripts: list[list[str]] | None = None,
                 devices: list[str] = (), imu: str = "none") -> None:
        self.connect_failures = connect_failures
        self.scripts = list(scripts or [])
        self.connects = 0
        self.attempts = 0
        self.stopped = 0
        self.device_ids: list[str] = []
        self.requested: list[tuple] = []
        self.depth_requested: list[tuple] = []
        self.clock = 100.0
        self.available = list(devices)
        # the IMU: "none" (a node that never reports), "walk" (steps: |a| swings 2 m/s^2 at
        # 2 Hz), "stand" (sensor noise only), "fail" (start() refuses a pipeline with it),
        # "xlink" (the same refusal, worded like a lost link); ``start_failures``: starts
        # refused for a lost link, IMU or not
        self.imu = imu
        self.start_failures = 0
        self.imu_nodes = 0
        fake = self
        self.XLinkError = FakeXLinkError
        self.CameraBoardSocket = types.SimpleNamespace(CAM_A="CAM_A", CAM_B="CAM_B", CAM_C="CAM_C")
        self.ImgFrame = types.SimpleNamespace(Type=types.SimpleNamespace(BGR888i="BGR888i"))
        self.IMUSensor = types.SimpleNamespace(ACCELEROMETER_RAW="ACCELEROMETER_RAW")

        class DeviceInfo:
            def __init__(self, device_id: str = "") -> None:
                self.deviceId = device_id
                self.name = f"1.1-{device_id}"
                self.state = types.SimpleNamespace(name="X_LINK_UNBOOTED")

            def getDeviceId(self):
                return self.deviceId

        class Device:
            def __init__(self, info=None) -> None:
                fake.attempts += 1
                if fake.connect_failures > 0:
                    fake.connect_failures -= 1
                    raise RuntimeError("No available devices (X_LINK_DEVICE_NOT_FOUND)")
                fake.device_ids.append(info.deviceId if info else "")
                self.closed = False

            def close(self):
                self.closed = True

            @staticmethod
            def getAllAvailableDevices():
                return [DeviceInfo(d) for d in fake.available]

        self.DeviceInfo, self.Device = DeviceInfo, Device

        class Queue:
            def __init__(self, kind: str, size: tuple[int, int], actions: list[str]) -> None:
                self.kind, self.size, self.actions, self.n = kind, size, actions, 0

            def _msg(self):
                w, h = self.size
                fake.clock += 0.1
                if self.kind == "depth":
                    return _Msg(self.n, fake.clock, np.full((h, w), 1500, np.uint16))
                img = np.full((h, w, 3), self.n % 250, np.uint8)
                return _Msg(self.n, fake.clock, img)

            def get(self, timeout=None):
                assert isinstance(timeout, timedelta)
                action = self.actions.pop(0) if self.actions else "ok"
                if action == "xlink":
                    raise FakeXLinkError("Couldn't read data from stream: '__x_0_1' (X_LINK_ERROR)")
                if action == "comm":
                    raise RuntimeError("Communication exception - possible device error/misconfiguration")
                if action == "stall":
                    return None
                if action == "bug":
                    raise ValueError("a programming error, not a link error")
                self.n += 1
                return self._msg()

            def tryGet(self):
                self.n += 1
                return self._msg()

        class Output:
            def __init__(self, kind, size, actions):
                self.kind, self.size, self.actions = kind, size, actions

            def createOutputQueue(self, maxSize=16, blocking=False):
                assert maxSize == 1 and blocking is False  # only the newest frame
                return Queue(self.kind, self.size, self.actions)

        class Pipeline:
            def __init__(self, device=None) -> None:
                if device is None:
                    Device()  # the implicit default device, like depthai
                self.actions = fake.scripts.pop(0) if fake.scripts else []
                self.depth_size = None
                self.has_imu = False

            def create(self, node_cls):
                return node_cls(self)

            def start(self):
                if fake.start_failures > 0:
                    fake.start_failures -= 1
                    raise RuntimeError("Couldn't read data from stream: '__x_0_1' (X_LINK_ERROR)")
                if fake.imu == "fail" and self.has_imu:
                    raise RuntimeError("IMU not available on this device")
                if fake.imu == "xlink" and self.has_imu:
                    raise RuntimeError("Couldn't write data to stream: '__imu' (X_LINK_ERROR)")
                fake.connects += 1

            def stop(self):
                fake.stopped += 1

        class Camera:
            def __init__(self, pipeline):
                self.pipeline = pipeline

            def build(self, socket=None):
                assert socket == "CAM_A"
                return self

            def requestOutput(self, size, type=None, fps=None):
                fake.requested.append((size, type, fps))
                return Output("rgb", size, self.pipeline.actions)

        class StereoDepth:
            PresetMode = types.SimpleNamespace(DEFAULT="DEFAULT")

            def __init__(self, pipeline):
                self.pipeline = pipeline
                self.size = (640, 400)

            def build(self, autoCreateCameras=False, presetMode=None, fps=None):
                assert autoCreateCameras
                return self

            def setDepthAlign(self, socket):
                fake.depth_requested.append(("align", socket))

            def setOutputSize(self, w, h):
                self.size = (w, h)
                fake.depth_requested.append(("size", (w, h)))

            @property
            def depth(self):
                return Output("depth", self.size, [])

        class Reading:
            def __init__(self, t: float, a: tuple[float, float, float]) -> None:
                self._t = t
                self.x, self.y, self.z = a

            def getTimestamp(self):
                return timedelta(seconds=self._t)

        class ImuQueue:
            def __init__(self) -> None:
                self.t = fake.clock

            def tryGetAll(self):
                """The readings since the last call, at 100 Hz, in batches of 5."""
                if fake.imu not in ("walk", "stand"):
                    return []
                rng = np.random.default_rng(int(self.t * 1000))
                out = []
                while self.t + 0.01 <= fake.clock:
                    self.t += 0.01
                    swing = 2.0 * np.sin(2 * np.pi * 2.0 * self.t) if fake.imu == "walk" else 0.0
                    a = (0.1, 0.2, 9.8 + swing + rng.normal(0.0, 0.02))
                    out.append(types.SimpleNamespace(acceleroMeter=Reading(self.t, a)))
                return [types.SimpleNamespace(packets=out[i:i + 5]) for i in range(0, len(out), 5)]

        class IMU:
            def __init__(self, pipeline):
                pipeline.has_imu = True
                fake.imu_nodes += 1
                self.sensors = []

            def enableIMUSensor(self, sensor, rate):
                assert sensor == "ACCELEROMETER_RAW" and rate > 0
                self.sensors.append((sensor, rate))

            def setBatchReportThreshold(self, n):
                assert n >= 1

            def setMaxBatchReports(self, n):
                assert n >= 1

            @property
            def out(self):
                return types.SimpleNamespace(createOutputQueue=lambda maxSize=16, blocking=False: ImuQueue())

        self.Pipeline = Pipeline
        self.node = types.SimpleNamespace(Camera=Camera, StereoDepth=StereoDepth, IMU=IMU)


class FakeRs:
    """A pyrealsense2-shaped module with the same kind of fault injection, and a device
    clock (ms) that a delivered colour frame moves on by one frame interval. ``imu``:
    "none" (a D435: no motion module), "walk" (a D435i whose |a| swings 2 m/s^2 at 2 Hz),
    "stand" (gravity and sensor noise only), "fail" (a D435i whose accelerometer stream
    will not start), "usb" (the same, with an error that reads like a lost link, as a
    D435i on a USB 2 port may give). A pipeline started with a callback (colour and the accelerometer)
    hands it each accelerometer reading as its own motion frame and each colour frameset
    once the device clock has passed them; where librealsense's own thread does that as
    the device streams, the fake does it when its ``frame_queue`` is waited on, so a
    walk through it is the same every run."""

    class error(RuntimeError):
        pass

    ACCEL_HZ = 63  # a D435i's default accelerometer rate

    def __init__(self, *, connect_failures: int = 0, scripts: list[list[str]] | None = None,
                 imu: str = "none") -> None:
        self.connect_failures = connect_failures
        self.scripts = list(scripts or [])
        self.imu = imu
        self.starts = 0
        self.stops = 0
        self.enabled: list[tuple] = []
        self.serials: list[str] = []
        self.streaming = None  # the pipeline started with a callback, until it is stopped
        self.bare_colour = False  # colour alone handed to the callback as a frame, not a frameset
        self.clock_ms = 1000.0
        self.rng = np.random.default_rng(0)
        fake = self
        self.stream = types.SimpleNamespace(color="color", depth="depth", accel="accel")
        self.format = types.SimpleNamespace(bgr8="bgr8", z16="z16")
        self.camera_info = types.SimpleNamespace(serial_number="serial", name="name")

        class config:
            def __init__(self) -> None:
                self.streams: list[tuple] = []

            def enable_device(self, serial):
                fake.serials.append(serial)

            def enable_stream(self, *args):
                fake.enabled.append(args)
                self.streams.append(args)

        class _VF:
            def __init__(self, data, ts, n):
                self.data, self.ts, self.n = data, ts, n

            def __bool__(self):
                return True

            def get_data(self):
                return self.data

            def get_timestamp(self):
                return self.ts

            def get_frame_number(self):
                return self.n

        class _MotionFrame:
            def __init__(self, ts: float, a: tuple[float, float, float]) -> None:
                self.ts, self.a = ts, a

            def is_motion_frame(self):
                return True

            def as_motion_frame(self):
                return self

            def get_motion_data(self):
                return types.SimpleNamespace(x=self.a[0], y=self.a[1], z=self.a[2])

            def get_timestamp(self):
                return self.ts

        class _FS:
            def __init__(self, n, w, h, ts):
                self.n, self.w, self.h, self.ts = n, w, h, ts

            def is_motion_frame(self):
                return False

            def is_frameset(self):
                return not fake.bare_colour

            def as_frameset(self):
                return self

            def as_video_frame(self):
                return self.get_color_frame()

            def get_color_frame(self):
                return _VF(np.full((self.h, self.w, 3), self.n, np.uint8), self.ts, self.n)

            def get_depth_frame(self):
                return _VF(np.full((self.h, self.w), 1000, np.uint16), self.ts, self.n)

        class _Sensor:
            def __init__(self, kind: str) -> None:
                self.kind = kind

            def is_motion_sensor(self):
                return self.kind == "motion"

            def get_depth_scale(self):
                return 0.001

        class _Device:
            def get_info(self, key):
                name = "Intel RealSense D435" + ("" if fake.imu == "none" else "I")
                return {"serial": "123", "name": name}[key]

            def query_sensors(self):
                return [_Sensor(k) for k in ("stereo", "rgb", "motion")
                        if k != "motion" or fake.imu != "none"]

            def first_depth_sensor(self):
                return _Sensor("stereo")

        class frame_queue:
            def __init__(self, capacity=1, keep_frames=False):
                self.capacity, self.frames = capacity, []

            def enqueue(self, frame):
                self.frames = (self.frames + [frame])[-self.capacity:]

            def wait_for_frame(self, timeout_ms=5000):
                if not self.frames and fake.streaming is not None:
                    fake.streaming._stream_one()
                if not self.frames:
                    raise RuntimeError("Frame did not arrive in time!")
                return self.frames.pop(0)

        class pipeline:
            def __init__(self) -> None:
                self.started = False
                self.callback = None

            def start(self, cfg, callback=None):
                if fake.connect_failures > 0:
                    fake.connect_failures -= 1
                    raise RuntimeError("No device connected")
                kinds = [s[0] for s in cfg.streams]
                if "accel" in kinds and fake.imu == "none":
                    raise RuntimeError("Couldn't resolve requests")
                if "accel" in kinds and fake.imu == "fail":
                    raise RuntimeError("Motion Module failure")
                if "accel" in kinds and fake.imu == "usb":
                    raise RuntimeError("failed to set power state")
                fake.starts += 1
                self.started, self.callback = True, callback
                self.accel = "accel" in kinds
                self.t_ms = fake.clock_ms
                color = next(s for s in cfg.streams if s[0] == "color")
                self.size, self.period_ms = (color[1], color[2]), 1000.0 / color[4]
                self.actions = fake.scripts.pop(0) if fake.scripts else []
                self.n = 0
                if callback is not None:
                    fake.streaming = self
                accel = types.SimpleNamespace(fps=lambda: fake.ACCEL_HZ)
                return types.SimpleNamespace(get_device=_Device, get_stream=lambda stream, index=-1: accel)

            def wait_for_frames(self, timeout_ms):
                if self.callback is not None:
                    raise RuntimeError("wait_for_frames cannot be called if a callback was provided")
                return self._next()

            def _next(self):
                action = self.actions.pop(0) if self.actions else "ok"
                if action == "timeout":
                    raise RuntimeError("Frame didn't arrive within 3000")
                fake.clock_ms += self.period_ms
                self.n += 1
                return _FS(self.n, *self.size, fake.clock_ms)

            def _stream_one(self) -> None:
                """What the device sends up to its next colour frame, through the callback."""
                action = self.actions[0] if self.actions else "ok"
                if action == "timeout":
                    self.actions.pop(0)
                    return  # nothing arrives: the frame queue's wait times out
                frame = self._next()
                step = 1000.0 / fake.ACCEL_HZ
                while self.accel and self.t_ms + step <= fake.clock_ms:
                    self.t_ms += step
                    t = self.t_ms / 1000.0
                    swing = 2.0 * np.sin(2 * np.pi * 2.0 * t) if fake.imu == "walk" else 0.0
                    a = (0.1, 0.2, 9.8 + swing + fake.rng.normal(0.0, 0.02))
                    self.callback(_MotionFrame(self.t_ms, a))
                self.callback(frame)

            def stop(self):
                if not self.started:
                    raise RuntimeError("stop() cannot be called before start()")
                self.started = False
                fake.stops += 1
                if fake.streaming is self:
                    fake.streaming = None

        class align:
            def __init__(self, to):
                assert to == "color"

            def process(self, frames):
                return frames

        class context:
            def query_devices(self):
                return [types.SimpleNamespace(get_info=lambda k: {"serial": "123", "name": "D435"}[k],
                                              query_sensors=_Device().query_sensors)]

        self.config, self.pipeline, self.align, self.context = config, pipeline, align, context
        self.frame_queue = frame_queue
