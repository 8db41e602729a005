"""A non-editable install from a built wheel runs with its model; the repo's data folders ship.

The wheel is built from a copy of the working tree (so the checkout is not written to),
installed into a fresh venv in a temporary folder, and ``intoer model info`` is run from
a folder outside the repository with no PYTHONPATH: the model must come from the
installed package, not from the checkout.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from intoer_app.embed.manifest import MANIFEST_NAME, shipped_model_dir

REPO = Path(__file__).resolve().parents[1]
SETUPTOOLS_NEEDED = (77,)
NO_NETWORK = ("No matching distribution found for setuptools", "Could not find a version that satisfies")


def _setuptools_new_enough() -> bool:
    try:
        major = int(importlib.metadata.version("setuptools").split(".")[0])
    except importlib.metadata.PackageNotFoundError:
        return False
    return (major,) >= SETUPTOOLS_NEEDED


def _build_wheel(tmp: Path) -> Path:
    """``pip wheel`` of a copy of the tree; without build isolation when this interpreter
    already has the setuptools the pyproject asks for (no network needed)."""
    src = tmp / "src"
    shutil.copytree(REPO, src, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", "demo-out", "out"))
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(src)]
    if _setuptools_new_enough():
        cmd.insert(4, "--no-build-isolation")
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp, timeout=300)
    if proc.returncode != 0 and any(s in proc.stderr + proc.stdout for s in NO_NETWORK):
        pytest.skip(f"cannot build the wheel here: setuptools>={SETUPTOOLS_NEEDED[0]} is neither installed nor downloadable")
    assert proc.returncode == 0, proc.stderr[-2000:]
    wheels = list((tmp / "dist").glob("intoer_app-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def _venv_with_our_deps(tmp: Path) -> Path:
    """A fresh venv whose own site-packages comes first and which sees this interpreter's
    site-packages (numpy, onnxruntime, ...) through a .pth line. ``--system-site-packages``
    would not do: it exposes the *base* interpreter's packages, not this venv's. Lines of
    a .pth are plain path entries, so an editable intoer_app there is not activated."""
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    ours = [p for p in site.getsitepackages() + [sysconfig.get_paths()["purelib"]] if Path(p).is_dir()]
    (Path(purelib) / "_intoer_test_parent.pth").write_text("\n".join(dict.fromkeys(ours)) + "\n")
    return py


def _clean_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "INTOER_MODEL_DIR", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, its bin folder) with intoer_app installed from a built wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    wheel = _build_wheel(tmp)
    py = _venv_with_our_deps(tmp)
    # -I: never touch an intoer_app the parent environment has (it stays installed there)
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "-I", str(wheel)],
                   check=True, capture_output=True, text=True, env=_clean_env(), timeout=300)
    return py, py.parent


def test_wheel_install_finds_its_model_outside_the_repo(installed, tmp_path):
    py, bin_dir = installed
    proc = subprocess.run([str(bin_dir / "intoer"), "model", "info"], capture_output=True, text=True,
                          cwd=tmp_path, env=_clean_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    shipped = shipped_model_dir()
    manifest_sha = hashlib.sha256((shipped / MANIFEST_NAME).read_bytes()).hexdigest()
    assert f"manifest      sha256 {manifest_sha}" in proc.stdout
    model_line = next(line for line in proc.stdout.splitlines() if line.startswith("model "))
    assert str(py.parents[1]) in model_line and str(REPO) not in model_line  # the installed copy
    # the installed package's own lookup, not the checkout's
    where = subprocess.run([str(py), "-c", "from intoer_app.embed.manifest import default_model_dir; print(default_model_dir())"],
                           capture_output=True, text=True, cwd=tmp_path, env=_clean_env(), check=True).stdout.strip()
    assert where.startswith(str(py.parents[1])) and Path(where, MANIFEST_NAME).is_file()


def test_model_dir_override_still_wins_in_the_wheel(installed, tmp_path):
    _, bin_dir = installed
    env = dict(_clean_env(), INTOER_MODEL_DIR=str(tmp_path / "elsewhere"))
    proc = subprocess.run([str(bin_dir / "intoer"), "model", "info"], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"intoer: error: {tmp_path / 'elsewhere' / MANIFEST_NAME}: no model manifest (build one with 'intoer model build')"


def test_top_level_models_is_the_shipped_model():
    """The design card's ``models/`` stays at the top of the checkout and is the packaged one."""
    assert (REPO / "models").resolve() == shipped_model_dir().resolve()
    assert (REPO / "models" / MANIFEST_NAME).is_file()


def test_maps_folder_is_in_a_clone_and_says_what_goes_there():
    """The design card's ``maps/`` is a tracked folder whose README names the device's route
    folder (the one deploy/ creates and the service reads)."""
    readme = (REPO / "maps" / "README.md").read_text()
    service = (REPO / "deploy" / "intoer.service").read_text()
    assert "/var/lib/intoer/routes/current.sqlite" in service
    assert "/var/lib/intoer/routes/current.sqlite" in readme and "manifest sha256" in readme
    assert "Why no demo route is shipped" in readme
    tracked = subprocess.run(["git", "ls-files", "maps"], cwd=REPO, capture_output=True, text=True)
    if tracked.returncode == 0:  # a git checkout (not an unpacked sdist)
        assert "maps/README.md" in tracked.stdout.split()


def test_camera_libraries_are_extras_for_the_fitted_camera_only(installed, tmp_path):
    """The board installs what it runs: depthai (~370 MB) and pyrealsense2 only with the
    extra of the camera that is fitted; the core install (demo, replays, tests) has neither."""
    py, _ = installed
    code = ("import json, importlib.metadata as md; from packaging.requirements import Requirement as R; "
            "print(json.dumps({(r := R(t)).name: str(r.marker or '') for t in md.requires('intoer_app')}))")
    reqs = json.loads(subprocess.run([str(py), "-c", code], capture_output=True, text=True, cwd=tmp_path,
                                     env=_clean_env(), check=True).stdout)
    assert reqs["depthai"] == 'extra == "oak"'
    assert reqs["pyrealsense2"] == 'extra == "realsense"'
    assert reqs["onnxruntime"] == "" and reqs["ortools"] == ""


def test_install_script_installs_the_extra_of_the_camera_it_is_given():
    script = REPO / "deploy" / "install.sh"
    text = script.read_text()
    assert 'oak) EXTRAS="[oak]"' in text and 'realsense) EXTRAS="[realsense]"' in text
    assert 'webcam) EXTRAS=""' in text and 'pip" install "$SRC$EXTRAS"' in text
    assert 'INTOER_CAMERA=$CAMERA' in text
    proc = subprocess.run(["bash", str(script), "--camera", "kinect"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "install.sh: --camera wants oak, realsense or webcam, got 'kinect'"
