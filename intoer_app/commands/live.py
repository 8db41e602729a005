"""The live shell shared by `record` and `navigate`: GNSS, buttons, sessions, threads.

Replays (image folders, videos) run synchronously through ``nav/walk.py`` by default;
live cameras, ``--realtime``, ``--session-out`` and ``--buttons`` go through the threaded
``RealtimeLoop``. Both drive the same ``NavigationCore``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

from intoer_app.capture.camera import is_live
from intoer_app.commands.common import setting_help
from intoer_app.config import build
from intoer_app.gnss.reader import GnssCamera, GnssReader, GnssSettings
from intoer_app.inputs.sources import ButtonSettings, open_buttons
from intoer_app.nav.realtime import RealtimeLoop, RealtimeSettings

if TYPE_CHECKING:
    from intoer_app.speak.alarm import FailureSpeaker

log = logging.getLogger(__name__)

def add_live_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("live device")
    g.add_argument("--realtime", action="store_true",
                   help="run the threaded real-time loop even on a replay (default for live cameras)")
    g.add_argument("--max-fps", default=None, metavar="FPS", help=setting_help("realtime", "max_fps"))
    g.add_argument("--gnss", default=None, metavar="PORT", help="NMEA GNSS receiver, e.g. /dev/ttyACM0")
    g.add_argument("--buttons", default=None, metavar="SPEC",
                   help="keyboard | gpio:PIN | serial:PORT[@BAUD] | none")
    g.add_argument("--session-out", type=Path, default=None,
                   help="save everything seen (frames, GNSS, presses, cues) to this session folder")


def wants_realtime(args: argparse.Namespace, camera) -> bool:
    return bool(is_live(camera) or args.realtime or args.session_out or args.buttons
                or args.gnss)


@contextlib.contextmanager
def failures_said_aloud(args: argparse.Namespace, *, activity: str, mode: str,
                        wav_dir: Path | None = None) -> Iterator["FailureSpeaker"]:
    """Any error that ends the command is said aloud (earcon + what to do) before it
    propagates to the one-line error and the exit status; a requested stop (Ctrl-C) is
    not. Inside, ``speaker.announce(exc, say=...)`` says it through an engine that is
    already open (the walk's own); it is then not said twice."""
    from intoer_app.speak.alarm import FailureSpeaker

    speaker = FailureSpeaker(activity=activity, mode=mode, wav_dir=wav_dir,
                             settings=_audio_settings_or_default(args))
    try:
        yield speaker
    except Exception as exc:
        try:
            speaker.announce(exc)
        except Exception:  # noqa: BLE001 - the original error is what the user must see
            log.exception("could not say the failure aloud")
        raise


def _audio_settings_or_default(args: argparse.Namespace):
    """The [audio] settings if the settings file can be read, else the defaults: a
    broken settings file must not also silence the sentence that reports it."""
    from intoer_app.commands.audio import audio_settings
    from intoer_app.commands.common import settings_table
    from intoer_app.errors import IntoerError
    from intoer_app.speak.settings import AudioSettings

    try:
        return audio_settings(settings_table(args),
                              str(getattr(args, "config", None) or "settings"))
    except IntoerError:
        return AudioSettings()


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopOnSignal:
    """SIGINT, SIGTERM and SIGHUP (Ctrl-C, ``systemctl stop``, an SSH drop) all end a
    recording the same way: the frame being read is kept, then the frames end and the
    route is finished as at the end of the source. A second Ctrl-C raises
    KeyboardInterrupt (the recorder still keeps what was stored); repeated SIGTERM/SIGHUP
    are ignored while the route is finished (systemd's SIGKILL after TimeoutStopSec
    remains, and the next start finishes what it left)."""

    def __init__(self, camera=None) -> None:
        self.camera = camera
        self.received: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> "StopOnSignal":
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    def _handle(self, signum, _frame) -> None:
        if self.received is not None:
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            log.warning("signal %s ignored: the recording is being finished",
                        signal.Signals(signum).name)
            return
        self.received = signum
        log.info("%s: finishing the recording", signal.Signals(signum).name)
        stop = getattr(self.camera, "stop", None)
        if stop is not None:  # a live camera waiting to reconnect returns at once
            stop()

    def frames(self, frames):
        """``frames`` until a stop signal arrives (the frame read when it came is kept)."""
        try:
            for frame in frames:
                yield frame
                if self.received is not None:
                    return
        finally:
            close = getattr(frames, "close", None)
            if close is not None:
                close()  # closes the camera now, not at garbage collection


def open_gnss(port: str | None, table: dict, source: str) -> GnssReader | None:
    """A started GNSS reader for ``--gnss`` or ``[gnss] port``, or None when there is none."""
    gs = build(GnssSettings, "gnss", table, {"port": port}, source=source)
    return GnssReader(gs.port, gs.baudrate, max_age_s=gs.max_age_s).start() if gs.port else None


def open_button_source(spec: str | None, table: dict, source: str):
    """(started button source or None when ``none``, the ``[buttons]`` settings)."""
    bs = build(ButtonSettings, "buttons", table, {"source": spec}, source=source)
    if bs.source == "none":
        return None, bs
    return open_buttons(bs.source, long_s=bs.long_s, double_s=bs.double_s).start(), bs


def run_live(args: argparse.Namespace, table: dict, camera, pipe, say, *, kind: str,
             route_file: Path | None, settings: dict, on_step=None) -> dict:
    """Run the real-time loop with whatever live inputs were asked for; returns stats."""
    from intoer_app.capture.session import SessionWriter

    src = str(getattr(args, "config", None) or "settings")
    rt = build(RealtimeSettings, "realtime", table, source=src)  # --max-fps: in table (settings_table)
    reader = open_gnss(args.gnss, table, src)
    if reader is not None:
        camera = GnssCamera(camera, reader)
    buttons, _ = open_button_source(args.buttons, table, src)
    session = None
    if args.session_out:
        session = SessionWriter(args.session_out, kind=kind, camera=camera.name,
                                route_file=str(route_file) if route_file else "",
                                model_sha256=pipe.embedder.manifest_sha256, settings=settings)
    loop = RealtimeLoop(camera, pipe.core, say=say, buttons=buttons, session=session,
                        max_fps=rt.max_fps, stats_every_s=rt.stats_every_s, on_step=on_step)
    # SIGTERM (systemctl stop) and SIGHUP (an SSH drop) end the walk as cleanly as
    # Ctrl-C: the session is closed with its summary.
    previous = {sig: signal.signal(sig, lambda *_: loop.stop())
                for sig in (signal.SIGTERM, signal.SIGHUP)}
    stats = None
    try:
        stats = loop.run()
        return stats.summary()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if session is not None:
            session.close(stats.summary() if stats is not None else None)
        if buttons is not None:
            buttons.close()
        if reader is not None:
            reader.close()
