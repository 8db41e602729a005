"""Shared test fixtures: where the real datasets are, and a small real image walk."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATASETS = REPO.parent / "shared" / "datasets"


def checkout_env(**extra: str) -> dict[str, str]:
    """This process's environment with this checkout first on ``PYTHONPATH``, and ``extra``.

    A CLI test runs ``python -m intoer_app.cli`` in a subprocess; without this it would
    run whatever copy the venv has installed (another worktree's, sharing the venv)."""
    path = os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "PYTHONPATH": path, **extra}


def dataset(*parts: str) -> Path:
    """Path under ../shared/datasets, or skip the test saying why."""
    path = DATASETS.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real dataset not available: {path} is absent (tests read ../shared/datasets)")
    return path


def folder_images(folder: Path, part: slice = slice(None)) -> list:
    """``part`` of a folder's images, as the product's folder camera reads them."""
    from intoer_app.capture.camera import frames
    from intoer_app.capture.replay import ImageFolderCamera

    return [f.image for f in list(frames(ImageFolderCamera(folder)))[part]]


def embedded(embedder, images: list):
    """The images' descriptors, embedded and decoded as the matcher gets them."""
    import numpy as np

    return embedder.decode(np.stack([embedder.embed(im) for im in images]))


def first_frames(src: Path, dst: Path, n: int) -> Path:
    """A folder ``dst`` of links to the first ``n`` images of ``src`` (a shorter real walk
    without copying dataset images)."""
    dst.mkdir()
    for p in sorted(src.iterdir())[:n]:
        (dst / p.name).symlink_to(p)
    return dst


def recorded_gp_walk(root: Path, n: int, landmarks: str | None = None) -> tuple[Path, Path]:
    """The first ``n`` Gardens Point day_left frames recorded with ``intoer record`` into
    ``root/route.sqlite`` (landmark lines ``frame,kind,label`` if given), and a folder of
    the first ``n`` day_right frames to walk it: (route file, walk folder)."""
    from intoer_app.cli import main

    gp = dataset("gardens_point_walking")
    ref = first_frames(gp / "day_left", root / "ref", n)
    query = first_frames(gp / "day_right", root / "query", n)
    route = root / "route.sqlite"
    extra = []
    if landmarks:
        (root / "landmarks.txt").write_text(landmarks)
        extra = ["--landmarks", str(root / "landmarks.txt")]
    assert main(["record", "--camera", f"folder:{ref}", *extra, "--out", str(route)]) == 0
    return route, query
