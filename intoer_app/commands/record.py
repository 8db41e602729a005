"""`intoer record`: walk the route once, store it as a route file."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from intoer_app.capture.camera import frames, open_camera
from intoer_app.commands.common import (add_camera_flags, add_config_flag, add_model_flag,
                                        camera_options, settings_table)
from intoer_app.embed.embedder import Embedder
from intoer_app.route.landmarks import read_landmarks
from intoer_app.route.recorder import record_route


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
    add_model_flag(p)
    add_config_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    table = settings_table(args)
    embedder = Embedder(args.model_dir)
    landmarks = read_landmarks(args.landmarks) if args.landmarks else []
    camera = open_camera(args.camera, **camera_options(args, table))
    summary = record_route(frames(camera), embedder, args.out, camera=camera.name,
                           landmarks=landmarks, name=args.name,
                           extra_meta={"frame_spacing_m": args.frame_spacing_m}
                           if args.frame_spacing_m else None)
    print(json.dumps(summary))
    return 0
