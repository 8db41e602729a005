"""Recording a route: frames in, one finished route file out."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterable

import cv2

from intoer_app.capture.frame import Frame
from intoer_app.capture.replay import UNREADABLE
from intoer_app.embed.quality import frame_problem
from intoer_app.errors import CaptureError, RouteFileError
from intoer_app.route.model import Landmark
from intoer_app.route.store import RouteWriter, remove_route_file

log = logging.getLogger(__name__)

THUMB_WIDTH = 160


def thumbnail_jpeg(image, width: int = THUMB_WIDTH, quality: int = 70) -> bytes:
    """A small JPEG of the frame, kept in the route so a helper can review it later."""
    h, w = image.shape[:2]
    small = cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes() if ok else b""


def record_route(frames: Iterable[Frame], embedder, out: Path, *, camera: str = "",
                 landmarks: Iterable[Landmark] = (), name: str | None = None,
                 on_frame=None, extra_meta: dict | None = None) -> dict:
    """Embed every usable frame into a new route file; returns a summary dict.

    Frames that cannot be matched (blank, wrong shape, a file that does not decode) are
    skipped and counted, so a landmark's ``frame_index`` refers to the input frame
    sequence number and is mapped onto the stored route index; one past the last input
    frame is refused (after the route is finished, so nothing recorded is lost). An
    interrupted recording keeps what was stored.
    """
    writer = RouteWriter(out, manifest_sha256=embedder.manifest_sha256, dim=embedder.dim,
                         camera=camera, name=name, extra_meta=extra_meta)
    seq_to_index: dict[int, int] = {}
    skipped = unreadable = 0
    last_seq = -1
    try:
        try:
            for frame in frames:
                last_seq = max(last_seq, frame.seq)
                problem = frame.extra.get(UNREADABLE) or frame_problem(frame.image)
                if problem is not None:
                    skipped += 1
                    unreadable += UNREADABLE in frame.extra
                    log.warning("frame %d skipped: %s", frame.seq, problem)
                    continue
                idx = writer.add_frame(frame.timestamp, embedder.embed(frame.image),
                                       thumbnail_jpeg(frame.image), frame.gnss)
                seq_to_index[frame.seq] = idx
                if on_frame is not None:
                    for lm in on_frame(frame, idx) or ():
                        writer.add_landmark(idx, lm.kind, lm.label)
        except KeyboardInterrupt:
            # Ctrl-C (or the service's SIGINT) is how a live recording ends: keep it.
            log.info("recording stopped by the user after %d frames", writer.n_frames)
    except BaseException:
        writer.abort()
        if writer.n_frames == 0:
            remove_route_file(Path(out))
        raise
    if writer.n_frames < 2:
        writer.abort()
        remove_route_file(Path(out))
        raise CaptureError(f"{camera or out}: only {writer.n_frames} usable frames; nothing recorded")
    n_landmarks, past_end = 0, []
    for lm in landmarks:
        if lm.frame_index > last_seq:  # never moved silently to the route's end
            past_end.append(lm)
            continue
        idx = _nearest_index(seq_to_index, lm.frame_index)
        writer.add_landmark(idx, lm.kind, lm.label)
        n_landmarks += 1
    writer.finish(embedder.decode)
    if past_end:
        lm = past_end[0]
        raise RouteFileError(
            f"{getattr(lm, 'where', '') or out}: landmark frame_index {lm.frame_index} is past "
            f"the last recorded frame {last_seq}; {out} was saved with {n_landmarks} landmark(s) "
            f"and without {len(past_end)} past its end")
    return {"route": str(out), "frames": writer.n_frames, "skipped": skipped,
            "unreadable": unreadable, "landmarks": n_landmarks}


def _nearest_index(seq_to_index: dict[int, int], seq: int) -> int:
    if seq in seq_to_index:
        return seq_to_index[seq]
    nearest = min(seq_to_index, key=lambda s: abs(s - seq))
    return seq_to_index[nearest]
