"""The `intoer` command line: a thin shell over the pipeline parts.

Each command group lives in ``intoer_app/commands/<name>.py`` and registers itself; this
module only parses, dispatches, and turns ``IntoerError`` into one line and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from intoer_app import __version__
from intoer_app.errors import IntoerError
from intoer_app.runtime import fix_mmap_threshold, pin_blas_threads

# before any command module loads numpy (none of the imports above does; runtime.py says why)
pin_blas_threads()

COMMAND_MODULES = ["record", "navigate", "route", "model", "demo", "eval", "replay", "devices", "config", "bench"]


class Parser(argparse.ArgumentParser):
    """Refuses unknown arguments in the (sub)command that was given them, so the error
    shows that command's usage (``intoer navigate --rute x`` shows navigate's flags),
    not the top level's list of commands. Subparsers inherit the class."""

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="intoer",
        description="Wearable route navigation for blind and low-vision pedestrians: record a "
                    "route once, then hear where you are along it on later walks.")
    parser.add_argument("--version", action="version", version=f"intoer {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"intoer_app.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    fix_mmap_threshold()
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except IntoerError as exc:
        print(f"intoer: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("intoer: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
