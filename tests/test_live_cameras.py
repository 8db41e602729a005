"""Live camera backends: OAK-D and RealSense against fakes of their SDKs (the hardware
is not attached), the webcam backend against a real video file decoded by OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from intoer_app.capture.camera import Camera
from intoer_app.capture.oak import OakCamera, list_oak_devices
from intoer_app.capture.realsense import RealSenseCamera, list_realsense_devices
from intoer_app.capture.reconnect import CAMERA_BACK, CAMERA_LOST, Backoff
from intoer_app.capture.webcam import WebcamCamera, parse_webcam_source
from intoer_app.errors import CaptureError
from test_live_fakes import FakeDai, FakeRs

FAST = Backoff(initial_s=0.001, factor=2.0, max_s=0.004)


def _drain(q):
    out = []
    while not q.empty():
        out.append(q.get_nowait())
    return out


def test_backoff_is_exponential_and_bounded():
    delays = list(Backoff(initial_s=0.25, factor=2.0, max_s=2.0, max_tries=6).delays())
    assert delays == [0.25, 0.5, 1.0, 2.0, 2.0, 2.0]


def test_oak_streams_requested_size_and_depth_aligned():
    dai = FakeDai()
    cam = OakCamera(width=320, height=240, fps=8, depth=True, dai_module=dai)
    assert isinstance(cam, Camera)
    cam.open()
    frames = [cam.read() for _ in range(3)]
    cam.close()
    assert dai.requested == [((320, 240), "BGR888i", 8)]
    assert ("align", "CAM_A") in dai.depth_requested and ("size", (320, 240)) in dai.depth_requested
    assert [f.seq for f in frames] == [0, 1, 2]
    assert frames[0].image.shape == (240, 320, 3)
    assert frames[1].depth is not None and frames[1].depth.shape == (240, 320)
    assert frames[2].timestamp > frames[1].timestamp > frames[0].timestamp
    assert dai.stopped == 1


def test_oak_device_selection_by_id():
    dai = FakeDai(devices=["14442C10D13EABCE00"])
    cam = OakCamera("14442C10D13EABCE00", dai_module=dai)
    cam.open()
    cam.read()
    cam.close()
    assert dai.device_ids == ["14442C10D13EABCE00"]
    assert cam.name == "oak:14442C10D13EABCE00"
    assert list_oak_devices(dai)[0]["id"] == "14442C10D13EABCE00"


@pytest.mark.parametrize("fault", ["xlink", "comm", "stall"])
def test_oak_link_loss_reconnects_after_failures(fault):
    # second get() dies; then two reconnect attempts fail before the third succeeds
    dai = FakeDai(scripts=[["ok", fault]])
    seen = []
    cam = OakCamera(dai_module=dai, backoff=FAST, on_event=seen.append, read_timeout_s=0.01)
    cam.open()
    first = cam.read()
    dai.connect_failures = 2
    second = cam.read()  # blocks through the reconnect, then returns a fresh frame
    events = _drain(cam.events)
    cam.close()
    assert first is not None and second is not None and second.seq == first.seq + 1
    assert [e.kind for e in events] == [CAMERA_LOST, CAMERA_BACK]
    assert seen == events and events[0].time <= events[1].time
    assert dai.connects == 2 and cam.reconnects == 1
    assert dai.attempts == 1 + 2 + 1  # first open, two refused, one accepted


def test_oak_gives_up_after_max_tries_with_clear_error():
    dai = FakeDai(scripts=[["xlink"]])
    cam = OakCamera(dai_module=dai, backoff=Backoff(0.001, 2, 0.002, max_tries=3))
    cam.open()
    dai.connect_failures = 10
    with pytest.raises(CaptureError, match="not back after 3 reconnect attempts"):
        cam.read()


def test_oak_programming_errors_are_not_swallowed():
    cam = OakCamera(dai_module=FakeDai(scripts=[["bug"]]), backoff=FAST)
    cam.open()
    with pytest.raises(ValueError):
        cam.read()


def test_oak_open_failure_is_one_line_capture_error():
    cam = OakCamera(dai_module=FakeDai(connect_failures=1))
    with pytest.raises(CaptureError, match=r"^oak: cannot open camera \(RuntimeError: No available"):
        cam.open()


def test_realsense_missing_package_is_clear():
    try:
        import pyrealsense2  # noqa: F401
        pytest.skip("pyrealsense2 is installed here")
    except ImportError:
        pass
    with pytest.raises(CaptureError, match="pyrealsense2 is not installed"):
        RealSenseCamera().open()
    assert list_realsense_devices() == []


def test_realsense_depth_in_mm_and_reconnect():
    rs = FakeRs(scripts=[["ok", "timeout"]])
    cam = RealSenseCamera("123", width=64, height=48, fps=6, depth=True, rs_module=rs, backoff=FAST)
    cam.open()
    a = cam.read()
    rs.connect_failures = 1
    b = cam.read()
    events = [e.kind for e in _drain(cam.events)]
    cam.close()
    assert rs.serials == ["123", "123", "123"]
    assert ("color", 64, 48, "bgr8", 6) in rs.enabled
    assert a.image.shape == (48, 64, 3) and a.depth.dtype == np.uint16
    assert int(a.depth[0, 0]) == 1000  # 1000 units * 0.001 m = 1 m = 1000 mm
    assert b.seq == 1 and events == [CAMERA_LOST, CAMERA_BACK]
    assert list_realsense_devices(rs) == [{"id": "123", "name": "D435"}]


def _write_video(path, n=12, size=(96, 64), fps=10.0) -> list[np.ndarray]:
    fourcc = cv2.VideoWriter_fourcc(*("MJPG" if path.suffix == ".avi" else "mp4v"))
    writer = cv2.VideoWriter(str(path), fourcc, fps, size)
    assert writer.isOpened(), f"OpenCV cannot write {path.suffix}"
    images = []
    for i in range(n):
        img = np.zeros((size[1], size[0], 3), np.uint8)
        cv2.rectangle(img, (4 * i, 10), (4 * i + 20, 40), (0, 200, 255), -1)
        img[:, :, 0] = 20 * i % 255
        images.append(img)
        writer.write(img)
    writer.release()
    return images


@pytest.mark.parametrize("suffix", [".avi", ".mp4"])
def test_webcam_backend_reads_real_video_file(tmp_path, suffix):
    path = tmp_path / f"clip{suffix}"
    written = _write_video(path)
    cam = WebcamCamera(str(path), width=96, height=64)
    cam.open()
    got = []
    while (f := cam.read()) is not None:
        got.append(f)
    cam.close()
    assert len(got) == len(written)
    assert [f.seq for f in got] == list(range(len(written)))
    assert got[5].timestamp == pytest.approx(0.5, abs=1e-6)
    # lossy codec, but each decoded frame must be closest to the frame written at its index
    for i, f in enumerate(got):
        errs = [np.abs(f.image.astype(int) - w.astype(int)).mean() for w in written]
        assert int(np.argmin(errs)) == i


def test_webcam_resizes_and_parses_sources(tmp_path):
    path = tmp_path / "clip.avi"
    _write_video(path, n=2)
    cam = WebcamCamera(str(path), width=48, height=32)
    cam.open()
    assert cam.read().image.shape == (32, 48, 3)
    cam.close()
    assert parse_webcam_source("2") == 2 and parse_webcam_source("") == 0
    assert parse_webcam_source("rtsp://cam/1") == "rtsp://cam/1"


def test_webcam_missing_device_is_capture_error(tmp_path):
    with pytest.raises(CaptureError, match="no such video device or file"):
        WebcamCamera(str(tmp_path / "nope.mp4")).open()
    with pytest.raises(CaptureError, match="cannot open"):
        WebcamCamera(97).open()  # no /dev/video97 on any test machine
