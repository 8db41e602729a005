"""Replays through the real-time loop give what the synchronous path gives, on one clock,
and the replay check compares what was heard (issue 12, point 1).

Real parts throughout: Gardens Point images decoded by OpenCV, the shipped ONNX model,
a real route file, espeak-ng speech rendered into the WAV.
"""

from __future__ import annotations

import csv
import logging
import threading
import time

import numpy as np
import pytest

from conftest import recorded_gp_walk
from intoer_app.cli import main
from intoer_app.speak.sinks import WavTimelineSink, read_timeline
from intoer_app.speak.wavio import read_wav

N = 60  # frames of each traverse: enough for progress cues, short enough for CI



@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    root = tmp_path_factory.mktemp("gp")
    return (*recorded_gp_walk(root, N), root)


def _navigate(route, query, out, *extra):
    assert main(["navigate", "--route", str(route), "--camera", f"folder:{query}",
                 "--wav-out", str(out), "--positions", str(out / "positions.csv"),
                 "--quiet-stdout", *extra]) == 0


def test_realtime_replay_of_a_real_folder_equals_the_synchronous_walk(walk, tmp_path):
    route, query, _ = walk
    _navigate(route, query, tmp_path / "sync")
    _navigate(route, query, tmp_path / "rt", "--realtime")
    sync_pos = (tmp_path / "sync" / "positions.csv").read_text().splitlines()
    rt_pos = (tmp_path / "rt" / "positions.csv").read_text().splitlines()
    assert len(sync_pos) == N + 1, "every frame gets a row (none dropped as stale)"
    assert rt_pos == sync_pos
    sync_tl = read_timeline(tmp_path / "sync" / "timeline.csv")
    rt_tl = read_timeline(tmp_path / "rt" / "timeline.csv")
    assert rt_tl == sync_tl
    first = rt_tl[0]
    assert (first["cue"], first["status"], float(first["time_s"])) == ("started", "played", 0.0)
    assert float(rt_tl[-1]["time_s"]) <= (N - 1) / 10.0 + 0.5  # on the frames' clock
    sync_wav, sr = read_wav(tmp_path / "sync" / "cues.wav")
    rt_wav, _ = read_wav(tmp_path / "rt" / "cues.wav")
    assert abs(len(rt_wav) - len(sync_wav)) <= sr / 10.0  # within one frame at 10 fps
    assert len(rt_wav) / sr < N / 10.0 + 5.0  # a 6 s walk, not the machine's uptime


def test_replay_check_compares_what_was_heard(walk, tmp_path):
    route, query, _ = walk
    session = tmp_path / "S"
    _navigate(route, query, tmp_path / "live", "--session-out", str(session))
    heard = read_timeline(session / "heard.csv")
    assert heard == read_timeline(tmp_path / "live" / "timeline.csv")
    assert main(["replay", str(session), "--out", str(tmp_path / "again")]) == 0

    # The live run heard one cue less than the policy issued (e.g. it was cut):
    rows = heard
    rows[1]["status"], rows[1]["reason"] = "dropped", "stale"
    with (session / "heard.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    assert main(["replay", str(session), "--out", str(tmp_path / "again2")]) == 1
    import json
    result = json.loads((tmp_path / "again2" / "replay.json").read_text())
    assert result["compare"]["positions"]["identical"] is True
    assert result["compare"]["heard"]["identical"] is False
    assert result["compare"]["heard"]["first_difference"] == 1


def test_wav_of_a_stream_on_the_boot_clock_starts_at_its_first_sound(tmp_path):
    sink = WavTimelineSink.in_dir(tmp_path, 8000)
    tone = np.full(800, 1000, np.int16)
    sink.play(tone, 86_400.0)  # a device up for a day
    sink.play(tone, 86_402.0)
    sink.stop(86_402.05)  # pre-empted 50 ms in
    sink.close()
    audio, sr = read_wav(tmp_path / "cues.wav")
    assert len(audio) == 2 * sr + 400
    assert (audio[:800] == 1000).all() and not audio[800:2 * sr].any()


def test_stats_line_counts_drops_and_rate_while_running(tmp_path, caplog):
    """The periodic line reports the frames dropped so far and the rate, not zeros."""
    from intoer_app.capture.frame import Frame
    from intoer_app.nav.realtime import RealtimeLoop

    class FastLiveCamera:  # a live camera faster than the embedder (drops expected)
        name, live = "fast", True

        def __init__(self):
            self.n = 0

        def open(self): pass

        def read(self):
            time.sleep(0.005)
            self.n += 1
            return Frame(seq=self.n, timestamp=time.monotonic(),
                         image=np.zeros((8, 8, 3), np.uint8))

        def close(self): pass

    class SlowCore:  # stands in for a slow board: this test is about the counters
        def start(self, t): return []
        def embed(self, frame):
            time.sleep(0.03)
            return np.zeros(4, np.uint8)
        def localize(self, frame, code):
            return type("S", (), {"cues": [], "match": None})()
        def finish(self, t): return []

    caplog.set_level(logging.INFO, logger="intoer_app.nav.realtime")
    loop = RealtimeLoop(FastLiveCamera(), SlowCore(), stats_every_s=0.3)
    timer = threading.Timer(1.0, loop.stop)
    timer.start()
    loop.run()
    lines = [r.getMessage() for r in caplog.records if "dropped stale" in r.getMessage()]
    assert len(lines) >= 2  # at least one periodic line before the final one
    periodic = lines[0]
    dropped = int(periodic.split(" dropped stale")[0].split(", ")[-1])
    fps = float(periodic.split(" fps;")[0].split(", ")[-1])
    assert dropped > 0 and fps > 0.0, periodic
