"""The real speech worker process (pyttsx3 / espeak-ng), its watchdog and its fallbacks."""

from __future__ import annotations

import os
import shutil
import time

import numpy as np
import pytest

from intoer_app.errors import ConfigError
from intoer_app.speak.earcons import peak_dbfs
from intoer_app.speak.tts import SpeechWorker, TtsSettings

pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng")


@pytest.fixture(scope="module")
def worker():
    w = SpeechWorker(TtsSettings(timeout_s=2.0))
    assert w.start(), w.backend_info
    yield w
    w.close()


def test_renders_speech_longer_text_longer(worker):
    short = worker.render("Off route.")
    long = worker.render("Main door in about fifteen metres, then the crossing.")
    assert short is not None and long is not None
    assert short.backend in ("pyttsx3", "espeak-ng")
    assert 0.3 < short.duration_s < 2.5
    assert long.duration_s > 2 * short.duration_s
    assert peak_dbfs(long.samples) <= -6.0
    # Not silence: a good share of 20 ms frames carry energy.
    frames = long.samples[: len(long.samples) // 441 * 441].reshape(-1, 441).astype(float)
    assert np.mean(np.sqrt((frames ** 2).mean(axis=1)) > 300) > 0.4
    assert worker.render("   ") is None


def test_hanging_worker_is_replaced(worker):
    pid = worker.pid
    assert pid is not None and worker.ping() == pid
    t0 = time.monotonic()
    assert worker.stall(60.0) is False  # the real worker process sleeps; watchdog fires
    assert time.monotonic() - t0 < 30.0
    assert worker.restarts >= 1
    new_pid = worker.pid
    assert new_pid is not None and new_pid != pid
    assert not os.path.exists(f"/proc/{pid}"), "the hung worker must be killed and reaped"
    speech = worker.render("Back on route.")
    assert speech is not None and speech.duration_s > 0.3


def test_espeak_cli_backend_and_total_failure():
    w = SpeechWorker(TtsSettings(backend="espeak-ng", rate=200))
    try:
        assert w.start()
        s = w.render("Arrived.")
        assert s is not None and s.backend == "espeak-ng" and s.duration_s > 0.3
    finally:
        w.close()
    broken = SpeechWorker(TtsSettings(backend="espeak-ng", espeak_path="/nonexistent/espeak-ng"))
    try:
        broken.start()
        assert broken.render("Arrived.") is None
    finally:
        broken.close()


def test_bad_settings_are_config_errors():
    with pytest.raises(ConfigError, match="backend"):
        TtsSettings(backend="festival")
    with pytest.raises(ConfigError, match="volume"):
        TtsSettings(volume=1.5)


def test_audio_settings_carry_speech_settings():
    from intoer_app.speak.settings import AudioSettings

    a = AudioSettings(rate=200, voice="en-gb", volume=0.5, tts_backend="espeak-ng")
    t = a.tts_settings()
    assert (t.rate, t.voice, t.volume, t.backend) == (200, "en-gb", 0.5, "espeak-ng")
    with pytest.raises(ConfigError, match="rate"):
        AudioSettings(rate=20)
    with pytest.raises(ConfigError, match="preempt_min_priority"):
        AudioSettings(preempt_min_priority=7)


def test_voice_and_rate_change_the_audio():
    fast = SpeechWorker(TtsSettings(backend="espeak-ng", rate=300))
    slow = SpeechWorker(TtsSettings(backend="espeak-ng", rate=120))
    try:
        text = "Reached the main door of the bakery."
        a, b = fast.render(text), slow.render(text)
        assert a is not None and b is not None
        assert b.duration_s > 1.8 * a.duration_s
    finally:
        fast.close()
        slow.close()
