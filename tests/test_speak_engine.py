"""The audio arbiter with real speech (pyttsx3 / espeak-ng) into a WAV + timeline."""

from __future__ import annotations

import logging
import shutil
import time

import numpy as np
import pytest

from intoer_app.speak.cue import Cue, CueKind, Priority
from intoer_app.speak.earcons import make_earcon
from intoer_app.speak.engine import AudioEngine, AudioSettings
from intoer_app.speak.sinks import DeviceSink, WavTimelineSink, read_timeline
from intoer_app.speak.tts import SpeechWorker, TtsSettings
from intoer_app.speak.wavio import read_wav

pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng")
SR = 22050
LONG = ("Navigation started. Route to the bakery, about three hundred metres, "
        "with four landmarks on the way.")


def rms_frames(x: np.ndarray, frame: int = 441) -> np.ndarray:
    n = len(x) // frame * frame
    return np.sqrt((x[:n].astype(np.float64).reshape(-1, frame) ** 2).mean(axis=1))


def test_virtual_clock_preempt_order_and_staleness(tmp_path):
    sink = WavTimelineSink.in_dir(tmp_path)
    engine = AudioEngine(sink, AudioSettings(), TtsSettings(), virtual_clock=True).start()
    cues = [
        Cue(CueKind.STARTED, LONG, Priority.HIGH, time=0.0),
        Cue(CueKind.OFF_ROUTE, "Off route.", Priority.URGENT, earcon="off_route", time=1.0),
        Cue(CueKind.PROGRESS, "A quarter of the way.", Priority.LOW, time=1.1),
        Cue(CueKind.WHERE_AM_I, "Off route. Last known position after the main door, "
            "forty metres from the start, two landmarks still to go.", Priority.HIGH, time=1.2),
        Cue(CueKind.LANDMARK_AHEAD, "Main door ahead.", Priority.NORMAL, earcon="landmark",
            time=1.3),
        Cue(CueKind.LANDMARK_AHEAD, "Crossing ahead.", Priority.NORMAL, earcon="landmark",
            time=1.4),
        Cue(CueKind.ARRIVED, "Arrived.", Priority.HIGH, earcon="arrived", time=30.0),
    ]
    t_say = time.monotonic()
    for c in cues:
        engine.say(c)
    assert time.monotonic() - t_say < 0.5, "say() must not block"
    timeline = engine.close()

    rows = read_timeline(tmp_path / "timeline.csv")
    # timeline.csv is in time order (the engine logs in decision order)
    assert [(r["cue"], r["status"]) for r in rows] == [
        (e.cue, e.status) for e in sorted(timeline, key=lambda e: e.time_s)]
    assert [float(r["time_s"]) for r in rows] == sorted(float(r["time_s"]) for r in rows)
    by_text = {e.text: e for e in timeline}
    # The urgent cue cuts the long one exactly where it arrived.
    first = by_text[LONG]
    assert first.status == "preempted" and first.reason == "by off_route"
    assert first.time_s == 0.0 and first.duration_s == pytest.approx(1.0)
    off = by_text["Off route."]
    assert off.status == "played" and off.time_s == pytest.approx(1.0)
    # A newer cue of the same kind supersedes a waiting one.
    assert by_text["Main door ahead."].status == "dropped"
    assert by_text["Main door ahead."].reason == "superseded"
    # Highest priority waits least: where-am-I (HIGH) before the crossing (NORMAL).
    wai, crossing = by_text[timeline[3].text], by_text["Crossing ahead."]
    assert wai.cue == "where_am_i" and wai.status == "played"
    assert wai.time_s == pytest.approx(off.time_s + off.duration_s + 0.25, abs=1e-3)
    # Whatever waited longer than max_age was dropped, the rest played in time.
    for e in timeline:
        if e.status == "dropped" and e.reason == "stale":
            assert e.time_s - e.issued_s > 4.0
        if e.status == "played":
            assert e.time_s - e.issued_s <= 4.0 + 1e-6
    progress = by_text["A quarter of the way."]
    assert progress.status == "dropped" and progress.reason == "stale"
    assert crossing.status in ("played", "dropped")
    assert by_text["Arrived."].status == "played" and by_text["Arrived."].time_s == 30.0

    # The WAV matches the timeline: same length, sounds where it says, silence between.
    audio, sr = read_wav(tmp_path / "cues.wav")
    assert sr == SR
    heard = [e for e in timeline if e.status in ("played", "preempted")]
    assert len(audio) == pytest.approx(max(e.time_s + e.duration_s for e in heard) * SR, abs=2)
    starts = sorted(heard, key=lambda e: e.time_s)
    for a, b in zip(starts, starts[1:]):
        assert a.time_s + a.duration_s <= b.time_s + 1e-6, "cues must never overlap"
    loud = rms_frames(audio) > 200  # 20 ms frames
    for e in heard:
        i0, i1 = int(e.time_s * 50) + 1, int((e.time_s + e.duration_s) * 50) - 1
        assert loud[i0:i1].mean() > 0.3, f"{e.text!r} should be audible in its interval"
    sounding = np.zeros(len(loud), bool)
    for e in heard:
        sounding[int(e.time_s * 50):int((e.time_s + e.duration_s) * 50) + 1] = True
    assert not (loud & ~sounding).any(), "nothing may sound outside the timeline's intervals"
    # The earcon of the urgent cue starts exactly at 1.0 s, sample for sample.
    ear = make_earcon("off_route")
    assert np.array_equal(audio[SR:SR + len(ear)], ear)


