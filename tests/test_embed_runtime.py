"""The committed model under onnxruntime: integrity, determinism, real-frame behaviour."""

import hashlib
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from intoer_app.embed.embedder import PACKAGE_MODEL_DIR, Embedder
from intoer_app.embed.manifest import load_manifest
from intoer_app.embed.quality import FrameError, frame_problem
from intoer_app.errors import ModelError

DATASETS = Path(__file__).resolve().parents[2] / "shared" / "datasets"
GARDENS = DATASETS / "gardens_point_walking"


@pytest.fixture(scope="module")
def embedder():
    return Embedder()


def scene(seed: int, h: int = 240, w: int = 320) -> np.ndarray:
    """A drawn street-like test image (rectangles, lines, noise); deterministic per seed."""
    rng = np.random.default_rng(seed)
    img = np.full((h, w, 3), rng.integers(40, 200, 3), np.uint8)
    for _ in range(25):
        x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
        x1, y1 = x0 + int(rng.integers(10, 120)), y0 + int(rng.integers(10, 120))
        cv2.rectangle(img, (x0, y0), (x1, y1), tuple(int(v) for v in rng.integers(0, 255, 3)), -1)
        cv2.line(img, (x0, y1), (x1, y0), tuple(int(v) for v in rng.integers(0, 255, 3)), 2)
    noise = rng.integers(-10, 10, img.shape)
    return np.clip(img.astype(int) + noise, 0, 255).astype(np.uint8)


def test_committed_model_loads_and_hashes_match(embedder):
    raw = (PACKAGE_MODEL_DIR / "manifest.json").read_bytes()
    assert embedder.manifest_sha256 == hashlib.sha256(raw).hexdigest()
    onnx_file = PACKAGE_MODEL_DIR / embedder.manifest["onnx"]["file"]
    assert hashlib.sha256(onnx_file.read_bytes()).hexdigest() == embedder.manifest["onnx"]["sha256"]
    assert embedder.dim == 8192 == len(embedder.manifest["selection"]["indices"])
    assert onnx_file.stat().st_size < 8 * 2**20  # the committed model stays small


def test_tampered_model_dir_is_refused(tmp_path):
    bad = tmp_path / "models"
    shutil.copytree(PACKAGE_MODEL_DIR, bad)
    onnx_file = bad / load_manifest(bad).manifest["onnx"]["file"]
    data = bytearray(onnx_file.read_bytes())
    data[len(data) // 2] ^= 0xFF
    onnx_file.write_bytes(bytes(data))
    with pytest.raises(ModelError, match=onnx_file.name):
        Embedder(bad)


def test_tampered_code_params_and_missing_manifest_are_refused(tmp_path):
    bad = tmp_path / "m"
    shutil.copytree(PACKAGE_MODEL_DIR, bad)
    params = bad / "code_params.npy"
    arr = np.load(params)
    arr[1, 0] += 1.0
    np.save(params, arr)
    with pytest.raises(ModelError, match="code_params.npy"):
        load_manifest(bad)
    (bad / "manifest.json").unlink()
    with pytest.raises(ModelError, match="manifest.json"):
        Embedder(bad)


def test_env_var_selects_model_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("INTOER_MODEL_DIR", str(tmp_path / "nowhere"))
    with pytest.raises(ModelError, match="nowhere"):
        Embedder()


def test_descriptors_identical_across_runs_and_instances(embedder):
    img = scene(1)
    a = embedder.embed(img)
    assert a.dtype == np.uint8 and a.shape == (8192,)
    assert np.array_equal(a, embedder.embed(img))
    assert np.array_equal(a, Embedder(threads=1).embed(img))
    assert not np.array_equal(a, embedder.embed(scene(2)))  # and it does depend on the image


def test_batch_matches_single_and_decode_inverts_code(embedder):
    imgs = [scene(3), scene(4, 120, 160)]
    batch = embedder.embed_batch(imgs)
    assert batch.shape == (2, 8192)
    assert np.array_equal(batch[1], embedder.embed(imgs[1]))
    x = embedder.embed_float(imgs[0])
    lo, hi = embedder.bundle.lo, embedder.bundle.hi
    inside = (x >= lo) & (x <= hi)
    back = embedder.decode(embedder.embed(imgs[0]))
    assert back.dtype == np.float32
    assert np.all(np.abs(back - x)[inside] <= ((hi - lo) / 255)[inside] / 2 + 1e-5)
    assert inside.mean() > 0.9  # calibration ranges cover a new image's values


def test_embed_refuses_unusable_arrays(embedder):
    with pytest.raises(FrameError, match="uint8"):
        embedder.embed(np.zeros((100, 100, 3), np.float32))
    with pytest.raises(FrameError, match="shape"):
        embedder.embed(np.zeros((100, 100), np.uint8))
    with pytest.raises(ModelError, match="length"):
        embedder.decode(np.zeros(10, np.uint8))


def test_frame_problem_flags_bad_frames_and_passes_good_ones():
    assert "black" in frame_problem(np.zeros((480, 640, 3), np.uint8))
    assert "constant" in frame_problem(np.full((480, 640, 3), 128, np.uint8))
    assert "uint8" in frame_problem(np.zeros((480, 640, 3), np.uint16))
    assert "shape" in frame_problem(np.zeros((480, 640), np.uint8))
    assert frame_problem(None) == "no image"
    assert "small" in frame_problem(np.zeros((8, 8, 3), np.uint8))
    dark = np.zeros((480, 640, 3), np.uint8)
    dark[::40, ::40] = 90  # a few specks do not make a black frame usable
    assert "dark" in frame_problem(dark)
    assert frame_problem(scene(5)) is None
    assert frame_problem(np.clip(scene(5) // 8, 0, 255).astype(np.uint8)) is None  # dim but structured


@pytest.mark.dataset
def test_nordland_tunnel_frames_are_flagged():
    nordland = DATASETS / "nordland_seqslam_64x32"
    if not nordland.is_dir():
        pytest.skip(f"{nordland} absent")
    # the first summer frames are the listed near-black tunnel frames (mean grey 0.2)
    flagged = [frame_problem(cv2.imread(str(nordland / "summer" / f"images-{n:05d}.png"))) for n in (10, 20, 30)]
    assert all(f is not None and "dark" in f for f in flagged)


@pytest.mark.dataset
def test_real_frames_pass_quality_check_including_night():
    if not GARDENS.is_dir():
        pytest.skip(f"{GARDENS} absent")
    for traverse in ("day_left", "night_right"):
        for p in sorted((GARDENS / traverse).glob("*.jpg"))[::20]:
            assert frame_problem(cv2.imread(str(p))) is None, p


def _standardized(desc: np.ndarray) -> np.ndarray:
    z = (desc - desc.mean(0)) / (desc.std(0) + 1e-6)
    return z / np.linalg.norm(z, axis=1, keepdims=True)


@pytest.mark.dataset
def test_consecutive_frames_closer_than_distant_ones(embedder):
    if not (GARDENS / "day_left").is_dir():
        pytest.skip(f"{GARDENS / 'day_left'} absent")
    paths = sorted((GARDENS / "day_left").glob("*.jpg"))
    codes = np.stack([embedder.embed(cv2.imread(str(p))) for p in paths])
    z = _standardized(embedder.decode(codes))
    sim = z @ z.T
    i, j = np.triu_indices(len(paths), 1)
    near = sim[i, j][(j - i) == 1].mean()
    far = sim[i, j][(j - i) > 50].mean()
    assert near > far + 0.2, (near, far)
