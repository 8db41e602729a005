"""Saying a failure aloud before the process exits: earcon + one sentence naming what to do.

The wearer cannot read the log, so a navigation that cannot start (or that ends on an
error) must be heard. Under systemd the unit restarts a failed start every 10 s, and the
same sentence every 10 s forever would drown everything else, so a repeated failure
backs off: said at once, then again only after growing intervals (30 s, 60 s, 120 s ...
up to 10 min) while the same failure keeps recurring. The state that carries across
restarts is one small JSON file in the state folder. Sentences and the back-off are pure
functions; ``FailureSpeaker`` is the shell that reads the clock, the file and the sound
device (through the normal engine and sink, falling back to a WAV like any walk).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from intoer_app.errors import CaptureError, ConfigError, ModelError, RouteFileError
from intoer_app.speak.cue import Cue, CueKind, Priority
from intoer_app.speak.settings import AudioSettings

log = logging.getLogger(__name__)

STATE_FILE = "startup_alarm.json"


# ---------------------------------------------------------------------- what is said
def failure_sentence(exc: BaseException, activity: str = "Navigation") -> tuple[str, str]:
    """(sentence, earcon) for a fatal error: what happened and what to do, in one line.
    ``activity`` names what did not start (Navigation, Recording)."""
    msg = str(exc).lower()
    cannot = f"{activity} cannot start:"
    if isinstance(exc, CaptureError):
        if "usable frames" in msg:
            return (f"{activity} stopped: too few usable camera images. Nothing was kept.",
                    "camera_lost")
        return exc.spoken, "camera_lost"  # "Check the cable", or software missing
    if isinstance(exc, RouteFileError):
        if "cannot write" in msg:
            return (f"{activity} stopped: the route cannot be written, the storage may be "
                    "full. What was recorded is kept.", "off_route")
        if "choose another name" in msg:
            return (f"{cannot} a route of that name exists. Choose another name.",
                    "off_route")
        if "another model" in msg:
            return (f"{cannot} the route is from another model. Record it again.",
                    "off_route")
        if "not found" in msg:
            return (f"{cannot} no route file. Record a route first.", "off_route")
        if "not finished" in msg or "frames" in msg:
            return (f"{cannot} the route recording is incomplete. Record it again.",
                    "off_route")
        return f"{cannot} the route file is damaged. Record it again.", "off_route"
    if isinstance(exc, ConfigError):
        if "gpiozero" in msg:
            return (f"{cannot} button driver missing. Ask a helper to install gpiozero.",
                    "off_route")
        return (f"{cannot} settings error. Ask a helper to run intoer config check.",
                "off_route")
    if isinstance(exc, ModelError):
        return (f"{cannot} model files missing or damaged. Ask a helper to reinstall.",
                "off_route")
    return (f"{activity} stopped by an internal error. Ask a helper to read the log.",
            "off_route")


def failure_cue(exc: BaseException, activity: str = "Navigation") -> Cue:
    text, earcon = failure_sentence(exc, activity)
    kind = CueKind.CAMERA_LOST if isinstance(exc, CaptureError) else CueKind.INFO
    return Cue(kind, text, Priority.URGENT, earcon=earcon)


# ---------------------------------------------------------------------- back-off
@dataclass(frozen=True)
class Backoff:
    """First repeat after ``first_s``, each later one after twice the previous wait, at
    most ``max_s``; a failure not seen for ``episode_gap_s`` starts afresh (said at once)."""

    first_s: float = 30.0
    max_s: float = 600.0
    episode_gap_s: float = 120.0  # far longer than the unit's 10 s restart delay

    def wait_after(self, times_said: int) -> float:
        return min(self.first_s * 2 ** max(0, times_said - 1), self.max_s)


@dataclass(frozen=True)
class AlarmState:
    sentence: str
    said_at: float  # wall clock (time.time): it must survive a restart
    times_said: int
    seen_at: float


def decide(prev: AlarmState | None, sentence: str, now: float,
           policy: Backoff = Backoff()) -> tuple[bool, AlarmState]:
    """(say it now?, the state to keep)."""
    if prev is None or prev.sentence != sentence or now - prev.seen_at > policy.episode_gap_s \
            or now < prev.said_at:  # the clock went back (no RTC before NTP): start afresh
        return True, AlarmState(sentence, now, 1, now)
    if now - prev.said_at >= policy.wait_after(prev.times_said):
        return True, AlarmState(sentence, now, prev.times_said + 1, now)
    return False, AlarmState(sentence, prev.said_at, prev.times_said, now)


def state_dir() -> Path:
    """``$INTOER_STATE_DIR``, else systemd's ``$STATE_DIRECTORY`` (the unit's
    ``StateDirectory=intoer``), else ``$XDG_STATE_HOME/intoer`` (~/.local/state/intoer)."""
    if os.environ.get("INTOER_STATE_DIR"):
        return Path(os.environ["INTOER_STATE_DIR"])
    if os.environ.get("STATE_DIRECTORY"):
        return Path(os.environ["STATE_DIRECTORY"].split(":")[0])
    xdg = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(xdg) / "intoer"


def under_service_manager() -> bool:
    """True when systemd started this process (it sets ``INVOCATION_ID`` for every
    service start): only then does a failure repeat by itself, so only then back off. A
    person who runs the command again wants to hear the answer again."""
    return bool(os.environ.get("INVOCATION_ID"))


def load_state(path: Path) -> AlarmState | None:
    try:
        return AlarmState(**json.loads(Path(path).read_text(encoding="utf-8")))
    except (OSError, ValueError, TypeError):
        return None  # none yet, or unreadable: saying it once more is the safe side


def save_state(path: Path, state: AlarmState) -> None:
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(asdict(state)), encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        log.warning("cannot keep the start-up alarm state in %s (%s)", path, exc)


# ---------------------------------------------------------------------- the shell
def _tell(line: str) -> None:
    """One line on stderr for a log or a helper; gone with the terminal after an SSH
    drop, which must not replace the error being reported."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


