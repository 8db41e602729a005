"""The live shell shared by `record` and `navigate`: GNSS, buttons, sessions, threads.

Replays (image folders, videos) run synchronously through ``nav/walk.py`` by default;
live cameras, ``--realtime``, ``--session-out`` and ``--buttons`` go through the threaded
``RealtimeLoop``. Both drive the same ``NavigationCore``.
"""

from __future__ import annotations

import argparse
import logging
import signal
from pathlib import Path

from intoer_app.commands.common import setting_help
from intoer_app.config import build
from intoer_app.gnss.reader import GnssCamera, GnssReader, GnssSettings
from intoer_app.inputs.sources import ButtonSettings, open_buttons
from intoer_app.nav.realtime import RealtimeLoop, RealtimeSettings

log = logging.getLogger(__name__)

LIVE_KINDS = ("webcam", "oak", "realsense")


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
    live = camera.name.split(":", 1)[0] in LIVE_KINDS
    return bool(live or args.realtime or args.session_out or args.buttons or args.gnss)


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
             route_file: Path | None, settings: dict) -> dict:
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
                        max_fps=rt.max_fps, stats_every_s=rt.stats_every_s)
    previous = signal.signal(signal.SIGTERM, lambda *_: loop.stop())
    stats = None
    try:
        stats = loop.run()
        return stats.summary()
    finally:
        signal.signal(signal.SIGTERM, previous)
        if session is not None:
            session.close(stats.summary() if stats is not None else None)
        if buttons is not None:
            buttons.close()
        if reader is not None:
            reader.close()
