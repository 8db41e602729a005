"""Button input: pure press-pattern decoding from timed edges, landmark labelling, and
the keyboard source over a real pipe."""

from __future__ import annotations

import io
import os
import time

import pytest

from intoer_app.errors import ConfigError
from intoer_app.inputs import (ButtonEvent, GpioButton, KeyboardButtons, LandmarkMarker,
                               PressDecoder, decode_presses, nav_action, open_buttons)
from intoer_app.inputs.sources import NullButtons, SerialButton


def kinds(events):
    return [(round(e.time, 3), e.kind) for e in events]


def test_short_long_double_from_timed_edges():
    edges = [(0.0, "down"), (0.1, "up"),                 # short
             (2.0, "down"), (3.0, "up"),                 # long (1.0 s >= 0.8)
             (5.0, "down"), (5.1, "up"), (5.3, "down"), (5.4, "up"),  # double
             (8.0, "down"), (8.1, "up"), (8.6, "down"), (8.7, "up")]  # two shorts (0.5 s apart)
    assert kinds(decode_presses(edges)) == [(0.0 + 0.1, "short"), (2.8, "long"), (5.4, "double"),
                                            (8.1, "short"), (8.7, "short")]


def test_long_press_fires_while_still_held_and_not_again_on_release():
    d = PressDecoder(long_s=0.8, double_s=0.35)
    assert d.edge("down", 1.0) == []
    assert d.tick(1.5) == []
    assert kinds(d.tick(1.9)) == [(1.8, "long")]
    assert d.edge("up", 3.0) == [] and d.tick(9.0) == []


def test_short_waits_for_double_window():
    d = PressDecoder(long_s=0.8, double_s=0.35)
    d.edge("down", 0.0)
    d.edge("up", 0.1)
    assert d.tick(0.3) == []          # a second press could still come
    assert kinds(d.tick(0.46)) == [(0.1, "short")]


def test_bounce_extra_down_is_ignored_and_navigation_mapping():
    out = decode_presses([(0.0, "down"), (0.01, "down"), (0.1, "up")])
    assert [e.kind for e in out] == ["short"]
    assert nav_action(ButtonEvent(0, "short")) == "repeat"
    assert nav_action(ButtonEvent(0, "long")) == "where_am_i"
    assert nav_action(ButtonEvent(0, "double")) == "where_am_i"


def test_landmark_marker_numbers_and_preset_labels():
    m = LandmarkMarker(labels=("door", "crossing", "stairs"), window_s=3.0)
    out = m.on_gesture(ButtonEvent(10.0, "short"))
    assert [(o.kind, o.label) for o in out] == [("say", "landmark 1")]
    assert m.tick(12.9) == []
    out = m.tick(13.0)  # no more presses: committed with its number, at the press time
    assert [(o.kind, o.time, o.label) for o in out] == [("landmark", 10.0, "landmark 1")]

    m.on_gesture(ButtonEvent(20.0, "short"))
    says = [o.label for o in m.on_gesture(ButtonEvent(21.0, "short"))]
    says += [o.label for o in m.on_gesture(ButtonEvent(22.0, "short"))]
    assert says == ["door", "crossing"]
    out = m.on_gesture(ButtonEvent(23.0, "long"))  # long press confirms now
    assert [(o.kind, o.time, o.label) for o in out] == [("landmark", 20.0, "crossing")]
    m.on_gesture(ButtonEvent(30.0, "short"))
    for t in (31, 32, 33, 34):  # wraps around the list
        m.on_gesture(ButtonEvent(float(t), "short"))
    assert m.flush()[0].label == "door" and m.count == 3


def test_keyboard_source_over_a_real_pipe():
    r, w = os.pipe()
    with os.fdopen(r, "r") as rf, os.fdopen(w, "w") as wf:
        kb = KeyboardButtons(stream=rf).start()
        wf.write("\n")
        wf.write("l\n")
        wf.write("what\n")  # unknown key: help line, no event
        wf.write("d\n")
        wf.flush()
        got = []
        end = time.monotonic() + 3
        while len(got) < 3 and time.monotonic() < end:
            got += kb.poll()
            time.sleep(0.02)
        kb.close()
    assert [e.kind for e in got] == ["short", "long", "double"]
    assert got[0].time <= got[1].time <= got[2].time


def test_keyboard_eof_just_stops():
    kb = KeyboardButtons(stream=io.StringIO("")).start()
    kb._thread.join(timeout=1)
    assert not kb._thread.is_alive() and kb.poll() == []


def test_gpio_button_edges_via_gpiozero_interface():
    class FakeButton:  # gpiozero.Button's callback interface (no GPIO on the test machine)
        def __init__(self, pin, pull_up, bounce_time):
            self.pin, self.closed = pin, False

        def close(self):
            self.closed = True

    fake = type("gz", (), {"Button": FakeButton})
    b = GpioButton(17, gpio_module=fake, long_s=0.8, double_s=0.35).start()
    b._button.when_pressed()
    time.sleep(0.01)
    b._button.when_released()
    assert b.poll(now=time.monotonic() + 1.0)[0].kind == "short"
    b.close()


def test_open_buttons_specs():
    assert isinstance(open_buttons(None), NullButtons)
    assert isinstance(open_buttons("keyboard"), KeyboardButtons)
    assert isinstance(open_buttons("gpio:17"), GpioButton)
    sb = open_buttons("serial:/dev/ttyUSB9@115200")
    assert isinstance(sb, SerialButton) and sb.baudrate == 115200
    with pytest.raises(ConfigError, match="BCM pin"):
        open_buttons("gpio:x")
    with pytest.raises(ConfigError, match="unknown button source"):
        open_buttons("joystick")


def test_recording_buttons_put_landmark_on_the_pressed_frame():
    from intoer_app.capture.frame import Frame
    from intoer_app.inputs.buttons import ButtonEvent
    from intoer_app.inputs.recording import RecordingButtons
    from intoer_app.inputs.sources import ButtonSource

    src = ButtonSource()
    said = []
    rec = RecordingButtons(src, LandmarkMarker(("door", "crossing"), window_s=2.0), say=said.append)
    presses = {10: "short", 12: "short"}  # frame 10: mark; frame 12: choose "door"
    for seq in range(40):
        t = seq * 0.1
        if seq in presses:
            src._queue.put(ButtonEvent(t, presses[seq]))
        rec.on_frame(Frame(seq, t, None), now=t)
    lms = rec.finish()
    assert [(lm.frame_index, lm.kind, lm.label) for lm in lms] == [(10, "door", "door")]
    assert [c.text for c in said] == ["landmark 1", "door", "door saved"]
