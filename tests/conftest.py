"""Shared test fixtures: where the real datasets are, and a small real image walk."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATASETS = REPO.parent / "shared" / "datasets"


def dataset(*parts: str) -> Path:
    """Path under ../shared/datasets, or skip the test saying why."""
    path = DATASETS.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real dataset not available: {path} is absent (tests read ../shared/datasets)")
    return path
