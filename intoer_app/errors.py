"""One exception type per failure a user can cause, each carrying a one-line message.

The CLI prints ``str(error)`` and exits non-zero; nothing else is needed to explain
what went wrong, so messages always name the file (or device) and the problem.
"""


class IntoerError(Exception):
    """Base of all errors shown to the user as a single line."""


class RouteFileError(IntoerError):
    """A route file is missing, truncated, corrupt, or from another model."""


class ModelError(IntoerError):
    """The ONNX model or its manifest is missing or does not match."""


class CaptureError(IntoerError):
    """A camera or replay source cannot be opened or has no frames."""

    spoken = "Camera not found. Check the cable."  # what the wearer hears when it stops a walk


class CameraLibraryMissing(CaptureError):
    """A live camera's library (depthai, pyrealsense2) is not installed: a software fault,
    so the wearer must not be sent to check the cable."""

    spoken = "Camera software is not installed. Ask a helper to install it."


class ConfigError(IntoerError):
    """A settings file or flag value is invalid."""
