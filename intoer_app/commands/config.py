"""`intoer config defaults|check`: show the documented defaults, validate a file."""

from __future__ import annotations

import argparse
from pathlib import Path

from intoer_app.config import build, defaults_toml, load_toml


def sections() -> dict[str, type]:
    from intoer_app.match.params import FlowParams
    from intoer_app.nav.policy import PolicySettings
    from intoer_app.speak.settings import AudioSettings
    return {"match": FlowParams, "policy": PolicySettings, "audio": AudioSettings}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="print default settings or check a settings file")
    csub = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    d = csub.add_parser("defaults", help="print every setting with its default, as TOML")
    d.set_defaults(func=lambda a: print(defaults_toml(sections())) or 0)
    c = csub.add_parser("check", help="validate a TOML settings file")
    c.add_argument("file", type=Path)
    c.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    table = load_toml(args.file)
    for name, cls in sections().items():
        build(cls, name, table, source=str(args.file))
    print(f"{args.file}: ok")
    return 0