def test_earcons_still_play_when_speech_fails(tmp_path):
    broken = SpeechWorker(TtsSettings(backend="espeak-ng", espeak_path="/nonexistent/espeak-ng"))
    sink = WavTimelineSink.in_dir(tmp_path)
    engine = AudioEngine(sink, tts=broken, virtual_clock=True).start()
    engine.say(Cue(CueKind.OFF_ROUTE, "Off route.", Priority.URGENT, earcon="off_route", time=0.5))
    engine.say(Cue(CueKind.INFO, "No earcon, no speech.", Priority.NORMAL, time=5.0))
    timeline = engine.close()
    assert [(e.cue, e.status, e.speech) for e in timeline] == [
        ("off_route", "played", "failed"), ("info", "dropped", "failed")]
    audio, _ = read_wav(tmp_path / "cues.wav")
    ear = make_earcon("off_route")
    assert len(audio) == len(ear)  # the WAV starts at its first sound (t = 0.5 s)
    assert np.array_equal(audio, ear)


def test_realtime_urgent_cuts_long_cue(tmp_path):
    sink = WavTimelineSink.in_dir(tmp_path)
    engine = AudioEngine(sink, tts=TtsSettings()).start()
    engine.say(Cue(CueKind.STARTED, LONG, Priority.NORMAL))
    time.sleep(1.5)
    t0 = time.monotonic()
    engine.say(Cue(CueKind.OFF_ROUTE, "Off route.", Priority.URGENT, earcon="off_route"))
    assert time.monotonic() - t0 < 0.2
    timeline = engine.close()
    assert [(e.cue, e.status) for e in timeline] == [("started", "preempted"),
                                                     ("off_route", "played")]
    long, off = timeline
    assert long.duration_s < 4.0  # the long sentence is about 6 s: it was cut
    assert off.time_s == pytest.approx(long.time_s + long.duration_s, abs=0.3)
    audio, _ = read_wav(tmp_path / "cues.wav")
    # The engine runs on the monotonic clock (hours since boot): the WAV starts at
    # the first sound, not at zero.
    assert len(audio) / SR == pytest.approx(off.time_s + off.duration_s - long.time_s, abs=0.05)


def test_device_sink_falls_back_to_wav_and_warns_once(tmp_path, caplog):
    caplog.set_level(logging.WARNING)
    sink = DeviceSink(fallback_dir=tmp_path / "fallback", aplay="/bin/false")
    assert sink.fallback is not None
    engine = AudioEngine(sink, tts=None, virtual_clock=True).start()
    for i, kind in enumerate([CueKind.OFF_ROUTE, CueKind.BACK_ON_ROUTE, CueKind.ARRIVED]):
        engine.say(Cue(kind, "", Priority.HIGH, earcon={"off_route": "off_route",
                   "back_on_route": "back_on_route", "arrived": "arrived"}[kind.value],
                   time=float(i)))
    engine.close()
    warnings = [r for r in caplog.records if "no audio device" in r.getMessage()]
    assert len(warnings) == 1 and "writing cues to" in warnings[0].getMessage()
    audio, _ = read_wav(tmp_path / "fallback" / "cues.wav")
    assert len(audio) == 2 * SR + len(make_earcon("arrived"))
    assert len(read_timeline(tmp_path / "fallback" / "timeline.csv")) == 3


