"""Flags and settings shared by several commands, so each is defined once."""

from __future__ import annotations

import argparse
from pathlib import Path

from intoer_app.config import build, load_toml
from intoer_app.match.params import FlowParams
from intoer_app.nav.policy import PolicySettings


def add_config_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None,
                   help="TOML settings file ([camera], [match], [policy], [audio] tables); "
                        "`intoer config defaults` prints every default")


def add_model_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model-dir", type=Path, default=None,
                   help="folder with the ONNX model and manifest.json (default: the bundled models/)")


def add_camera_flags(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument("--camera", required=required, metavar="SPEC",
                   help="frame source: folder:DIR, video:FILE, replay:SESSION_OR_DIR, webcam[:N], "
                        "oak[:DEVICE_ID], realsense (a bare path is replayed)")
    p.add_argument("--fps", type=float, default=None, help="nominal frame rate of image folders / live cameras")
    p.add_argument("--paced", action="store_true",
                   help="replay at the recorded rate instead of as fast as possible")


def add_match_flags(p: argparse.ArgumentParser) -> None:
    """Matcher choice and parameters, and the cue policy's verbosity."""
    p.add_argument("--matcher", choices=["online", "single"], default="online",
                   help="online = sliding-window network flow (default); single = nearest-neighbour baseline")
    p.add_argument("--c", dest="c", default=None,
                   help="hidden-node cost, a number or 'auto' (default: auto, from the route itself)")
    p.add_argument("--k-plus-1", dest="k_plus_1", type=int, default=None, help="children per node (default 4)")
    p.add_argument("--window", type=int, default=None, help="query frames in the sliding window")
    p.add_argument("--verbosity", choices=["quiet", "normal", "detailed"], default=None,
                   help="how much is said (default normal)")


def match_params(args: argparse.Namespace, table: dict) -> FlowParams:
    c = getattr(args, "c", None)
    if c is not None and c != "auto":
        c = float(c)
    return build(FlowParams, "match", table,
                 {"c": c, "k_plus_1": getattr(args, "k_plus_1", None),
                  "window": getattr(args, "window", None)}, source=str(args.config or "flags"))


def policy_settings(args: argparse.Namespace, table: dict) -> PolicySettings:
    return build(PolicySettings, "policy", table,
                 {"verbosity": getattr(args, "verbosity", None)}, source=str(args.config or "flags"))


def settings_table(args: argparse.Namespace) -> dict:
    return load_toml(getattr(args, "config", None))


def camera_options(args: argparse.Namespace, table: dict) -> dict:
    """``open_camera`` keyword options from [camera] + flags."""
    cam = dict(table.get("camera", {}))
    allowed = {"width", "height", "fps", "paced", "spec"}
    unknown = set(cam) - allowed
    if unknown:
        from intoer_app.errors import ConfigError
        raise ConfigError(f"{args.config}: unknown key(s) in [camera]: {', '.join(sorted(unknown))}")
    if getattr(args, "fps", None) is not None:
        cam["fps"] = args.fps
    if getattr(args, "paced", False):
        cam["paced"] = True
    cam.pop("spec", None)
    return cam
