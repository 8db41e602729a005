"""Recording through the real embedder: bad frames skipped, Ctrl-C keeps the walk."""

from __future__ import annotations

import numpy as np
import pytest

from intoer_app.capture.frame import Frame
from intoer_app.embed.embedder import Embedder
from intoer_app.errors import CaptureError
from intoer_app.route.landmarks import Landmark
from intoer_app.route.recorder import record_route
from intoer_app.route.store import load_route


def _frame(i: int, rng) -> Frame:
    return Frame(seq=i, timestamp=i * 0.5, image=rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))


@pytest.fixture(scope="module")
def embedder():
    return Embedder()


def test_zero_frames_skipped_and_landmarks_mapped(tmp_path, embedder):
    rng = np.random.default_rng(0)
    seq = [_frame(i, rng) for i in range(6)]
    seq[2] = Frame(seq=2, timestamp=1.0, image=np.zeros((120, 160, 3), np.uint8))
    out = tmp_path / "r.sqlite"
    summary = record_route(iter(seq), embedder, out, landmarks=[Landmark(2, "door", "blue door")])
    assert summary["frames"] == 5 and summary["skipped"] == 1
    route = load_route(out, embedder.manifest_sha256)
    assert len(route) == 5
    # The landmark typed for the skipped frame lands on a neighbouring stored frame.
    assert route.landmarks[0].frame_index in (1, 2)
    assert list(route.timestamps) == [0.0, 0.5, 1.5, 2.0, 2.5]


def test_ctrl_c_ends_recording_and_keeps_route(tmp_path, embedder):
    rng = np.random.default_rng(1)

    def walk():
        for i in range(4):
            yield _frame(i, rng)
        raise KeyboardInterrupt

    out = tmp_path / "r.sqlite"
    assert record_route(walk(), embedder, out)["frames"] == 4
    assert len(load_route(out, embedder.manifest_sha256)) == 4


def test_camera_failure_before_any_frame_leaves_no_file(tmp_path, embedder):
    def broken():
        raise CaptureError("cam0: unplugged")
        yield  # pragma: no cover

    out = tmp_path / "r.sqlite"
    with pytest.raises(CaptureError, match="unplugged"):
        record_route(broken(), embedder, out)
    assert not out.exists()
