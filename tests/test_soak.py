"""The soak script's short variant: the real pipeline on a live-like looping camera,
and a log that reports dropped frames and memory while it runs (issue 11)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from conftest import dataset

REPO = Path(__file__).resolve().parents[1]


def test_soak_logs_dropped_frames_and_memory_while_running(tmp_path):
    from intoer_app.capture.camera import frames
    from intoer_app.capture.replay import ImageFolderCamera
    from intoer_app.embed.embedder import Embedder
    from intoer_app.route.recorder import record_route

    ref = dataset("corridor", "ref")
    route = tmp_path / "r.sqlite"
    record_route(frames(ImageFolderCamera(ref)), Embedder(), route, camera="folder")
    # 1,200 frames/s (0.8 ms a frame) is far faster than any CPU embeds with this model
    # (the int8 ONNX run alone takes 2.7-6.5 ms here; at 300 frames/s 16 % of the frames
    # dropped, too close to none): frames must drop, and the log must say so while it runs.
    # The summary must be a line of its own (the report thread's last line once ran into it)
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "soak.py"), "--route", str(route),
                           "--folder", str(dataset("corridor", "query")), "--frames", "2400",
                           "--fps", "1200", "--every", "0.5"],
                          capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    running = [line for line in lines if line.startswith("soak ")]
    assert len(running) >= 2, proc.stdout  # reported while it ran, not only at exit
    assert all("dropped stale" in line and "rss" in line for line in running)
    summary = json.loads(lines[-1])
    assert summary["frames"] == 2400 and summary["dropped"] > 0
    assert summary["localized"] + summary["dropped"] == 2400
    assert int(running[-1].split(" dropped stale")[0].split(", ")[-1]) > 0
