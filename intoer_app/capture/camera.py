"""The camera interface every frame source implements, and the factory that picks one.

Modelled on picamera2: callers never see which hardware (or recording) is behind it.
A source is opened, yields ``Frame`` objects until it returns ``None`` (end of a replay),
and is closed. Live sources raise ``CaptureError`` only when they cannot be opened at
all; a link dropped mid-walk is the backend's job to recover from.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator, Protocol, runtime_checkable

from intoer_app.capture.frame import Frame
from intoer_app.errors import CaptureError


@runtime_checkable
class Camera(Protocol):
    """A source of frames: replay or live."""

    name: str

    def open(self) -> None: ...

    def read(self) -> Frame | None:
        """Next frame, or ``None`` when a finite source has ended."""
        ...

    def close(self) -> None: ...


LIVE_KINDS = ("webcam", "oak", "realsense")


def is_live_spec(spec: str) -> bool:
    """A camera spec (``oak``, ``webcam:0`` ...) of a live backend, before it is opened."""
    return str(spec).split(":", 1)[0] in LIVE_KINDS


def is_live(camera: Camera) -> bool:
    """True for a camera filming now (frames stamped on ``time.monotonic``, the loop's
    clock); False for a replay, whose frames carry their own recorded times and must
    never be dropped for being late, since no one is waiting on them."""
    return bool(getattr(camera, "live", False))


def frames(camera: Camera) -> Iterator[Frame]:
    """Open ``camera``, yield its frames until it ends, and always close it."""
    camera.open()
    try:
        while (frame := camera.read()) is not None:
            yield frame
    finally:
        camera.close()


def open_camera(spec: str, *, width: int = 640, height: int = 480, fps: float = 10.0,
                paced: bool = False, depth: bool = False) -> Camera:
    """Build a camera from a spec string.

    ``folder:PATH`` / ``video:PATH`` / ``replay:PATH`` replay recordings (a bare path is
    guessed from what it is); ``webcam[:N]``, ``oak[:DEVICE_ID]`` and ``realsense`` are
    live backends (``depth`` asks them for aligned depth). ``paced`` replays at the recorded rate instead of as fast as possible.
    """
    kind, _, arg = spec.partition(":")
    if kind not in {"folder", "video", "replay", "webcam", "oak", "realsense"}:
        kind, arg = _guess_kind(Path(spec)), spec
    if kind == "folder":
        from intoer_app.capture.replay import ImageFolderCamera
        return ImageFolderCamera(Path(arg), fps=fps, paced=paced)
    if kind == "video":
        from intoer_app.capture.replay import VideoFileCamera
        return VideoFileCamera(Path(arg), paced=paced)
    if kind == "replay":
        p = Path(arg)
        if p.is_dir() and not (p / "manifest.json").exists():
            from intoer_app.capture.replay import ImageFolderCamera
            return ImageFolderCamera(p, fps=fps, paced=paced)
        if p.is_file():
            from intoer_app.capture.replay import VideoFileCamera
            return VideoFileCamera(p, paced=paced)
        from intoer_app.capture.session_camera import SessionCamera
        return SessionCamera(p, paced=paced)
    if kind == "webcam":
        from intoer_app.capture.webcam import WebcamCamera, parse_webcam_source
        return WebcamCamera(parse_webcam_source(arg or "0"), width=width, height=height, fps=fps)
    if kind == "oak":
        from intoer_app.capture.oak import OakCamera
        return OakCamera(device_id=arg or None, width=width, height=height, fps=fps, depth=depth)
    from intoer_app.capture.realsense import RealSenseCamera
    return RealSenseCamera(serial=arg or None, width=width, height=height, fps=fps, depth=depth)


def _guess_kind(path: Path) -> str:
    if path.is_dir():
        return "replay"
    if path.is_file():
        return "video"
    raise CaptureError(f"{path}: no such camera, folder or video file")
