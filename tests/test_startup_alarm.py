"""A navigation that cannot start is heard: earcon + one sentence, before the exit; under
systemd's restart loop it is said once and then at growing intervals, not every 10 s.

Real parts: the `intoer navigate` process, espeak-ng through the speech worker, the
engine and the device sink (which, with no sound card here, writes the WAV it would
have played), route files on disk.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, checkout_env
from intoer_app.errors import CaptureError, ConfigError, ModelError, RouteFileError
from intoer_app.speak.alarm import (STATE_FILE, AlarmState, Backoff, FailureSpeaker, decide,
                                    failure_sentence)
from intoer_app.speak.earcons import make_earcon
from intoer_app.speak.settings import AudioSettings
from intoer_app.speak.sinks import read_timeline
from intoer_app.speak.wavio import read_wav

needs_espeak = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng")


def intoer(*args: str, env: dict | None = None,
           timeout: float = 300) -> subprocess.CompletedProcess:
    full = checkout_env()
    full.pop("INVOCATION_ID", None)  # a test run under systemd must not back off by itself
    full.update(env or {})
    return subprocess.run([sys.executable, "-m", "intoer_app.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=full, cwd=REPO)


def one_error_line(proc: subprocess.CompletedProcess, needle: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("intoer: error:")]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def spoken(folder: Path) -> list[dict]:
    return [r for r in read_timeline(folder / "timeline.csv") if r["status"] == "played"]


# ---------------------------------------------------------------------- pure parts
def test_every_failure_has_its_own_sentence_naming_what_to_do():
    cases = [CaptureError("webcam:0: cannot open camera"),
             RouteFileError("r.sqlite: route was recorded with another model (...)"),
             RouteFileError("r.sqlite: route file not found"),
             RouteFileError("r.sqlite: route recording was not finished (...)"),
             RouteFileError("r.sqlite: not a route file or truncated (file is not a database)"),
             ConfigError("gpio button: gpiozero is not installed (apt install ...)"),
             ConfigError("c.toml: unknown key(s) in [match]: windoww"),
             ModelError("models/manifest.json: not found"),
             RuntimeError("something nobody expected")]
    sentences = [failure_sentence(e)[0] for e in cases]
    assert len(set(sentences)) == len(cases)
    for s in sentences:
        assert len(s.split()) <= 16, s  # short enough to hear whole through bone conduction
        assert any(w in s for w in ("Check", "Record", "Ask", "Choose")), s
    assert failure_sentence(cases[0])[1] == "camera_lost"
    assert failure_sentence(cases[6], "Recording")[0].startswith("Recording cannot start")


def test_backoff_over_an_hour_of_restarts_every_ten_seconds():
    state, said = None, []
    for k in range(360):
        now = 1_000_000.0 + 10.0 * k + 2.0 * (k % 3)  # start-up time varies a little
        go, state = decide(state, "Camera not found. Check the cable.", now)
        if go:
            said.append(now - 1_000_000.0)
    gaps = np.diff(said)
    assert said[0] == 0.0
    assert gaps[0] >= 30.0 and all(b >= a - 10.0 for a, b in zip(gaps, gaps[1:]))
    assert max(gaps) <= 600.0 + 12.0 and 6 <= len(said) <= 12  # not 360 times
    # Another failure is news: said at once; so is the same one after a quiet spell.
    assert decide(state, "Navigation cannot start: settings error.", now + 10)[0]
    later = now + 10 + Backoff().episode_gap_s + 1
    assert decide(state, "Camera not found. Check the cable.", later)[0]


def test_unreadable_state_and_clock_going_back_say_it(tmp_path):
    assert decide(AlarmState("x", 5000.0, 3, 5000.0), "x", 4000.0)[0]
    (tmp_path / STATE_FILE).write_text("{not json")
    sp = FailureSpeaker(mode="wav", wav_dir=tmp_path / "a", state_path=tmp_path / STATE_FILE,
                        backoff=True, settings=AudioSettings(speech=False))
    assert sp.announce(ConfigError("bad"))
    assert json.loads((tmp_path / STATE_FILE).read_text())["times_said"] == 1


# ---------------------------------------------------------------------- heard
@needs_espeak
def test_failure_is_earcon_then_speech_through_the_device_sink(tmp_path):
    """No sound card here: the device sink writes what it would have played."""
    sp = FailureSpeaker(mode="device", fallback_dir=tmp_path / "heard",
                        state_path=tmp_path / STATE_FILE, backoff=False)
    assert sp.announce(ConfigError("c.toml: bad value in [match]: ..."))
    wav, sr = read_wav(tmp_path / "heard" / "cues.wav")
    earcon = make_earcon("off_route", sr)
    assert np.array_equal(wav[:len(earcon)], earcon)
    words = wav[len(earcon):].astype(np.float64)
    assert len(words) / sr > 1.5 and np.sqrt(np.mean(words ** 2)) > 300
    [row] = spoken(tmp_path / "heard")
    assert row["speech"] in ("pyttsx3", "espeak-ng") and "config check" in row["text"]


@needs_espeak
def test_bad_settings_with_a_live_camera_are_said_before_exit(tmp_path):
    route = _finished_route(tmp_path)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[match]\nwindoww = 3\n")
    state = tmp_path / "state"
    proc = intoer("navigate", "--route", str(route), "--camera", "oak", "--config", str(cfg),
                  env={"INTOER_STATE_DIR": str(state)})
    one_error_line(proc, "windoww")
    [row] = spoken(state / "startup-failure")
    assert "settings error" in row["text"] and row["speech"] != "failed"
    assert float(row["duration_s"]) > 1.5


@needs_espeak
def test_missing_gpiozero_with_the_shipped_config_is_said(tmp_path):
    try:
        import gpiozero  # noqa: F401
        pytest.skip("gpiozero is installed here")
    except ImportError:
        pass
    route = _finished_route(tmp_path)
    proc = intoer("navigate", "--route", str(route), "--camera", "oak",
                  "--config", str(REPO / "deploy" / "config.toml"),
                  "--audio", "wav", "--wav-out", str(tmp_path / "heard"))
    one_error_line(proc, "gpiozero")
    [row] = spoken(tmp_path / "heard")
    assert "gpiozero" in row["text"] and row["cue"] == "info"


@needs_espeak
def test_unfinished_route_is_finished_and_navigation_goes_on(tmp_path):
    """A recording killed before it was finished no longer stops navigation: the route
    is finished at start; here the camera is then missing, and that is what is heard."""
    from intoer_app.route.store import route_summary

    route = _finished_route(tmp_path, finish=False)
    assert route_summary(route)["complete"] is False
    proc = intoer("navigate", "--route", str(route), "--camera", f"webcam:{tmp_path / 'nodev'}",
                  "--audio", "wav", "--wav-out", str(tmp_path / "heard"))
    one_error_line(proc, "nodev")
    assert route_summary(route)["complete"] is True and route_summary(route)["frames"] == 12
    [row] = spoken(tmp_path / "heard")
    assert row["text"] == "Camera not found. Check the cable."


@needs_espeak
def test_restart_loop_backs_off_then_says_it_again(tmp_path):
    """Under systemd (INVOCATION_ID set) the same failure three times in a row is said
    once; once the wait has passed it is said again."""
    route = _finished_route(tmp_path)
    state = tmp_path / "state"
    env = {"INTOER_STATE_DIR": str(state), "INVOCATION_ID": "0123456789abcdef"}
    args = ("navigate", "--route", str(route), "--camera", "oak", "--config",
            str(tmp_path / "missing.toml"))
    heard = []
    for _ in range(3):
        proc = intoer(*args, env=env)
        one_error_line(proc, "missing.toml")
        heard.append("intoer: said aloud:" in proc.stderr)
    assert heard == [True, False, False]
    assert "not said aloud again" in proc.stderr
    st = json.loads((state / STATE_FILE).read_text())
    st["said_at"] -= Backoff().first_s + 1  # as if the first restarts had been longer ago
    st["seen_at"] -= 1
    (state / STATE_FILE).write_text(json.dumps(st))
    proc = intoer(*args, env=env)
    assert "intoer: said aloud:" in proc.stderr
    assert json.loads((state / STATE_FILE).read_text())["times_said"] == 2
    # A person running it again (no INVOCATION_ID) always hears it.
    proc = intoer(*args, env={"INTOER_STATE_DIR": str(state)})
    assert "intoer: said aloud:" in proc.stderr


def _finished_route(tmp_path: Path, finish: bool = True, n: int = 12) -> Path:
    """A real route: real images through the real embedder into a route file; left
    unfinished (as a killed recording leaves it) when ``finish`` is False."""
    import cv2
    from intoer_app.embed.embedder import Embedder
    from intoer_app.route.store import RouteWriter

    emb = Embedder()
    rng = np.random.default_rng(0)
    base = cv2.resize(rng.integers(0, 255, size=(60, 200, 3), dtype=np.uint8), (320 + 30 * n, 240))
    route = tmp_path / "r.sqlite"
    w = RouteWriter(route, manifest_sha256=emb.manifest_sha256, dim=emb.dim)
    for i in range(n):
        w.add_frame(i / 10.0, emb.embed(np.ascontiguousarray(base[:, i * 30:i * 30 + 320])))
    if finish:
        w.finish(emb.decode)
    else:
        w.abort()
    return route
