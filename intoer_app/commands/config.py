"""`intoer config defaults|check`: print the declared settings, validate a file.

Both read ``config_tables.TABLES``; ``check`` runs ``load_settings``, the very loading
that `navigate` and `record` do, so a file it passes is a file they start with.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from intoer_app.config import defaults_toml, load_settings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="print default settings or check a settings file")
    csub = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    d = csub.add_parser("defaults", help="print every setting with its default, description and range, as TOML")
    d.set_defaults(func=run_defaults)
    c = csub.add_parser("check", help="validate a TOML settings file")
    c.add_argument("file", type=Path)
    c.set_defaults(func=run_check)


def run_defaults(args: argparse.Namespace) -> int:
    from intoer_app.config_tables import TABLES
    print(defaults_toml(TABLES), end="")
    return 0


def run_check(args: argparse.Namespace) -> int:
    from intoer_app.config_tables import TABLES
    load_settings(args.file, TABLES)
    print(f"{args.file}: ok")
    return 0
