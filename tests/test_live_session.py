"""Session folders on disk: write-through recording, exact read-back, replay camera,
and a full disk (a real ENOSPC from /dev/full) that stops frames but not the walk."""

from __future__ import annotations

import json
import logging
import os

import numpy as np
import pytest

from intoer_app.capture.camera import open_camera
from intoer_app.capture.frame import Frame, GnssFix
from intoer_app.capture.session import SessionWriter, load_session
from intoer_app.capture.session_camera import SessionCamera
from intoer_app.errors import CaptureError
from intoer_app.match.result import MatchResult
from intoer_app.speak.cue import Cue, CueKind, Priority


def _frame(i: int, depth: bool = False) -> Frame:
    rng = np.random.default_rng(i)
    img = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    gnss = GnssFix(-27.4698 + i * 1e-6, 153.0251, 1, 9, 0.8, age_s=0.1 * i) if i % 2 == 0 else None
    return Frame(i, 1000.0 + i / 7.0, img, depth=np.full((48, 64), 900 + i, np.uint16) if depth else None,
                 gnss=gnss)


def test_write_and_read_back_exactly(tmp_path):
    folder = tmp_path / "s1"
    w = SessionWriter(folder, kind="navigate", camera="oak", route_file="maps/a.sqlite",
                      model_sha256="f" * 64, settings={"matcher": "online", "match": {"window": 10}})
    replayed = [w.write_frame(_frame(i, depth=(i == 1))) for i in range(4)]
    w.event(1000.2, "button", "repeat", frame=1)
    w.cue(Cue(CueKind.PROGRESS, "Halfway, 25 percent", Priority.LOW, time=1000.3, frame=2))
    w.position(2, MatchResult(2, 17, 0.8125))
    w.position(3, MatchResult(3, None, 0.1))
    w.position(4, None)
    # write-through: rows are on disk before close()
    assert (folder / "events.csv").read_text().count("\n") == 2
    w.close({"stats": {"dropped": 3}})

    m = json.loads((folder / "manifest.json").read_text())
    assert m["schema_version"] == 1 and m["kind"] == "navigate" and m["frames_saved"] == 4
    assert m["model_manifest_sha256"] == "f" * 64 and m["settings"]["match"]["window"] == 10
    assert m["stats"] == {"dropped": 3} and not m["disk_full"]
    data = load_session(folder)
    assert [r.timestamp for r in data.frames] == [_frame(i).timestamp for i in range(4)]
    assert data.frames[0].gnss == _frame(0).gnss and data.frames[1].gnss is None
    assert data.events[0].kind == "button" and data.events[0].frame == 1
    assert data.positions == [(2, 17, 0.8125), (3, None, 0.1), (4, None, None)]
    assert data.cues[0]["text"] == "Halfway, 25 percent"

    cam = open_camera(f"replay:{folder}")
    assert isinstance(cam, SessionCamera)
    cam.open()
    got = []
    while (f := cam.read()) is not None:
        got.append(f)
    # the frame the live core saw (returned by write_frame) == the frame the replay reads
    for a, b in zip(replayed, got):
        assert np.array_equal(a.image, b.image) and a.timestamp == b.timestamp and a.gnss == b.gnss
    assert got[1].depth is not None and int(got[1].depth[0, 0]) == 901
    assert cam.events_after()[1][0].value == "repeat"


def test_refuses_non_empty_folder_and_bad_sessions(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "keep.txt").write_text("mine")
    with pytest.raises(CaptureError, match="exists and is not empty"):
        SessionWriter(tmp_path / "x")
    with pytest.raises(CaptureError, match="no manifest.json"):
        load_session(tmp_path)
    w = SessionWriter(tmp_path / "s")
    w.close()
    (tmp_path / "s" / "frames.csv").write_text("wrong,header\n")
    with pytest.raises(CaptureError, match="frames.csv: unexpected columns"):
        load_session(tmp_path / "s")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="/dev/full not available")
def test_disk_full_stops_frames_logs_once_and_keeps_going(tmp_path, caplog):
    folder = tmp_path / "s"
    w = SessionWriter(folder, kind="navigate")
    for i in range(3):
        w.write_frame(_frame(i))
    # the next frame file lands on a device that always answers ENOSPC
    (folder / "frames" / "000003.jpg").symlink_to("/dev/full")
    caplog.set_level(logging.ERROR)
    out = [w.write_frame(_frame(i)) for i in range(3, 8)]
    w.position(7, MatchResult(7, 5, 0.9))
    w.close()
    assert all(o.image.shape == (48, 64, 3) for o in out)  # navigation still gets frames
    assert w.disk_full and w.frames_saved == 3 and w.frames_not_saved == 5
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and "disk full" in errors[0].getMessage()
    data = load_session(folder)
    assert [r.file for r in data.frames[:3]] == ["000000.jpg", "000001.jpg", "000002.jpg"]
    assert all(r.file == "" for r in data.frames[3:])
    assert data.positions == [(7, 5, 0.9)]
    assert json.loads((folder / "manifest.json").read_text())["disk_full"] is True
    cam = SessionCamera(folder)
    cam.open()
    assert len(cam) == 3 and sum(1 for _ in iter(cam.read, None)) == 3


def test_truncated_last_row_is_ignored(tmp_path):
    folder = tmp_path / "s"
    w = SessionWriter(folder, kind="record")
    for i in range(2):
        w.write_frame(_frame(i))
    w.close()
    with open(folder / "frames.csv", "a") as fh:
        fh.write("2,1000.2")  # power cut mid-row
    assert len(load_session(folder).frames) == 2
