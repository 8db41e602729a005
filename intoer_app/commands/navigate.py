"""`intoer navigate`: walk a recorded route again and hear where you are."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
from pathlib import Path
from typing import Callable, Iterator

from intoer_app.capture.camera import frames, open_camera
from intoer_app.commands.live import (add_live_flags, failures_said_aloud, run_live,
                                      wants_realtime)
from intoer_app.commands.common import (add_camera_flags, add_config_flag, add_match_flags,
                                        add_model_flag, camera_options, match_params,
                                        policy_settings, settings_table)
from intoer_app.embed.embedder import Embedder
from intoer_app.nav.assemble import build_pipeline
from intoer_app.nav.walk import WalkLog, run_walk
from intoer_app.route.recovery import finish_interrupted
from intoer_app.commands.audio import add_audio_flags, audio_mode, audio_settings, open_audio
from intoer_app.nav.core import StepResult

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("navigate", help="navigate a recorded route with audio cues",
                       description="Localize every frame against a recorded route and speak cues: "
                                   "progress, landmarks ahead and reached, off route, back on route, arrived.")
    p.add_argument("--route", type=Path, required=True, help="route file made by `intoer record`")
    add_camera_flags(p)
    add_match_flags(p)
    add_audio_flags(p)
    p.add_argument("--positions", type=Path, default=None,
                   help="write per-frame positions (CSV: frame,route_index,confidence)")
    add_live_flags(p)
    add_model_flag(p)
    add_config_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # The wearer cannot read the log: whatever stops navigation is said aloud, through
    # the walk's own audio once it is open, before that through a short-lived one.
    with failures_said_aloud(args, activity="Navigation", mode=audio_mode(args),
                             wav_dir=args.wav_out) as alarm:
        return _navigate(args, alarm)


def _navigate(args: argparse.Namespace, alarm) -> int:
    table = settings_table(args)
    params, policy = match_params(args, table), policy_settings(args, table)
    embedder = Embedder(args.model_dir)
    finish_interrupted(args.route, embedder)  # a recording killed before it was finished
    pipe = build_pipeline(args.route, matcher=args.matcher, params=params, policy=policy,
                          embedder=embedder)
    camera = open_camera(args.camera, **camera_options(args, table))
    if wants_realtime(args, camera):
        settings = {"matcher": args.matcher, "match": dataclasses.asdict(params),
                    "policy": dataclasses.asdict(policy),
                    "audio": dataclasses.asdict(audio_settings(table)),
                    "model_dir": str(args.model_dir) if args.model_dir else None}
        with positions_writer(args.positions) as on_step, open_audio(args, table) as audio:
            try:
                summary = run_live(args, table, camera, pipe, audio.say, kind="navigate",
                                   route_file=args.route, settings=settings, on_step=on_step)
            except Exception as exc:
                alarm.announce(exc, say=audio.say)
                raise
        if args.session_out:
            from intoer_app.capture.session import write_heard

            write_heard(args.session_out, audio.timeline)  # what was heard, once drained
        print(json.dumps(summary))
        return 0
    with positions_writer(args.positions) as on_step, open_audio(args, table) as audio:
        try:
            walk = run_walk(frames(camera), pipe.core, say=audio.say, on_step=on_step)
        except Exception as exc:
            alarm.announce(exc, say=audio.say)
            raise
    print(json.dumps(summarize(walk)))
    return 0


def summarize(walk: WalkLog) -> dict:
    pred = walk.predicted_indices()
    return {"frames": len(pred), "matched": sum(p >= 0 for p in pred),
            "off_route_frames": sum(p < 0 for p in pred), "cues": len(walk.cues)}


@contextlib.contextmanager
def positions_writer(path: Path | None) -> Iterator[Callable[[StepResult], None] | None]:
    """``--positions``: one CSV row per frame as it is localized (both loops), so a walk
    cut short keeps every row up to the cut; None when no file was asked for."""
    if path is None:
        yield None
        return
    from intoer_app.private import open_private, private_dir

    private_dir(path.parent)  # where the wearer was, frame by frame
    with open_private(path, "w", encoding="utf-8", buffering=1) as fh:
        fh.write("frame,timestamp,route_index,confidence\n")

        def write(s: StepResult) -> None:
            idx = "" if s.match is None or s.match.route_index is None else s.match.route_index
            conf = "" if s.match is None else f"{s.match.confidence:.3f}"
            fh.write(f"{s.seq},{s.timestamp:.3f},{idx},{conf}\n")
        yield write
