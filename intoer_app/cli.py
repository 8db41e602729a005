"""The `intoer` command line: a thin shell over the pipeline parts.

Each command group lives in ``intoer_app/commands/<name>.py`` and registers itself; this
module only parses, dispatches, and turns ``IntoerError`` into one line and exit code 2.
"""

from __future__ import annotations

import os

# One BLAS thread pool per core budget: the matcher's matrix-vector products are small,
# and OpenBLAS's own threads (one per core by default) spin beside onnxruntime's and the
# camera's. With two BLAS threads the replay loop ran 51 frames/s on the numpy step, with
# one 90 (`intoer bench`, 2 cores); issue 13 saw `intoer navigate` 1.6x faster. Set before
# numpy loads; an explicit setting in the environment wins.
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402  (after the BLAS setting, which must precede numpy)
import importlib  # noqa: E402
import logging  # noqa: E402
import sys  # noqa: E402

from intoer_app import __version__  # noqa: E402
from intoer_app.errors import IntoerError  # noqa: E402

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
