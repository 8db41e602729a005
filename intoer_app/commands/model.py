"""``intoer model build|info``: reproduce the shipped model folder, or show and verify one.

``build`` needs the build extra (torch); ``info`` needs only the runtime. ``build`` never
writes the shipped model unless it is named as ``--out``: a rebuild goes to a new folder
first, so it can be compared (``intoer model info --model-dir``) before it replaces anything.
"""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from intoer_app.errors import ConfigError, ModelError

DEFAULT_BUILD_DIR = Path("model-build")


def _blocks(text: str) -> tuple[int, ...]:
    try:
        blocks = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--blocks wants comma-separated block numbers, got '{text}'") from None
    if not blocks:
        raise argparse.ArgumentTypeError("--blocks needs at least one block")
    return blocks


def _size(text: str) -> tuple[int, int]:
    try:
        parts = [int(v) for v in text.lower().split("x")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--input-size wants N or HxW, got '{text}'") from None
    if len(parts) == 1:
        parts *= 2
    if len(parts) != 2 or min(parts) < 32:
        raise argparse.ArgumentTypeError(f"--input-size wants N or HxW of at least 32 px, got '{text}'")
    return (parts[0], parts[1])


def register(subparsers) -> None:
    """Add the ``model`` command group to the CLI's subparsers."""
    p = subparsers.add_parser("model", help="build or inspect the ConvNet model folder")
    sub = p.add_subparsers(dest="model_command", required=True)

    b = sub.add_parser("build", help="export, quantize and code the ConvNet slice (needs pip install '.[build]')")
    b.add_argument("--out", type=Path, default=DEFAULT_BUILD_DIR,
                   help=f"output folder (default: ./{DEFAULT_BUILD_DIR}/; the shipped model is replaced only "
                        "when its folder, models/, is named here)")
    b.add_argument("--blocks", type=_blocks, default=(7, 10), help="EfficientNet-Lite0 blocks to concatenate (default 7,10)")
    b.add_argument("--input-size", type=_size, default=(224, 224), help="network input N or HxW (default 224)")
    b.add_argument("--calib", type=Path, action="append", default=None, metavar="DIR",
                   help="folder of real frames for calibration (repeatable; default: shared datasets)")
    b.add_argument("--calib-limit", type=int, default=None, metavar="N", help="use an evenly spaced N of the calibration frames")
    b.add_argument("--googlenet", type=Path, default=None, metavar="STATE_DICT",
                   help="export the paper's GoogLeNet inception3a/branch2 slice from a torchvision state dict")
    b.add_argument("--new-selection", action="store_true", help="draw a new selection (invalidates every recorded route)")
    b.add_argument("--code", choices=("affine", "minmax"), default="affine", help="8-bit code (default affine; minmax = Eq. 4)")
    b.add_argument("--seed", type=int, default=None, help="selection seed when a new selection is drawn")
    b.set_defaults(func=run_build)

    i = sub.add_parser("info", help="print the model manifest summary and verify its checksums")
    i.add_argument("--model-dir", type=Path, default=None, help="model folder (default: $INTOER_MODEL_DIR or the shipped model)")
    i.set_defaults(func=run_info)


def _command_line(args: argparse.Namespace) -> str:
    """The command stored in the manifest. ``--out`` is left out: where a model is written
    is not part of it, and a rebuild into a new folder must give the same manifest."""
    parts = ["intoer", "model", "build"]
    if args.googlenet is not None:
        parts += ["--googlenet", str(args.googlenet)]
    else:
        parts += ["--blocks", ",".join(str(b) for b in args.blocks)]
    if tuple(args.input_size) != (224, 224):
        parts += ["--input-size", "{}x{}".format(*args.input_size)]
    for d in args.calib or []:
        parts += ["--calib", str(d)]
    if args.calib_limit:
        parts += ["--calib-limit", str(args.calib_limit)]
    if args.code != "affine":
        parts += ["--code", args.code]
    if args.new_selection:
        parts.append("--new-selection")
    return shlex.join(parts)


def run_build(args: argparse.Namespace) -> int:
    if args.calib_limit is not None and args.calib_limit < 1:
        raise ConfigError("--calib-limit must be at least 1")
    try:
        import torch  # noqa: F401
    except ImportError:
        raise ModelError("model build needs torch (build extra): pip install '.[build]'") from None
    from intoer_app.embed import build

    manifest = build.build_model(
        out_dir=args.out, blocks=args.blocks, input_size=args.input_size, calib_dirs=args.calib,
        calib_limit=args.calib_limit, googlenet=args.googlenet, new_selection=args.new_selection,
        code_kind=args.code, seed=args.seed, command=_command_line(args),
    )
    print(f"built {manifest.parent}")
    return _print_info(manifest.parent)


def run_info(args: argparse.Namespace) -> int:
    from intoer_app.embed.manifest import default_model_dir

    return _print_info(args.model_dir if args.model_dir is not None else default_model_dir())


def _print_info(model_dir: Path) -> int:
    from intoer_app.embed.manifest import load_manifest

    b = load_manifest(model_dir)  # raises ModelError on any checksum mismatch
    m = b.manifest
    cut, src = m["cut"], m["source"]
    shapes = " + ".join("x".join(str(v) for v in s) for s in cut["shapes"])
    rows = [
        ("model", f"{m['name']} ({b.model_dir})"),
        ("network", f"{src['network']}; layers {', '.join(cut['layers'])} = {shapes} = {m['output']['size']} values"),
        ("input", "{}x{} RGB, {}".format(*m["input"]["size_hw"], m["input"]["resize"])),
        ("descriptor", f"{b.dim} selected values (seed {m['selection']['seed']}), {b.code_kind} 8-bit code"),
        ("weights", f"{src['weights_file']} sha256 {src['weights_sha256']} ({src['weights_license']})"),
        ("onnx", f"{m['onnx']['file']} sha256 {m['onnx']['sha256']} OK"),
        ("quantization", f"{m['quantization']['format']} {m['quantization']['weights']} weights (per-channel), {m['quantization']['activations']} activations, {m['calibration']['frames']} calibration frames"),
        ("manifest", f"sha256 {b.manifest_sha256}"),
        ("built by", m["build"]["command"]),
    ]
    if b.code_kind == "affine":
        rows.insert(6, ("code params", f"{m['code']['params_file']} sha256 {m['code']['params_sha256']} OK"))
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k.ljust(width)}  {v}")
    return 0
