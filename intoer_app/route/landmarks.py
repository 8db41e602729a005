"""Landmark lists typed by a sighted helper: ``frame_index,kind,label`` per line."""

from __future__ import annotations

import csv
from pathlib import Path

from intoer_app.errors import RouteFileError
from intoer_app.route.model import Landmark


def read_landmarks(path: Path) -> list[Landmark]:
    """Parse a landmarks file; ``#`` comments and a header line are allowed."""
    path = Path(path)
    if not path.is_file():
        raise RouteFileError(f"{path}: landmarks file not found")
    out: list[Landmark] = []
    with path.open(newline="", encoding="utf-8") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            if not row or row[0].strip().startswith("#"):
                continue
            if lineno == 1 and row[0].strip() == "frame_index":
                continue
            if len(row) < 3 or not row[0].strip().isdigit() or not row[2].strip():
                raise RouteFileError(f"{path}:{lineno}: expected 'frame_index,kind,label', got {','.join(row)!r}")
            out.append(Landmark(int(row[0]), row[1].strip() or "landmark", ",".join(row[2:]).strip()))
    return sorted(out, key=lambda lm: lm.frame_index)
