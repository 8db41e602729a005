"""Audio recovers during a walk: a sound device that appears later is used, and a cue
held by a speech worker that hung or died is spoken by its replacement if still current.

The sound card is the one absent part here, so a stand-in ``aplay`` (a shell script that
fails like aplay without a card while a flag file exists, and otherwise keeps the WAV it
was given) plays the device; the probe, the sink, the engine and the speech worker are
the real ones.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from intoer_app.speak.cue import Cue, CueKind, Priority
from intoer_app.speak.earcons import make_earcon
from intoer_app.speak.engine import AudioEngine, AudioSettings
from intoer_app.speak.sinks import DeviceSink, WavTimelineSink
from intoer_app.speak.tts import SpeechWorker, TtsSettings
from intoer_app.speak.wavio import read_wav

SR = 22050
needs_espeak = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng")

FAKE_APLAY = """#!/bin/sh
# Stand-in for aplay: no card while $STATE/unplugged exists, else keep what was played.
for last; do :; done
if [ -e "{state}/unplugged" ]; then
  echo "aplay: main:831: audio open error: No such file or directory" >&2
  exit 1
fi
n=$(ls "{state}/played" | wc -l)
cp "$last" "{state}/played/$(printf %03d "$n")_$(basename "$last")"
"""


@pytest.fixture
def card(tmp_path) -> Path:
    """A folder whose ``aplay`` plays into ``played/``; ``unplugged`` = no device."""
    (tmp_path / "played").mkdir()
    aplay = tmp_path / "aplay"
    aplay.write_text(FAKE_APLAY.format(state=tmp_path))
    aplay.chmod(0o755)
    (tmp_path / "unplugged").touch()
    return tmp_path


def _played(card: Path) -> list[np.ndarray]:
    """Sounds the device played (probes are silence: left out)."""
    out = []
    for p in sorted((card / "played").iterdir()):
        if "probe" not in p.name:
            out.append(read_wav(p)[0])
    return out


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_device_plugged_in_later_is_used_and_lost_again_falls_back(card):
    clock = Clock()
    sink = DeviceSink(fallback_dir=card / "fallback", aplay=str(card / "aplay"),
                      reprobe_s=2.0, clock=clock)
    assert sink.fallback is not None  # no device at start
    a, b, c = (make_earcon(n) for n in ("off_route", "back_on_route", "arrived"))
    sink.play(a, 0.0)
    (card / "unplugged").unlink()  # earphones plugged in
    clock.t = 1.0
    sink.play(a, 1.0)  # probed 1 s ago: not yet probed again
    clock.t = 2.5
    sink.play(b, 2.5)  # probe answers: heard on the device
    assert sink.fallback is None and sink.recoveries == 1
    sink._proc.wait(5)  # let the device finish playing it
    (card / "unplugged").touch()  # and pulled out again
    sink.play(c, 4.0)  # this aplay fails ...
    sink._proc.wait(5)
    sink.play(c, 5.0)  # ... so the next sound goes to the WAV again
    assert sink.fallback is not None
    sink.close()
    played = _played(card)
    assert len(played) == 1 and np.array_equal(played[0], b)
    wav, sr = read_wav(card / "fallback" / "cues.wav")
    assert sr == SR
    # The WAV holds what was not heard, at its times: a at 0 s and 1 s, c at 5 s, no b.
    assert np.array_equal(wav[:len(a)], a)
    assert np.array_equal(wav[SR:SR + len(a)], a)
    assert np.array_equal(wav[5 * SR:5 * SR + len(c)], c)
    assert not np.any(wav[int(2.5 * SR):int(2.5 * SR) + len(b)])


def test_injected_probe_and_real_engine_switch_to_the_device(card):
    """The probe is behind the sink interface: an injected one decides, and the real
    realtime engine keeps going through whatever the sink chose."""
    answers = ["no card", "no card", None]
    (card / "unplugged").unlink()  # the stand-in aplay plays; only the probe says no
    sink = DeviceSink(fallback_dir=card / "fallback", aplay=str(card / "aplay"),
                      probe=lambda: answers.pop(0) if len(answers) > 1 else answers[0],
                      reprobe_s=0.2)
    engine = AudioEngine(sink, AudioSettings(pause_s=0.0), tts=None).start()
    engine.say(Cue(CueKind.OFF_ROUTE, "", Priority.URGENT, earcon="off_route"))
    time.sleep(0.8)
    engine.say(Cue(CueKind.BACK_ON_ROUTE, "", Priority.HIGH, earcon="back_on_route"))
    time.sleep(0.8)
    engine.say(Cue(CueKind.ARRIVED, "", Priority.HIGH, earcon="arrived"))
    timeline = engine.close()
    assert [e.status for e in timeline] == ["played"] * 3
    played = _played(card)
    assert [len(x) for x in played] == [len(make_earcon("arrived"))]
    assert sink.recoveries == 1


@needs_espeak
@pytest.mark.parametrize("how", ["stall", "die"])
def test_cue_held_by_a_replaced_worker_is_rendered_again(how):
    w = SpeechWorker(TtsSettings(backend="espeak-ng", timeout_s=2.0))
    try:
        assert w.start(), w.backend_info
        pid = w.pid
        assert w.fail_next_render(how, 60.0)
        speech = w.render("About halfway.")
        assert speech is not None and speech.duration_s > 0.3
        assert (w.restarts, w.respoken) == (1, 1) and w.pid not in (None, pid)
        # No longer current: not rendered again (silence beats a late cue).
        assert w.fail_next_render(how, 60.0)
        assert w.render("Main door ahead.", still_current=lambda: False) is None
        assert (w.restarts, w.respoken) == (2, 1)
    finally:
        w.close()


@needs_espeak
def test_engine_speaks_a_progress_cue_again_only_while_current(tmp_path):
    """A progress cue has no earcon: lost to a restart it was silence. Now the
    replacement speaks it -- unless it went stale while the old worker hung."""
    def walk(max_age_s: float, out: Path):
        settings = AudioSettings(max_age_s=max_age_s, tts_timeout_s=2.0, tts_backend="espeak-ng")
        worker = SpeechWorker(settings.tts_settings())
        assert worker.start(), worker.backend_info
        assert worker.fail_next_render("stall", 60.0)
        sink = WavTimelineSink.in_dir(out)
        engine = AudioEngine(sink, settings, tts=worker).start()
        engine.say(Cue(CueKind.PROGRESS, "About halfway.", Priority.NORMAL))
        return engine.close(), worker

    timeline, worker = walk(30.0, tmp_path / "current")
    assert [(e.status, e.speech) for e in timeline] == [("played", "espeak-ng")]
    assert timeline[0].duration_s > 0.3 and worker.respoken == 1
    timeline, worker = walk(1.0, tmp_path / "stale")  # older than 1 s once the worker is back
    assert [(e.status, e.reason) for e in timeline] == [("dropped", "nothing to play")]
    assert worker.respoken == 0 and worker.restarts == 1
