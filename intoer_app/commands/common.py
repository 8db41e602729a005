"""Flags and settings shared by several commands, so each is defined once.

A settings flag (``--fps``, ``--c``, ``--max-fps``...) is text until ``settings_table``
checks it against the same declaration as its TOML key (``config_tables.FLAGS``), so a
flag and a file are refused in the same words, on one line, before anything starts.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from intoer_app.config import Flag, build, describe, load_settings, toml_value
from intoer_app.config_tables import FLAGS, TABLES, CameraSettings
from intoer_app.match.params import FlowParams
from intoer_app.nav.policy import PolicySettings


def setting_help(table: str, key: str, with_range: bool = True) -> str:
    """A flag's help: the declared description and range of the key it sets."""
    d = TABLES[table].get(key)
    assert d is not None, (table, key)
    what = f"{describe(d)}; " if with_range else ""
    return f"{d.spec.doc} ({what}[{table}] {key}, default {toml_value(d.default)})"


def add_config_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None,
                   help=f"TOML settings file (tables {', '.join(f'[{t}]' for t in TABLES)}); "
                        "`intoer config defaults` prints every setting")


def add_model_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model-dir", type=Path, default=None,
                   help="folder with the ONNX model and manifest.json (default: the bundled models/)")


def add_camera_flags(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument("--camera", required=required, metavar="SPEC",
                   help="frame source: folder:DIR, video:FILE, replay:SESSION_OR_DIR, webcam[:N], "
                        "oak[:DEVICE_ID], realsense (a bare path is replayed)")
    p.add_argument("--fps", default=None, metavar="FPS", help=setting_help("camera", "fps"))
    p.add_argument("--paced", action="store_true", help=setting_help("camera", "paced", with_range=False))


def add_match_flags(p: argparse.ArgumentParser) -> None:
    """Matcher choice and parameters, and the cue policy's verbosity."""
    p.add_argument("--matcher", choices=["online", "single"], default="online",
                   help="online = the paper's network flow solved as a stream, one step a frame (default); "
                        "single = nearest-neighbour baseline")
    p.add_argument("--c", dest="c", default=None, metavar="C", help=setting_help("match", "c"))
    p.add_argument("--k-plus-1", dest="k_plus_1", default=None, metavar="K",
                   help=setting_help("match", "k_plus_1"))
    p.add_argument("--window", default=None, metavar="N", help=setting_help("match", "window"))
    p.add_argument("--verbosity", default=None, metavar="LEVEL", help=setting_help("policy", "verbosity"))


def flag_values(args: argparse.Namespace) -> dict[Flag, object]:
    """The settings flags this command has and was given (a store_true flag left off is
    not given: it must not undo ``paced = true`` in the file)."""
    out: dict[Flag, object] = {}
    for flag in FLAGS:
        v = getattr(args, flag.dest, None)
        if v is not None and v is not False:
            out[flag] = v
    return out


def _source(args: argparse.Namespace) -> str:
    return str(getattr(args, "config", None) or "flags")


def settings_table(args: argparse.Namespace) -> dict:
    """File + flags, every key checked: exactly what `intoer config check` runs, plus flags."""
    return load_settings(getattr(args, "config", None), TABLES, flag_values(args))


def match_params(args: argparse.Namespace, table: dict) -> FlowParams:
    return build(FlowParams, "match", table, source=_source(args))


def policy_settings(args: argparse.Namespace, table: dict) -> PolicySettings:
    return build(PolicySettings, "policy", table, source=_source(args))


def camera_options(args: argparse.Namespace, table: dict) -> dict:
    """``open_camera`` keyword options from [camera] + flags."""
    return dataclasses.asdict(build(CameraSettings, "camera", table, source=_source(args)))
