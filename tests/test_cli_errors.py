"""Bad input ends the CLI with one clear line naming the file, and a non-zero exit."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest

from intoer_app.route.store import RouteWriter


def intoer(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "intoer_app.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def _one_line_error(proc: subprocess.CompletedProcess, needle: str) -> None:
    assert proc.returncode != 0
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("intoer: error:")]
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0], lines[0]
    assert "Traceback" not in proc.stderr


def _images(folder, n=6, seed=0):
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    base = rng.integers(0, 255, size=(60, 100 + 8 * n, 3), dtype=np.uint8)
    base = cv2.resize(base, (320 + 30 * n, 240), interpolation=cv2.INTER_CUBIC)
    for i in range(n):
        assert cv2.imwrite(str(folder / f"{i:04d}.jpg"), base[:, i * 30: i * 30 + 320])
    return folder


def test_help_on_every_command():
    for cmd in (["--help"], ["record", "--help"], ["navigate", "--help"], ["route", "info", "--help"],
                ["model", "build", "--help"], ["model", "info", "--help"], ["demo", "--help"],
                ["eval", "--help"], ["config", "defaults", "--help"]):
        proc = intoer(*cmd)
        assert proc.returncode == 0, (cmd, proc.stderr)
        assert "usage:" in proc.stdout


def test_empty_image_folder(tmp_path):
    (tmp_path / "empty").mkdir()
    proc = intoer("record", "--camera", f"folder:{tmp_path / 'empty'}", "--out", str(tmp_path / "r.sqlite"))
    _one_line_error(proc, "empty")
    assert "no images" in proc.stderr
    assert not (tmp_path / "r.sqlite").exists()


def test_route_from_another_model(tmp_path):
    from intoer_app.embed.embedder import Embedder
    dim = Embedder().dim
    route = tmp_path / "other.sqlite"
    w = RouteWriter(route, manifest_sha256="0" * 64, dim=dim)
    for i in range(3):
        w.add_frame(i, np.full(dim, i, np.uint8))
    w.finish(lambda c: c.astype(np.float32))
    q = _images(tmp_path / "q")
    proc = intoer("navigate", "--route", str(route), "--camera", f"folder:{q}", "--audio", "none")
    _one_line_error(proc, "another model")
    assert "other.sqlite" in proc.stderr


def test_truncated_route_file(tmp_path):
    db = _images(tmp_path / "db", n=40)
    route = tmp_path / "r.sqlite"
    proc = intoer("record", "--camera", f"folder:{db}", "--out", str(route))
    assert proc.returncode == 0, proc.stderr
    assert intoer("route", "info", str(route)).returncode == 0
    data = route.read_bytes()
    route.write_bytes(data[: len(data) // 2])
    proc = intoer("navigate", "--route", str(route), "--camera", f"folder:{db}", "--audio", "none")
    _one_line_error(proc, "r.sqlite")


def test_missing_route_file(tmp_path):
    proc = intoer("route", "info", str(tmp_path / "nope.sqlite"))
    _one_line_error(proc, "not found")


def test_bad_config_key(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[match]\nwindoww = 3\n")
    proc = intoer("config", "check", str(cfg))
    _one_line_error(proc, "windoww")


def test_unplugged_camera_is_said_aloud_and_exits(tmp_path):
    """The wearer cannot read the log: a camera that cannot be opened is spoken."""
    db = _images(tmp_path / "db", n=12)
    route = tmp_path / "r.sqlite"
    assert intoer("record", "--camera", f"folder:{db}", "--out", str(route)).returncode == 0
    out = tmp_path / "audio"
    proc = intoer("navigate", "--route", str(route), "--camera", f"webcam:{tmp_path / 'no_such_device'}",
                  "--audio", "wav", "--wav-out", str(out))
    _one_line_error(proc, "no_such_device")
    timeline = (out / "timeline.csv").read_text()
    assert "camera_lost" in timeline and "Camera not found" in timeline
