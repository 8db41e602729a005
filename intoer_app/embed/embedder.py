"""Runtime embedder: frame -> uint8 descriptor code (onnxruntime + numpy + cv2 only).

The model folder (default: the shipped ``intoer_app/models``, or $INTOER_MODEL_DIR) is verified
against its manifest on load; the manifest's sha256 identifies the model to route files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from intoer_app.embed import code as codes
from intoer_app.embed.manifest import ModelBundle, default_model_dir, load_manifest, shipped_model_dir
from intoer_app.embed.preprocess import to_input
from intoer_app.embed.quality import FrameError, frame_problem
from intoer_app.errors import ModelError

PACKAGE_MODEL_DIR = shipped_model_dir()
BATCH = 16


class Embedder:
    """ConvNet slice + fixed selection + 8-bit code, as pinned by a model manifest."""

    def __init__(self, model_dir: Path | str | None = None, threads: int = 2) -> None:
        import onnxruntime as ort

        self.bundle: ModelBundle = load_manifest(Path(model_dir) if model_dir is not None else default_model_dir())
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = max(1, int(threads))
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        try:
            self._session = ort.InferenceSession(str(self.bundle.onnx_path), opts, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises its own non-exported types
            raise ModelError(f"{self.bundle.onnx_path}: onnxruntime cannot load the model ({str(e).splitlines()[0]})") from None
        inp = self.bundle.manifest["input"]
        self._input_name = inp["name"]
        self._size_hw = (int(inp["size_hw"][0]), int(inp["size_hw"][1]))
        self._output_name = self.bundle.manifest["output"]["name"]
        self._indices = self.bundle.indices

    @property
    def manifest(self) -> dict:
        return self.bundle.manifest

    @property
    def manifest_sha256(self) -> str:
        return self.bundle.manifest_sha256

    @property
    def dim(self) -> int:
        return self.bundle.dim

    @property
    def code_kind(self) -> str:
        return self.bundle.code_kind

    def _prepare(self, image_bgr: np.ndarray) -> np.ndarray:
        problem = frame_problem(image_bgr)
        # blank frames still embed (the caller decides); only unusable arrays are refused
        if problem is not None and not problem.startswith(("all-black", "near-constant")):
            raise FrameError(f"frame cannot be embedded: {problem}")
        return to_input(image_bgr, self._size_hw)

    def embed_float_batch(self, images_bgr: Sequence[np.ndarray]) -> np.ndarray:
        """(n, dim) float32 selected network outputs, before the 8-bit code."""
        if len(images_bgr) == 0:
            return np.zeros((0, self.dim), np.float32)
        rows = []
        for start in range(0, len(images_bgr), BATCH):  # bounded memory for long traverses
            batch = np.stack([self._prepare(im) for im in images_bgr[start : start + BATCH]])
            out = self._session.run([self._output_name], {self._input_name: batch})[0]
            rows.append(out[:, self._indices])
        return np.ascontiguousarray(np.concatenate(rows), dtype=np.float32)

    def embed_float(self, image_bgr: np.ndarray) -> np.ndarray:
        """(dim,) float32 selected values of one frame, before coding."""
        return self.embed_float_batch([image_bgr])[0]

    def encode(self, values: np.ndarray) -> np.ndarray:
        """Float selected values -> uint8 codes (per the manifest's code kind)."""
        if self.code_kind == "affine":
            return codes.affine_encode(values, self.bundle.lo, self.bundle.hi)
        return codes.minmax_encode(values)

    def decode(self, codes_u8: np.ndarray) -> np.ndarray:
        """uint8 codes (..., dim) -> float32; for the min-max code this is code/255."""
        c = np.asarray(codes_u8)
        if c.shape[-1] != self.dim:
            raise ModelError(f"{self.bundle.model_dir}: descriptor length {c.shape[-1]} is not this model's {self.dim}")
        if self.code_kind == "affine":
            return codes.affine_decode(c, self.bundle.lo, self.bundle.hi)
        return codes.minmax_decode(c)

    def code_map(self):
        """The decode as ``x = lo + code * step`` per dimension (``match.route_vectors``),
        so the matcher can work on stored codes without decoding a whole route."""
        from intoer_app.match.route_vectors import CodeMap

        return CodeMap.of(self.decode, self.dim)

    def embed(self, image_bgr: np.ndarray) -> np.ndarray:
        """(dim,) uint8 code of one HxWx3 uint8 BGR frame."""
        return self.encode(self.embed_float(image_bgr))

    def embed_batch(self, images_bgr: Sequence[np.ndarray]) -> np.ndarray:
        """(n, dim) uint8 codes."""
        return self.encode(self.embed_float_batch(images_bgr))
