"""Record a route, then navigate it, end to end on real components.

The same functions `intoer record` and `intoer navigate` call: real image decoding, the
shipped int8 ONNX model, a SQLite route file on disk, the OR-Tools network flow and the
cue policy.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import dataset
from intoer_app.capture.camera import frames
from intoer_app.capture.replay import ImageFolderCamera
from intoer_app.embed.embedder import Embedder
from intoer_app.evaluation.metrics import evaluate, load_gt
from intoer_app.nav.assemble import build_pipeline
from intoer_app.nav.walk import run_walk
from intoer_app.route.recorder import record_route
from intoer_app.speak.cue import CueKind


@pytest.fixture(scope="module")
def embedder() -> Embedder:
    return Embedder()


def test_gardens_point_day_right_on_day_left_route(tmp_path, embedder):
    gp = dataset("gardens_point_walking")
    route = tmp_path / "gp.sqlite"
    record_route(frames(ImageFolderCamera(gp / "day_left", fps=1.0)), embedder, route)
    pipe = build_pipeline(route, embedder=embedder)
    walk = run_walk(frames(ImageFolderCamera(gp / "day_right", fps=1.0)), pipe.core)
    m = evaluate(walk.predicted_indices(), load_gt(gp / "gt_aligned_pm2.csv"))
    print(f"Gardens Point day_right vs day_left online: P={m['precision']:.3f} "
          f"R={m['recall']:.3f} F1={m['f1']:.3f}")
    assert m["f1"] >= 0.95  # 0.997 with the shipped matcher (docs/accuracy.md)


def test_gardens_point_walk_over_a_recording_gap(tmp_path, embedder):
    """A route with a real recording gap: the camera was lost for 40 s while the route
    was recorded (day_left without frames 80..119, recording times kept), day_right
    walks all of it. The route file's times show the hole, so the matcher knows
    40 s of the route are missing; the user hears "off route" within 5 frames of
    leaving, "back on route" within 10 of rejoining, and no other state change (a calm
    "Still off route." reminder after 30 s aside)."""
    gp = dataset("gardens_point_walking")
    route = tmp_path / "gp_cut.sqlite"
    cut = ImageFolderCamera(gp / "day_left", fps=1.0)
    record_route((f for f in frames(cut) if not 80 <= f.seq < 120), embedder, route)
    pipe = build_pipeline(route, embedder=embedder)
    heard: list[tuple[int, CueKind, str]] = []
    step = {"q": -1}

    def feed():
        for f in frames(ImageFolderCamera(gp / "day_right", fps=1.0)):
            step["q"] = f.seq
            yield f

    run_walk(feed(), pipe.core, say=lambda cue: heard.append((step["q"], cue.kind, cue.text)))
    state = [(q, k) for q, k, text in heard
             if k in (CueKind.OFF_ROUTE, CueKind.BACK_ON_ROUTE) and text != "Still off route."]
    print(state)
    # truly off from query 82 (route frame 79 +- 2), truly back at 118 (route frame 120)
    assert [k for _, k in state] == [CueKind.OFF_ROUTE, CueKind.BACK_ON_ROUTE]
    assert 82 <= state[0][0] <= 82 + 5
    assert 118 <= state[1][0] <= 118 + 10


def test_demo_walk_end_to_end(tmp_path):
    out = tmp_path / "demo"
    proc = subprocess.run([sys.executable, "-m", "intoer_app.cli", "demo", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    print({k: summary[k] for k in ("precision", "recall", "f1", "off_route_frames_true",
                                   "off_route_frames_caught")})
    assert summary["precision"] >= 0.95
    assert summary["recall"] >= 0.90
    assert summary["off_route_announced"], "the detour must be reported off route"
    assert summary["off_route_frames_caught"] >= 0.5 * summary["off_route_frames_true"]
    assert (out / "cues.wav").stat().st_size > 44
    timeline = (out / "timeline.csv").read_text().splitlines()
    assert timeline[0].startswith("time_s,cue,text")
    kinds = [row.split(",")[1] for row in timeline[1:]]
    assert kinds[0] == "started" and CueKind.OFF_ROUTE.value in kinds
