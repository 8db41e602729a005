"""Find and verify a model folder's ``manifest.json`` (no onnxruntime, no torch).

The manifest is the model's identity: it pins the ONNX file and the code parameters by
sha256 and stores the fixed selection of output values. ``manifest_sha256`` (the hash of
the manifest file's bytes) is written into every route file, so a route recorded with one
model is refused by another - descriptors from different selections or codes do not match.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from intoer_app.embed.code import CODE_KINDS
from intoer_app.errors import ModelError

MANIFEST_NAME = "manifest.json"
FORMAT = "intoer-model/1"
MODEL_DIR_ENV = "INTOER_MODEL_DIR"


def shipped_model_dir() -> Path:
    """The model shipped as package data (``intoer_app/models``; the checkout's top-level
    ``models/`` links to it), so a wheel install, an editable install and ``PYTHONPATH=.``
    all find the same files. Wheels install unzipped, so this is a real folder that
    onnxruntime can open."""
    return Path(str(importlib.resources.files("intoer_app") / "models"))


def default_model_dir() -> Path:
    """``$INTOER_MODEL_DIR`` when set (another model, e.g. on the board), else the shipped one."""
    env = os.environ.get(MODEL_DIR_ENV)
    return Path(env) if env else shipped_model_dir()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def manifest_bytes(manifest: dict) -> bytes:
    """Canonical serialization, so rebuilding the same model gives the same manifest hash."""
    return (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode("utf-8")


@dataclass(frozen=True)
class ModelBundle:
    """A verified model folder: everything the runtime embedder needs."""

    model_dir: Path
    manifest: dict
    manifest_sha256: str
    onnx_path: Path
    indices: np.ndarray  # int64 (dim,), sorted, into the ONNX output
    code_kind: str
    lo: np.ndarray | None  # float32 (dim,) for the affine code
    hi: np.ndarray | None

    @property
    def dim(self) -> int:
        return int(self.indices.shape[0])


def _require(manifest: dict, path: Path, *keys: str):
    node = manifest
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            raise ModelError(f"{path}: manifest lacks '{'.'.join(keys)}'")
        node = node[key]
    return node


def load_manifest(model_dir: Path | str) -> ModelBundle:
    """Read ``model_dir/manifest.json`` and check the files it pins.

    Raises ModelError (one line, naming the file) for a missing folder or file, bad JSON,
    a checksum mismatch or an inconsistent selection/code.
    """
    model_dir = Path(model_dir)
    path = model_dir / MANIFEST_NAME
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{path}: no model manifest (build one with 'intoer model build')") from None
    except OSError as e:
        raise ModelError(f"{path}: cannot read manifest ({e.strerror})") from None
    try:
        manifest = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelError(f"{path}: manifest is not valid JSON ({e})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ModelError(f"{path}: not an intoer model manifest (expected format '{FORMAT}')")

    onnx_path = model_dir / str(_require(manifest, path, "onnx", "file"))
    if not onnx_path.is_file():
        raise ModelError(f"{onnx_path}: ONNX model named by {path.name} is missing")
    if sha256_file(onnx_path) != _require(manifest, path, "onnx", "sha256"):
        raise ModelError(f"{onnx_path}: sha256 does not match {path.name} (modified or from another build)")

    out_size = int(_require(manifest, path, "output", "size"))
    indices = np.asarray(_require(manifest, path, "selection", "indices"), dtype=np.int64)
    dim = int(_require(manifest, path, "dim"))
    if indices.ndim != 1 or indices.shape[0] != dim:
        raise ModelError(f"{path}: selection has {indices.size} indices, manifest says dim {dim}")
    if dim == 0 or indices.min() < 0 or indices.max() >= out_size or np.any(np.diff(indices) <= 0):
        raise ModelError(f"{path}: selection indices must be sorted, unique and below output size {out_size}")

    kind = _require(manifest, path, "code", "kind")
    if kind not in CODE_KINDS:
        raise ModelError(f"{path}: unknown code kind '{kind}' (known: {', '.join(CODE_KINDS)})")
    lo = hi = None
    if kind == "affine":
        params_path = model_dir / str(_require(manifest, path, "code", "params_file"))
        if not params_path.is_file():
            raise ModelError(f"{params_path}: code parameters named by {path.name} are missing")
        if sha256_file(params_path) != _require(manifest, path, "code", "params_sha256"):
            raise ModelError(f"{params_path}: sha256 does not match {path.name}")
        try:
            params = np.load(params_path, allow_pickle=False)
        except (ValueError, OSError) as e:
            raise ModelError(f"{params_path}: cannot read code parameters ({e})") from None
        if params.shape != (2, dim) or params.dtype != np.float32:
            raise ModelError(f"{params_path}: expected float32 (2, {dim}) lo/hi, got {params.dtype} {params.shape}")
        lo, hi = params[0].copy(), params[1].copy()
        if not np.all(hi > lo):
            raise ModelError(f"{params_path}: every hi must exceed its lo")

    return ModelBundle(
        model_dir=model_dir,
        manifest=manifest,
        manifest_sha256=sha256_bytes(raw),
        onnx_path=onnx_path,
        indices=indices,
        code_kind=kind,
        lo=lo,
        hi=hi,
    )
