"""Landmark lists typed by a sighted helper: ``frame_index,kind,label`` per line.

A typo here is spoken to a blind walker later as a landmark in the wrong place, so the
file is refused, naming the line, rather than repaired: an index past the route's last
frame (it used to be moved silently to the end), the same landmark twice, or bytes that
are not UTF-8. A byte-order mark (Windows editors write one) is accepted.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from intoer_app.errors import RouteFileError
from intoer_app.route.model import Landmark


@dataclass(frozen=True)
class TypedLandmark(Landmark):
    """A landmark read from a file, with the ``file:line`` it was typed on (for errors)."""

    where: str = ""


def read_landmarks(path: Path, n_frames: int | None = None) -> list[TypedLandmark]:
    """Parse a landmarks file; ``#`` comments and a header line are allowed.

    ``n_frames``: frames in the recording when known up front (a folder or session
    replay); an index at or past it is refused here, before anything is recorded.
    """
    path = Path(path)
    if not path.is_file():
        raise RouteFileError(f"{path}: landmarks file not found")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise RouteFileError(f"{path}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); "
                             "save the file as UTF-8") from None
    out: list[TypedLandmark] = []
    seen: dict[tuple[int, str], int] = {}
    for lineno, row in enumerate(csv.reader(io.StringIO(text, newline="")), start=1):
        if not row or row[0].strip().startswith("#"):
            continue
        if lineno == 1 and row[0].strip() == "frame_index":
            continue
        if len(row) < 3 or not (row[0].strip().isascii() and row[0].strip().isdigit()) or not row[2].strip():
            raise RouteFileError(f"{path}:{lineno}: expected 'frame_index,kind,label', got {','.join(row)!r}")
        idx, label = int(row[0]), ",".join(row[2:]).strip()
        if n_frames is not None and idx >= n_frames:
            raise RouteFileError(f"{path}:{lineno}: frame_index {idx} is past the recording's "
                                 f"last frame {n_frames - 1}")
        key = (idx, label.casefold())
        if key in seen:
            raise RouteFileError(f"{path}:{lineno}: landmark {label!r} at frame {idx} "
                                 f"duplicates line {seen[key]}")
        seen[key] = lineno
        out.append(TypedLandmark(idx, row[1].strip() or "landmark", label, f"{path}:{lineno}"))
    return sorted(out, key=lambda lm: lm.frame_index)