class FailureSpeaker:
    """Says a fatal error once per command, honouring the back-off under systemd.

    ``mode``: device (the sound device, WAV in ``fallback_dir`` without one), wav (cues.wav
    + timeline.csv in ``wav_dir``) or none (the line on stderr only). ``settings``: the
    [audio] table when it could be read, else the defaults (a broken settings file must
    not silence its own error).
    """

    def __init__(self, *, activity: str = "Navigation", mode: str = "device",
                 settings: AudioSettings | None = None,
                 wav_dir: Path | None = None, fallback_dir: Path | None = None,
                 state_path: Path | None = None, backoff: bool | None = None,
                 policy: Backoff = Backoff(), clock: Callable[[], float] = time.time) -> None:
        self.activity = activity
        self.mode = mode
        self.settings = settings or AudioSettings()
        self.wav_dir = wav_dir
        self.fallback_dir = fallback_dir or state_dir() / "startup-failure"
        self.state_path = state_path or state_dir() / STATE_FILE
        self.backoff = under_service_manager() if backoff is None else backoff
        self.policy = policy
        self.clock = clock
        self._handled: list[BaseException] = []

    def handled(self, exc: BaseException) -> bool:
        return any(e is exc for e in self._handled)

    def announce(self, exc: BaseException, say: Callable[[Cue], None] | None = None) -> bool:
        """Say ``exc`` (through ``say`` when an engine is already open); True if said."""
        if self.handled(exc):
            return False
        self._handled.append(exc)
        cue = failure_cue(exc, self.activity)
        if self.mode == "none":
            return False
        if self.backoff:
            go, state = decide(load_state(self.state_path), cue.text, self.clock(), self.policy)
            save_state(self.state_path, state)
            if not go:
                wait = self.policy.wait_after(state.times_said) - (self.clock() - state.said_at)
                _tell(f"intoer: not said aloud again (said {state.times_said} time(s); "
                      f"next time after {wait:.0f} s more)")
                return False
        _tell(f"intoer: said aloud: {cue.text}")
        if say is not None:
            say(cue)
        else:
            self._speak(cue)
        return True

    def _speak(self, cue: Cue) -> None:
        from intoer_app.speak.engine import AudioEngine, wav_engine
        from intoer_app.speak.sinks import DeviceSink

        # A WAV is placed on a virtual clock (no waiting); the device plays in real time
        # and close() waits until the sentence has been heard.
        if self.mode == "wav":
            engine = wav_engine(self.wav_dir or Path("out"), self.settings)
        else:
            sink = DeviceSink(fallback_dir=self.fallback_dir, device=self.settings.device,
                              sample_rate=self.settings.sample_rate)
            engine = AudioEngine(sink, self.settings, virtual_clock=sink.fallback is not None).start()
        try:
            engine.say(cue)
        finally:
            engine.close(timeout_s=30.0)
