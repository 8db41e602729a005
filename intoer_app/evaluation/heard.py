"""What the user heard, measured from an audio timeline (``timeline.csv`` rows).

The policy issues cues; the audio engine decides what is heard. These figures judge the
second: how much talking there is (utterances per minute), how much of it gets through
whole (share heard in full; what was cut or dropped, and why), and whether a landmark's
"ahead" is over in time to be of use (seconds from "ahead" finishing to "reached").
"""

from __future__ import annotations

from collections import Counter
from typing import Iterable, Mapping

import numpy as np


def heard_stats(rows: Iterable[Mapping[str, str]], walk_s: float) -> dict:
    """Figures of one walk's timeline (``read_timeline`` rows, or ``TimelineEntry``
    ``asdict``s); ``walk_s``: the walk's length in seconds."""
    rows = sorted(({k: str(v) for k, v in r.items()} for r in rows),
                  key=lambda r: float(r["time_s"]))
    spoken = [r for r in rows if r["text"].strip()]
    heard = [r for r in spoken if r["status"] in ("played", "preempted")]
    full = [r for r in spoken if r["status"] == "played"]
    gaps: list[float] = []
    last_ahead_end: float | None = None
    for r in rows:
        if r["cue"] == "landmark_ahead" and r["status"] == "played":
            last_ahead_end = float(r["time_s"]) + float(r["duration_s"])
        elif r["cue"] == "landmark_reached" and r["status"] in ("played", "preempted"):
            if last_ahead_end is not None:
                gaps.append(float(r["time_s"]) - last_ahead_end)
            last_ahead_end = None
    minutes = max(walk_s, 1e-9) / 60.0
    return {
        "cues": len(rows),
        "utterances": len(heard),
        "utterances_per_min": round(len(heard) / minutes, 2),
        "heard_in_full": len(full),
        "share_heard_in_full": round(len(full) / len(spoken), 3) if spoken else None,
        "cut": sum(r["status"] == "preempted" for r in spoken),
        "dropped": dict(Counter(r["reason"] or "?" for r in spoken if r["status"] == "dropped")),
        "ahead_to_reached_s": [round(g, 2) for g in gaps],
        "ahead_to_reached_s_min": round(min(gaps), 2) if gaps else None,
        "ahead_to_reached_s_median": round(float(np.median(gaps)), 2) if gaps else None,
    }
