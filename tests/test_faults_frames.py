"""Issue 11 point 4: one bad file never stops a walk, and a bad landmark list is refused
with its line. Real Gardens Point images, the real embedder, OpenCV decoding real files
(0-byte, truncated, text named .jpg), the CLI as a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from intoer_app.capture.camera import frames
from intoer_app.capture.replay import UNREADABLE, ImageFolderCamera
from intoer_app.capture.session import SessionWriter
from intoer_app.capture.session_camera import SessionCamera
from intoer_app.embed.embedder import Embedder
from intoer_app.errors import RouteFileError
from intoer_app.nav.assemble import build_pipeline
from intoer_app.nav.core import UNREADABLE_SAY_AFTER
from intoer_app.nav.walk import run_walk
from intoer_app.route.landmarks import TypedLandmark, read_landmarks
from intoer_app.route.recorder import record_route
from intoer_app.route.store import load_route
from tests.conftest import dataset

UNREADABLE_CUE = "Camera images unreadable."


def intoer(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "intoer_app.cli", *args], capture_output=True,
                          text=True, timeout=300)


def walk_folder(tmp: Path, n: int, bad: dict[int, bytes], name="walk") -> Path:
    """``n`` real Gardens Point frames (symlinks), with ``bad[i]`` written in place of i."""
    src = sorted((dataset("gardens_point_walking") / "day_left").glob("*.jpg"))[:n]
    folder = tmp / name
    folder.mkdir()
    for i, p in enumerate(src):
        dst = folder / f"{i:04d}.jpg"
        if i in bad:
            dst.write_bytes(bad[i])
        else:
            dst.symlink_to(p)
    return folder


def bad_files(tmp: Path) -> list[bytes]:
    real = sorted((dataset("gardens_point_walking") / "day_left").glob("*.jpg"))[0].read_bytes()
    return [b"", real[: len(real) // 40], b"not an image, a note saved as .jpg\n"]


@pytest.fixture(scope="module")
def embedder():
    return Embedder()


def test_folder_camera_skips_what_it_cannot_decode(tmp_path):
    zero, truncated, text = bad_files(tmp_path)
    folder = walk_folder(tmp_path, 6, {1: zero, 3: truncated, 4: text})
    got = list(frames(ImageFolderCamera(folder)))
    assert [f.seq for f in got] == list(range(6))
    assert [f.image is None for f in got] == [False, True, False, True, True, False]
    assert "0001.jpg: not a readable image" in got[1].extra[UNREADABLE]
    assert "0003.jpg: truncated JPEG" in got[3].extra[UNREADABLE] and UNREADABLE not in got[0].extra


def test_record_cli_skips_and_counts_bad_files(tmp_path):
    zero, truncated, text = bad_files(tmp_path)
    folder = walk_folder(tmp_path, 12, {2: zero, 5: truncated, 9: text})
    out = tmp_path / "r.sqlite"
    proc = intoer("record", "--camera", f"folder:{folder}", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert '"frames": 9' in proc.stdout and '"unreadable": 3' in proc.stdout
    assert "Traceback" not in proc.stderr
    assert len(load_route(out)) == 9


def test_navigate_says_unreadable_once_for_a_run(tmp_path, embedder):
    route_folder = walk_folder(tmp_path, 30, {}, "route")
    route = tmp_path / "r.sqlite"
    record_route(frames(ImageFolderCamera(route_folder)), embedder, route)
    zero, truncated, text = bad_files(tmp_path)
    # one bad file alone (only logged), then a run of 12 bad ones, then good frames
    bad = {3: text, **{i: (zero, truncated, text)[i % 3] for i in range(8, 20)}}
    walk = walk_folder(tmp_path, 30, bad)
    pipe = build_pipeline(route, embedder=embedder)
    log = run_walk(frames(ImageFolderCamera(walk)), pipe.core)
    said = [c for c in log.cues if c.text == UNREADABLE_CUE]
    assert len(said) == 1 and said[0].frame == 8 + UNREADABLE_SAY_AFTER - 1
    assert said[0].earcon == "camera_lost"
    assert pipe.core.unreadable == 13 and log.frames == 30
    skipped = [s.skipped for s in log.steps if s.skipped]
    assert len(skipped) == 13 and sum("truncated JPEG" in s for s in skipped) == 4

    proc = intoer("navigate", "--route", str(route), "--camera", f"folder:{walk}", "--audio", "none")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(UNREADABLE_CUE) == 1 and "Traceback" not in proc.stderr


def test_session_keeps_an_unreadable_frame_unreadable(tmp_path):
    zero, *_ = bad_files(tmp_path)
    folder = walk_folder(tmp_path, 3, {1: zero})
    with SessionWriter(tmp_path / "s", kind="record") as w:
        for f in frames(ImageFolderCamera(folder)):
            w.write_frame(f)
    assert w.frames_saved == 3
    got = list(frames(SessionCamera(tmp_path / "s")))
    assert [f.image is None for f in got] == [False, True, False]
    assert UNREADABLE in got[1].extra


def _lm_file(tmp_path, data: bytes) -> Path:
    p = tmp_path / "landmarks.txt"
    p.write_bytes(data)
    return p


def test_landmark_past_the_end_refused_with_line(tmp_path):
    p = _lm_file(tmp_path, b"frame_index,kind,label\n2,door,main door\n99999,turn,left turn\n")
    with pytest.raises(RouteFileError, match=r"landmarks.txt:3: frame_index 99999 is past"):
        read_landmarks(p, n_frames=12)
    folder = walk_folder(tmp_path, 12, {})
    out = tmp_path / "r.sqlite"
    proc = intoer("record", "--camera", f"folder:{folder}", "--out", str(out), "--landmarks", str(p))
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("intoer: error:")]
    assert proc.returncode == 2 and len(lines) == 1 and "landmarks.txt:3" in lines[0]
    assert not out.exists()  # refused before recording: the name stays free


def test_landmark_past_the_end_of_a_live_recording_keeps_the_route(tmp_path, embedder):
    """Frame count unknown up front (live camera): the route is finished, then refused."""
    folder = walk_folder(tmp_path, 8, {})
    out = tmp_path / "r.sqlite"
    lms = [TypedLandmark(2, "door", "main door", "lm.txt:1"),
           TypedLandmark(99999, "turn", "left turn", "lm.txt:2")]
    with pytest.raises(RouteFileError, match=r"lm.txt:2: landmark frame_index 99999 is past"):
        record_route(frames(ImageFolderCamera(folder)), embedder, out, landmarks=lms)
    route = load_route(out)
    assert len(route) == 8 and [lm.label for lm in route.landmarks] == ["main door"]


def test_duplicate_landmark_refused_with_both_lines(tmp_path):
    p = _lm_file(tmp_path, b"2,door,main door\n# note\n5,turn,left\n2,door,Main door\n")
    with pytest.raises(RouteFileError, match=r"landmarks.txt:4: .* duplicates line 1"):
        read_landmarks(p)
    # two different landmarks at one frame are fine
    assert len(read_landmarks(_lm_file(tmp_path, b"2,door,main door\n2,crossing,zebra\n"))) == 2


def test_bom_accepted(tmp_path):
    p = _lm_file(tmp_path, "\ufeffframe_index,kind,label\n3,door,café door\n".encode("utf-8"))
    assert [(lm.frame_index, lm.label) for lm in read_landmarks(p)] == [(3, "café door")]


def test_non_utf8_is_one_line_naming_the_line(tmp_path):
    p = _lm_file(tmp_path, "1,door,front\n3,door,caf\xe9 door\n".encode("latin-1"))
    with pytest.raises(RouteFileError, match=r"landmarks.txt:2: not UTF-8 text \(byte 0xe9\)"):
        read_landmarks(p)
    folder = walk_folder(tmp_path, 4, {})
    proc = intoer("record", "--camera", f"folder:{folder}", "--out", str(tmp_path / "r.sqlite"),
                  "--landmarks", str(p))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "landmarks.txt:2: not UTF-8" in proc.stderr
