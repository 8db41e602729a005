"""Where a command's cues go: the sound device, a WAV + timeline, or nowhere.

Every cue is also printed as one line to stdout once the audio engine has decided what
became of it (played, cut, or dropped and why), so a sighted helper or a log sees what
the user heard, not what the policy merely issued.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Iterator

from intoer_app.config import build
from intoer_app.speak.cue import Cue
from intoer_app.speak.settings import AudioSettings


def add_audio_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--audio", choices=["device", "wav", "none"], default=None,
                   help="device = speak through the sound device (default; falls back to a WAV "
                        "if there is none), wav = write --wav-out/cues.wav + timeline.csv, none = text only")
    p.add_argument("--wav-out", type=Path, default=None,
                   help="folder for cues.wav and timeline.csv (implies --audio wav)")
    p.add_argument("--quiet-stdout", action="store_true", help="do not print cues to stdout")


class _Printer:
    def __init__(self, engine, echo: bool) -> None:
        self.engine = engine
        self.echo = echo
        if engine is not None and echo:
            engine.on_entry = _print_entry

    @property
    def timeline(self) -> list:
        """What happened to every cue (complete once the engine is closed)."""
        return list(self.engine.timeline) if self.engine is not None else []

    def say(self, cue: Cue) -> None:
        if self.echo and self.engine is None:
            print(f"[{cue.time:8.2f}s] {cue.kind.value:16s} {cue.text}", file=sys.stdout, flush=True)
        if self.engine is not None:
            self.engine.say(cue)


def _print_entry(e) -> None:
    status = e.status if e.status == "played" else f"{e.status} ({e.reason})"
    print(f"[{e.time_s:8.2f}s] {e.cue:16s} {status:9s} {e.text}", file=sys.stdout, flush=True)


def audio_mode(args: argparse.Namespace) -> str:
    """device | wav | none, from ``--audio`` / ``--wav-out``."""
    return args.audio or ("wav" if args.wav_out else "device")


def audio_settings(table: dict, source: str = "settings") -> AudioSettings:
    return build(AudioSettings, "audio", table, source=source)


@contextlib.contextmanager
def open_audio(args: argparse.Namespace, table: dict) -> Iterator[_Printer]:
    """Audio output chosen by ``--audio`` / ``--wav-out``; closes (drains) on exit."""
    from intoer_app.speak.engine import open_engine, wav_engine

    settings = audio_settings(table, str(getattr(args, "config", None) or "settings"))
    mode = audio_mode(args)
    engine = None
    if mode == "wav":
        # Replays run faster than real time: place cues at their stream time.
        engine = wav_engine(args.wav_out or Path("out"), settings)
    elif mode == "device":
        engine = open_engine(settings, fallback_dir=args.wav_out or Path("out"))
    printer = _Printer(engine, not getattr(args, "quiet_stdout", False))
    try:
        yield printer
    finally:
        if engine is not None:
            engine.close()


@contextlib.contextmanager
def wav_audio(out: Path, table: dict) -> Iterator[_Printer]:
    """cues.wav + timeline.csv in ``out`` on a virtual clock (demo, replays)."""
    from intoer_app.speak.engine import wav_engine

    engine = wav_engine(out, audio_settings(table))
    try:
        yield _Printer(engine, echo=False)
    finally:
        engine.close()
