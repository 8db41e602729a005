"""Capture: every frame source (replay or live hardware) behind one Camera interface."""

from intoer_app.capture.frame import Frame, GnssFix
from intoer_app.capture.camera import Camera, open_camera

__all__ = ["Frame", "GnssFix", "Camera", "open_camera"]