@pytest.mark.skipif(shutil.which("aplay") is not None, reason="this machine has aplay")
def test_missing_aplay_is_reported(tmp_path, caplog):
    caplog.set_level(logging.WARNING)
    sink = DeviceSink(fallback_dir=tmp_path)
    assert sink.fallback is not None
    assert "aplay not found" in caplog.text
    sink.close()


def test_policy_detour_rendered_end_to_end(tmp_path):
    """A scripted detour through the real policy and the real engine: the urgent
    off-route cue is heard at the frame it was issued, and nothing talks over it."""
    from intoer_app.match.result import MatchResult
    from intoer_app.nav.policy import CuePolicy, RouteFacts
    from intoer_app.route.model import Landmark
    from intoer_app.speak.engine import render_to_wav

    dt, n = 0.45, 100
    facts = RouteFacts("to the bakery", n, (Landmark(30, "door", "main door"),),
                       tuple(i * dt for i in range(n)), frame_spacing_m=1.0)
    policy = CuePolicy(facts)
    stream = [MatchResult(q, q, 0.9, timestamp=q * dt) for q in range(41)]
    stream += [MatchResult(q, None, 0.1, timestamp=q * dt) for q in range(41, 56)]
    stream += [MatchResult(q, q - 11, 0.9, timestamp=q * dt) for q in range(56, n + 11)]
    cues = policy.start(0.0) + [c for m in stream for c in policy.update(m)]
    timeline = render_to_wav(cues, tmp_path, tts=TtsSettings())
    assert len(timeline) == len(cues)
    off = next(e for e in timeline if e.cue == "off_route")
    off_cue = next(c for c in cues if c.kind is CueKind.OFF_ROUTE)
    assert off.status == "played" and off.time_s == pytest.approx(off_cue.time)
    arrived = [e for e in timeline if e.cue == "arrived"]
    assert len(arrived) == 1 and arrived[0].status == "played"
    heard = sorted((e for e in timeline if e.status in ("played", "preempted")),
                   key=lambda e: e.time_s)
    for a, b in zip(heard, heard[1:]):
        assert a.time_s + a.duration_s <= b.time_s + 1e-6
    audio, _ = read_wav(tmp_path / "cues.wav")
    assert len(audio) / SR == pytest.approx(heard[-1].time_s + heard[-1].duration_s, abs=1e-3)


def test_ahead_that_cannot_be_heard_out_before_its_deadline_is_dropped(tmp_path):
    """Speech budgeted by time (issue 12.3): "ahead" starts only if its real spoken length
    fits before its deadline; "reached" supersedes an "ahead" still waiting."""
    engine = AudioEngine(WavTimelineSink.in_dir(tmp_path), tts=TtsSettings(),
                         virtual_clock=True).start()
    engine.say(Cue(CueKind.STARTED, LONG, Priority.HIGH, time=0.0))  # about 6 s
    # waits behind the long sentence (not stale yet when it ends, ~6 s), and cannot be
    # heard out by 6.5 s
    engine.say(Cue(CueKind.LANDMARK_AHEAD, "Main door in about 10 metres.", earcon="landmark",
                   time=4.0, deadline=6.5))
    # behind another long sentence, "ahead" waits, and "reached" supersedes it
    engine.say(Cue(CueKind.WHERE_AM_I, LONG, Priority.HIGH, time=10.0))
    engine.say(Cue(CueKind.LANDMARK_AHEAD, "Crossing ahead.", earcon="landmark",
                   time=12.0, deadline=40.0))
    engine.say(Cue(CueKind.LANDMARK_REACHED, "Reached main door.", Priority.HIGH,
                   earcon="landmark_reached", time=14.0))
    # plenty of time: played in full before its deadline
    engine.say(Cue(CueKind.LANDMARK_AHEAD, "Bus stop in about 20 metres.", earcon="landmark",
                   time=30.0, deadline=37.0))
    by_text = {e.text: e for e in engine.close()}
    assert (by_text["Main door in about 10 metres."].status,
            by_text["Main door in about 10 metres."].reason) == ("dropped", "too late")
    assert (by_text["Crossing ahead."].status, by_text["Crossing ahead."].reason) == (
        "dropped", "superseded")
    bus = by_text["Bus stop in about 20 metres."]
    assert bus.status == "played" and bus.time_s + bus.duration_s <= 37.0
    assert by_text["Reached main door."].status == "played"
