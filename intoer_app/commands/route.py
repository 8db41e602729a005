"""`intoer route info|finish`: inspect a route file, or complete an interrupted one."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from intoer_app.commands.common import add_model_flag
from intoer_app.route.store import finish_route, route_summary


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("route", help="inspect or repair route files")
    rsub = p.add_subparsers(dest="route_command", metavar="ACTION", required=True)
    info = rsub.add_parser("info", help="print what a route file holds",
                           description="Frames, duration, landmarks, model and whether recording finished.")
    info.add_argument("route", type=Path)
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.set_defaults(func=run_info)
    fin = rsub.add_parser("finish", help="complete a recording that was interrupted",
                          description="Compute the route statistics of a route file whose recording "
                                      "stopped early (power cut, full disk) so it can be navigated.")
    fin.add_argument("route", type=Path)
    add_model_flag(fin)
    fin.set_defaults(func=run_finish)


def run_info(args: argparse.Namespace) -> int:
    s = route_summary(args.route)
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    print(f"route      {s['name']}  ({s['file']})")
    print(f"recorded   {s['created']}  camera {s['camera'] or '?'}")
    print(f"frames     {s['frames']}  over {s['duration_s']} s, {s['frames_with_gnss']} with GNSS")
    print(f"model      {str(s['model_manifest_sha256'])[:16]}")
    print(f"complete   {'yes' if s['complete'] else 'NO (run: intoer route finish)'}")
    print(f"landmarks  {len(s['landmarks'])}")
    for lm in s["landmarks"]:
        print(f"  frame {lm['frame']:5d}  {lm['kind']:10s} {lm['label']}")
    return 0


def run_finish(args: argparse.Namespace) -> int:
    from intoer_app.embed.embedder import Embedder
    embedder = Embedder(args.model_dir)
    # statistics decoded with another model's code map would be silently wrong: refuse
    finish_route(args.route, embedder.decode, expected_manifest_sha256=embedder.manifest_sha256)
    print(f"{args.route}: finished")
    return 0
