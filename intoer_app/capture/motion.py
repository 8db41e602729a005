"""The camera's recent acceleration, summed up per frame (``Frame.motion``).

Why: a walker waiting at a crossing repeats one view, and a camera moving over
featureless ground (snow, a blank corridor wall, the dark) repeats one too, so the view
cannot tell standing from walking (docs/honest_walks.md: holding a stop by the view
alone lost 0.021 F1 on Nordland's low-contrast stretch). An IMU can: steps shake a
body-worn camera, standing does not. The backend feeds every accelerometer reading in
(``add``) and asks for the summary at each frame's time (``at``); the decision is the
matcher's (``match/standing.py``), so a replayed session decides as the live walk did.
"""

from __future__ import annotations

import logging
import math
import statistics
from collections import deque

from intoer_app.capture.frame import Motion

log = logging.getLogger(__name__)

WINDOW_S = 1.0  # about two steps of a walker: one second of readings per summary


def warn_without_imu(camera: str, why: object) -> None:
    """The one line a camera logs when it streams on without its IMU (the OAK-D's and
    the RealSense's alike)."""
    log.warning("%s: starting without the IMU (%s); standing is judged from the view", camera, why)


class MotionWindow:
    """Accelerometer readings of the last ``window_s`` seconds (bounded: ``max_samples``)."""

    def __init__(self, window_s: float = WINDOW_S, max_samples: int = 2048) -> None:
        self.window_s = float(window_s)
        self._readings: deque[tuple[float, float]] = deque(maxlen=max_samples)

    def add(self, t: float, ax: float, ay: float, az: float) -> None:
        """One reading at time ``t`` (s, the frames' clock), acceleration in m/s^2."""
        self._readings.append((float(t), math.hypot(ax, ay, az)))

    def at(self, t: float) -> Motion | None:
        """The summary of the readings in ``(t - window_s, t]``; None with fewer than two
        (no IMU data, or a stalled stream). Older readings are let go."""
        while self._readings and self._readings[0][0] <= t - self.window_s:
            self._readings.popleft()
        mags = [m for ts, m in self._readings if ts <= t]
        if len(mags) < 2:
            return None
        return Motion(statistics.stdev(mags), len(mags), self.window_s)
