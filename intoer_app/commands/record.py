"""`intoer record`: walk the route once, store it as a route file."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import signal
from pathlib import Path

from intoer_app.capture.camera import frames, open_camera
from intoer_app.capture.replay import ImageFolderCamera
from intoer_app.commands.common import (add_camera_flags, add_config_flag, add_model_flag,
                                        camera_options, settings_table)
from intoer_app.capture.camera import is_live_spec
from intoer_app.commands.live import StopOnSignal, failures_said_aloud
from intoer_app.embed.embedder import Embedder
from intoer_app.route.landmarks import read_landmarks
from intoer_app.route.recorder import record_route
from intoer_app.route.recovery import clear_for_recording

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("record", help="record a route from a camera or recording",
                       description="Embed every frame of a walk and store the route as one SQLite file.")
    add_camera_flags(p)
    p.add_argument("--out", type=Path, required=True, help="route file to create, e.g. maps/home_to_shop.sqlite")
    p.add_argument("--landmarks", type=Path, default=None,
                   help="text file of 'frame_index,kind,label' lines (door, crossing, turn...)")
    p.add_argument("--name", default=None, help="spoken route name (default: file name)")
    p.add_argument("--frame-spacing-m", type=float, default=None,
                   help="metres walked per frame, if known (enables 'in about N metres')")
    p.add_argument("--buttons", default=None, metavar="SPEC",
                   help="mark landmarks with a button: keyboard | gpio:PIN | serial:PORT[@BAUD]")
    p.add_argument("--session-out", type=Path, default=None,
                   help="also save the raw walk (frames, GNSS, presses) as a session folder")
    p.add_argument("--gnss", default=None, metavar="PORT", help="NMEA GNSS receiver, e.g. /dev/ttyACM0")
    add_model_flag(p)
    add_config_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Someone recording with a live camera or a landmark button may not see a screen:
    # a failure is said through the sound device; a desktop replay only prints it.
    heard = is_live_spec(args.camera) or bool(args.buttons)
    with failures_said_aloud(args, activity="Recording", mode="device" if heard else "none"):
        return _record(args)


def _record(args: argparse.Namespace) -> int:
    table = settings_table(args)
    embedder = Embedder(args.model_dir)
    clear_for_recording(args.out, embedder)  # what a recording killed early left there
    camera = open_camera(args.camera, **camera_options(args, table))
    # a folder's frame count is known up front: an index past it is refused before recording
    n_frames = len(camera) if isinstance(camera, ImageFolderCamera) else None
    landmarks = read_landmarks(args.landmarks, n_frames) if args.landmarks else []
    with contextlib.ExitStack() as stack:
        source, on_frame, marked = _live_inputs(args, table, camera, embedder, stack)
        stop = stack.enter_context(StopOnSignal(source))
        summary = record_route(_then(stop.frames(frames(source)), marked), embedder, args.out,
                               camera=camera.name, landmarks=_chain(landmarks, marked),
                               name=args.name, on_frame=on_frame,
                               extra_meta={"frame_spacing_m": args.frame_spacing_m}
                               if args.frame_spacing_m else None)
    if stop.received is not None:
        log.info("recording ended by %s after %d frames; route finished",
                 signal.Signals(stop.received).name, summary["frames"])
    _print_summary(summary)
    return 0


def _print_summary(summary: dict) -> None:
    """The summary line; after an SSH drop (SIGHUP) there is no terminal left to print
    to, and the route is already safe, so that is not an error."""
    try:
        print(json.dumps(summary), flush=True)
    except OSError:
        pass


def _live_inputs(args, table, camera, embedder, stack: contextlib.ExitStack):
    """GNSS, landmark button and session writer, each only when asked for."""
    from intoer_app.commands.live import open_button_source, open_gnss
    src = str(args.config or "settings")
    source, hooks, marked = camera, [], None
    reader = open_gnss(args.gnss, table, src) if args.gnss else None
    if reader is not None:
        from intoer_app.gnss.reader import GnssCamera
        stack.callback(reader.close)
        source = GnssCamera(camera, reader)
    session = None
    if args.session_out:
        from intoer_app.capture.session import SessionWriter
        session = SessionWriter(args.session_out, kind="record", camera=camera.name,
                                route_file=str(args.out), model_sha256=embedder.manifest_sha256,
                                settings={})
        stack.callback(session.close)
        hooks.append(lambda frame, idx: session.write_frame(frame))
    buttons, bs = open_button_source(args.buttons, table, src) if args.buttons else (None, None)
    if buttons is not None:
        from intoer_app.commands.audio import audio_settings
        from intoer_app.inputs.buttons import LandmarkMarker
        from intoer_app.inputs.recording import RecordingButtons
        from intoer_app.speak.engine import open_engine
        stack.callback(buttons.close)
        engine = open_engine(audio_settings(table, src), fallback_dir=args.out.parent)
        stack.callback(engine.close)
        marked = RecordingButtons(buttons, LandmarkMarker(bs.labels, bs.label_window_s),
                                  say=engine.say, session=session)
        hooks.append(marked.on_frame)

    def on_frame(frame, idx):
        for hook in hooks:
            hook(frame, idx)
        return ()
    return source, (on_frame if hooks else None), marked


def _then(it, marked):
    """Yield the frames, then close the pending landmark label when they end (or Ctrl-C)."""
    try:
        yield from it
    finally:
        if marked is not None:
            marked.finish()


def _chain(landmarks, marked):
    yield from landmarks
    if marked is not None:
        yield from marked.landmarks
