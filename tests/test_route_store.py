"""Route files on real SQLite: round trip, WAL, refusal of other models and damage."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from intoer_app.capture.frame import GnssFix
from intoer_app.errors import RouteFileError
from intoer_app.route.landmarks import read_landmarks
from intoer_app.route.store import RouteWriter, finish_route, load_route, route_summary

DIM = 64


def _decode(codes: np.ndarray) -> np.ndarray:
    return codes.astype(np.float32) / 255.0


def _write(path, n=20, sha="a" * 64, finish=True):
    rng = np.random.default_rng(1)
    codes = rng.integers(0, 256, size=(n, DIM), dtype=np.uint8)
    w = RouteWriter(path, manifest_sha256=sha, dim=DIM, camera="test", name="walk")
    for i, c in enumerate(codes):
        w.add_frame(i * 0.1, c, b"jpg", GnssFix(-27.47 + i * 1e-5, 153.03, 1, 7, 0.9) if i % 2 else None)
    w.add_landmark(5, "door", "main door")
    if finish:
        w.finish(_decode)
    else:
        w.abort()
    return codes


def test_round_trip(tmp_path):
    path = tmp_path / "r.sqlite"
    codes = _write(path)
    route = load_route(path, expected_manifest_sha256="a" * 64)
    assert np.array_equal(route.codes, codes)
    assert route.timestamps[3] == pytest.approx(0.3)
    assert route.landmarks[0].label == "main door" and route.landmarks[0].frame_index == 5
    assert route.gnss[0] is None and route.gnss[1].satellites == 7
    assert np.allclose(route.mean, _decode(codes).mean(axis=0), atol=1e-6)
    assert np.allclose(route.std, _decode(codes).std(axis=0), atol=1e-6)
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_other_model_refused(tmp_path):
    path = tmp_path / "r.sqlite"
    _write(path)
    with pytest.raises(RouteFileError, match="another model"):
        load_route(path, expected_manifest_sha256="b" * 64)


def test_truncated_file_refused(tmp_path):
    path = tmp_path / "r.sqlite"
    _write(path, n=400)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    with pytest.raises(RouteFileError, match=str(path.name)):
        load_route(path)


def test_garbage_file_refused(tmp_path):
    path = tmp_path / "r.sqlite"
    path.write_bytes(b"this is not a database" * 100)
    with pytest.raises(RouteFileError, match="not a route file"):
        load_route(path)


def test_interrupted_recording_keeps_frames_and_can_be_finished(tmp_path):
    path = tmp_path / "r.sqlite"
    codes = _write(path, finish=False)
    assert route_summary(path)["frames"] == len(codes)
    with pytest.raises(RouteFileError, match="not finished"):
        load_route(path)
    finish_route(path, _decode)
    assert np.array_equal(load_route(path).codes, codes)


def test_commits_while_recording(tmp_path):
    """Frames are durable within the commit interval, before the writer is closed."""
    path = tmp_path / "r.sqlite"
    w = RouteWriter(path, manifest_sha256="a" * 64, dim=DIM, commit_interval_s=0.0)
    w.add_frame(0.0, np.zeros(DIM, np.uint8))
    w.add_frame(0.1, np.ones(DIM, np.uint8))
    with sqlite3.connect(path) as other:
        assert other.execute("SELECT count(*) FROM frames").fetchone()[0] == 2
    w.abort()


def test_existing_file_not_overwritten(tmp_path):
    path = tmp_path / "r.sqlite"
    _write(path)
    with pytest.raises(RouteFileError, match="already exists"):
        RouteWriter(path, manifest_sha256="a" * 64, dim=DIM)


def test_landmarks_file(tmp_path):
    f = tmp_path / "lm.txt"
    f.write_text("frame_index,kind,label\n# comment\n12,door,main door\n3,crossing,zebra crossing, busy\n")
    lms = read_landmarks(f)
    assert [(lm.frame_index, lm.kind) for lm in lms] == [(3, "crossing"), (12, "door")]
    assert lms[0].label == "zebra crossing, busy"
    f.write_text("x,door\n")
    with pytest.raises(RouteFileError, match=r"lm.txt:1"):
        read_landmarks(f)


def test_full_disk_stops_cleanly_and_keeps_committed_frames(tmp_path):
    """SQLITE_FULL (here from a page cap, the same error a full card gives) ends the
    recording with one clear error; what was committed before stays readable."""
    path = tmp_path / "r.sqlite"
    w = RouteWriter(path, manifest_sha256="a" * 64, dim=4096, commit_interval_s=0.0)
    w._db.execute("PRAGMA max_page_count = 60")
    rng = np.random.default_rng(0)
    with pytest.raises(RouteFileError, match="cannot write the route") as err:
        for i in range(1000):
            w.add_frame(i * 0.1, rng.integers(0, 256, 4096, dtype=np.uint8))
    kept = route_summary(path)["frames"]
    assert kept > 0 and f"{kept} frames kept" in str(err.value)
    finish_route(path, _decode)
    assert len(load_route(path)) == kept
