"""Is the walker standing still? From the camera's IMU, where it has one.

A standing walker covers no route, so the matcher's motion prior should hold them where
they are; a walker moving over featureless ground must stay free to walk on. The view
alone cannot tell the two apart (``similarity.standing``, ``FlowParams.standing_drift``,
which ships off for that reason); acceleration can. Pure: a ``Motion`` summary in, a
verdict out, so a replayed session decides exactly as the live walk did.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # plain data from the capture stage; the matcher needs only its numbers
    from intoer_app.capture.frame import Motion


def imu_standing(motion: Motion | None, max_std: float, min_samples: int) -> bool | None:
    """True when the acceleration's magnitude varied less than ``max_std`` (m/s^2) over
    the summary's window, False when more, None when there is no summary or it rests on
    fewer than ``min_samples`` readings (then the view decides, as without an IMU)."""
    if motion is None or motion.samples < min_samples or max_std <= 0:
        return None
    return motion.accel_std < max_std
