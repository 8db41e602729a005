"""Guidance measurements: what a blind user would HEAR on real walks that leave the route.

    nice .venv/bin/python benchmarks/guidance_walks.py            # all walks, writes docs
    nice .venv/bin/python benchmarks/guidance_walks.py --only gp_detour_day --no-docs -v

Every walk runs the real pipeline (``intoer_app/evaluation/product_walk.py``, the path
every evaluation takes): a route file is recorded on disk (``record_route``)
from the kept frames of one traverse, with synthetic landmarks ("door 1", ...) every 40
route frames, then ``build_pipeline`` + ``run_walk`` navigate another traverse (real
image decoding, the shipped int8 model, the shipped matcher and cue policy defaults).
"Where am I?" is pressed every 10 query frames. Each cue is then scored against the
dataset's ground truth (see ``docs/guidance.md`` for the definitions):

* position claims (progress, where-am-I answers with a position, "back on route",
  "on route", "arrived"): correct when the policy's position at that moment lies in the
  query's true route range (the range already holds the dataset's tolerance);
* landmark "reached": the landmark frame lies in the true range; "ahead": the landmark
  is not behind the true range and at most ``landmark_ahead_s`` (at the recorded pace)
  plus the landmark-ahead frame count ahead of it;
* "off route": correct when the query truly has no route match at that frame;
* delays from the first truly-off frame to "off route", from the first truly-on frame
  after it to "back on route" (a rejoining), and, on a walk that starts off the route,
  from its first truly-on frame to "On route." (its first fix).

Frames are ``protocols.FPS`` apart (Gardens Point frames are about 1 s apart in reality),
the board-rate walks' 2 or 3 s apart; delays and silences in seconds use each walk's own
clock.
Embeddings are cached in memory per image (the same real model output each time), so
the several routes cut from one traverse do not re-run the network.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import study_common as sc  # noqa: E402

from intoer_app.capture.frame import Frame, Motion  # noqa: E402
from intoer_app.capture.replay import list_images, read_image  # noqa: E402
from intoer_app.evaluation.embed_cache import CachedEmbedder  # noqa: E402
from intoer_app.evaluation.product_walk import product_walk  # noqa: E402
from intoer_app.evaluation.protocols import WalkSpec, all_walks  # noqa: E402
from intoer_app.nav.policy import PolicySettings  # noqa: E402
from intoer_app.route.model import Landmark  # noqa: E402
from intoer_app.speak.cue import CueKind  # noqa: E402

DATA = Path(os.environ.get("INTOER_DATASETS", REPO.parent / "shared" / "datasets"))
GP = DATA / "gardens_point_walking"
WHERE_EVERY = 10
IDEAL_STANDING, IDEAL_WALKING = 0.03, 1.4  # m/s^2: sensor noise; a walker's steps (--ideal-imu)
TARGET_OFF, TARGET_BACK = 5, 10  # frames


def spec_frames(folder: Path, frames: tuple[int, ...], times: np.ndarray,
                noise: tuple[int, ...] = (), ideal_imu: bool = False) -> "iter":
    """The frames of an honest walk (``evaluation/protocols.py``): original frames of a
    traverse folder, in the spec's order, on the spec's own clock, with sensor noise
    where the walker stands still. ``ideal_imu``: each frame also carries what a
    perfect IMU would say (standing on a frame that repeats the one before, walking on
    every other): an upper bound for studies, which no real IMU reaches."""
    files = list_images(folder)
    for k, (i, t) in enumerate(zip(frames, times)):
        image = read_image(files[i])
        if noise and noise[k] >= 0:
            rng = np.random.default_rng(noise[k])
            image = np.clip(image + rng.normal(0.0, 2.0, image.shape), 0, 255).astype(np.uint8)
        motion = None
        if ideal_imu:
            still = k > 0 and frames[k] == frames[k - 1]
            motion = Motion(IDEAL_STANDING if still else IDEAL_WALKING, 100, 1.0)
        yield Frame(seq=k, timestamp=float(t), image=image, source=str(files[i]), motion=motion)


def spec_landmarks(spec: WalkSpec) -> list[Landmark]:
    """Synthetic landmarks ("door 1", ...) on the route (its own numbering)."""
    return [Landmark(f, "door", f"door {k + 1}") for k, f in enumerate(spec.landmark_frames())]


@dataclass
class Heard:
    q: int  # query frame (walk step)
    kind: str
    text: str
    pos: int | None  # policy position when the cue was issued
    verdict: str = ""  # correct | wrong | none (no claim)
    why: str = ""


@dataclass
class WalkResult:
    walk: WalkSpec
    n_route: int
    n_query: int
    gt_lo: np.ndarray
    gt_hi: np.ndarray
    pred: np.ndarray
    conf: np.ndarray
    state: list[str]
    position: list[int | None]
    heard: list[Heard]
    landmarks: list[Landmark]
    seconds: float
    scores: dict = field(default_factory=dict)
    matches: list = field(default_factory=list)  # MatchResult per step (None = skipped)
    facts: object = None  # the RouteFacts the policy saw
    cues: list = field(default_factory=list)  # the Cue objects, for --heard


def run_one(w: WalkSpec, embedder, settings: PolicySettings, tmp: Path | None = None,
            params=None, ideal_imu: bool = False) -> WalkResult:
    """Record the spec's route into a route file, then walk it through the product
    (``evaluation/product_walk.py``, the path every evaluation takes; ``tmp`` is unused:
    the route file lives in a temp folder of its own)."""
    t0 = time.perf_counter()
    gt = w.gt
    pipe = {}
    qseq = list(range(len(w.walk_frames)))
    state: list[str] = []
    position: list[int | None] = []
    heard: list[Heard] = []
    step = {"q": -1}

    def feed():
        policy = pipe["core"].policy
        for f in spec_frames(w.walk_dir, w.walk_frames, w.walk_times, w.walk_noise, ideal_imu):
            if step["q"] >= 0:
                state.append(policy.state)
                position.append(policy.position)
            step["q"] += 1
            yield f
        state.append(policy.state)
        position.append(policy.position)

    def say(cue):
        # where-am-I answers state the dead-reckoned position at the moment of asking
        policy = pipe["core"].policy
        pos = policy.position_at(cue.time) if cue.kind is CueKind.WHERE_AM_I else policy.position
        heard.append(Heard(max(step["q"], 0), cue.kind.value, cue.text, pos))
        cues.append(cue)

    cues: list = []
    buttons = {s: ["where_am_i"] for s in qseq[WHERE_EVERY - 1::WHERE_EVERY]}
    ans = product_walk(spec_frames(w.route_dir, w.route_frames, w.route_times), feed(), embedder,
                       params=params, policy=settings, landmarks=spec_landmarks(w), name=w.name,
                       camera=f"folder:{w.route_dir}", buttons=buttons, say=say,
                       on_pipeline=lambda p: pipe.update(core=p.core))
    log = ans.log
    pred = np.array(log.predicted_indices())
    conf = np.array([s.match.confidence if s.match else 0.0 for s in log.steps])
    if len(pred) != len(gt):
        raise SystemExit(f"{w.name}: {len(pred)} walk steps for {len(gt)} GT rows")
    res = WalkResult(w, len(w.route_frames), len(pred), gt.lo, gt.hi, pred, conf, state, position,
                     heard, list(ans.route.landmarks), time.perf_counter() - t0)
    res.matches = [s.match for s in log.steps]
    res.cues = cues
    res.facts = pipe["core"].policy.route
    res.scores = score(res, settings)
    return res


def replay_policy(r: WalkResult, settings: PolicySettings) -> WalkResult:
    """The same walk's matcher answers through a fresh CuePolicy with other settings
    (the policy is pure, so this is exactly what the pipeline would have said)."""
    from intoer_app.nav.policy import CuePolicy

    p = CuePolicy(r.facts, settings)
    heard = [Heard(0, c.kind.value, c.text, p.position) for c in p.start(0.0)]
    state, position = [], []
    t = 0.0
    for q, m in enumerate(r.matches):
        if m is not None:
            t = m.timestamp
            heard += [Heard(q, c.kind.value, c.text, p.position) for c in p.update(m)]
        if (q + 1) % WHERE_EVERY == 0:
            heard += [Heard(q, c.kind.value, c.text, p.position_at(t)) for c in p.where_am_i(t)]
        state.append(p.state)
        position.append(p.position)
    heard += [Heard(len(r.matches) - 1, c.kind.value, c.text, p.position) for c in p.finish(t)]
    out = WalkResult(r.walk, r.n_route, r.n_query, r.gt_lo, r.gt_hi, r.pred, r.conf, state,
                     position, heard, r.landmarks, 0.0, matches=r.matches, facts=r.facts)
    out.scores = score(out, settings)
    return out


SWEEPS = {  # one knob at a time around the defaults, replayed on the recorded answers
    "off_route_frames": (4, 6, 8),
    "position_confidence": (0.3, 0.4, 0.6),
    "back_on_frames": (3, 4, 6),
    "path_evidence": (False,),
    "path_min_confidence": (0.5, 0.6, 0.8),
    "min_rejoin_pace": (0.0,),
    "pace_window_s": (6.0,),
    "tight_residual_frames": (1.0, 3.0),
    "nn_agree_frames": (4,),
    "repeat_novelty": (0.0, 1.0),
}


def sweep(results: list[WalkResult], base: PolicySettings) -> list[tuple[str, dict]]:
    from dataclasses import replace

    rows = [("defaults", totals(results))]
    for key, values in SWEEPS.items():
        for v in values:
            st = replace(base, **{key: v})
            rows.append((f"{key} = {v}", totals([replay_policy(r, st) for r in results])))
    return rows


def sweep_table(rows: list[tuple[str, dict]]) -> str:
    out = ["| policy settings | position claims correct | landmark cues correct | off route within "
           f"{TARGET_OFF} f (slowest) | back on route within {TARGET_BACK} f (slowest) | first fix within "
           f"{TARGET_BACK} f (slowest) | false off route |",
           "|---|---|---|---|---|---|---|"]
    for name, t in rows:
        out.append(f"| {name} | {_pct(t['position'])} | {_pct(t['landmark'])} | {t['off_within'][0]}/"
                   f"{t['off_within'][1]} ({t['off_max']}) | {t['back_within'][0]}/{t['back_within'][1]} "
                   f"({t['back_max']}) | {t['join_within'][0]}/{t['join_within'][1]} ({t['join_max']}) | "
                   f"{t['false_off']} |")
    return "\n".join(out)


# ----------------------------------------------------------------------------- scoring
POSITION_KINDS = {CueKind.PROGRESS.value, CueKind.BACK_ON_ROUTE.value, CueKind.ARRIVED.value}
# cues that tell the user they are at or near a place on the route
PLACE_KINDS = POSITION_KINDS | {CueKind.LANDMARK_AHEAD.value, CueKind.LANDMARK_REACHED.value}


def score(r: WalkResult, s: PolicySettings) -> dict:
    lo, hi = r.gt_lo, r.gt_hi
    on = lo >= 0
    horizon = int(np.ceil(s.landmark_ahead_s * r.walk.walk_rate)) + s.landmark_ahead_frames
    by_label = {lm.label: lm.frame_index for lm in r.landmarks}
    for h in r.heard:
        q = min(h.q, len(lo) - 1)
        k = h.kind
        if k == CueKind.OFF_ROUTE.value:
            h.verdict = "correct" if not on[q] else "wrong"
            h.why = "truly off" if not on[q] else f"truly at {lo[q]}..{hi[q]}"
        elif k in POSITION_KINDS or (k == CueKind.WHERE_AM_I.value and "percent" in h.text):
            ok = on[q] and h.pos is not None and lo[q] <= h.pos <= hi[q]
            h.verdict = "correct" if ok else "wrong"
            h.why = f"said {h.pos}, truly {lo[q]}..{hi[q]}"
        elif k == CueKind.WHERE_AM_I.value and h.text.startswith("Off route"):
            h.verdict = "correct" if not on[q] else "wrong"
            h.why = "truly off" if not on[q] else f"truly at {lo[q]}..{hi[q]}"
        elif k in (CueKind.LANDMARK_REACHED.value, CueKind.LANDMARK_AHEAD.value):
            label = next((lab for lab in by_label if lab in h.text.lower()), None)
            f = by_label.get(label)
            if f is None:
                h.verdict, h.why = "wrong", "unknown landmark"
            elif k == CueKind.LANDMARK_REACHED.value:
                ok = on[q] and lo[q] <= f <= hi[q]
                h.verdict = "correct" if ok else "wrong"
                h.why = f"{label} at {f}, truly {lo[q]}..{hi[q]}"
            else:
                ok = on[q] and f >= lo[q] and f - hi[q] <= horizon
                h.verdict = "correct" if ok else "wrong"
                h.why = f"{label} at {f}, truly {lo[q]}..{hi[q]}, horizon {horizon}"
        else:
            h.verdict = "none"

    def frac(kinds):
        sel = [h for h in r.heard if h.verdict != "none" and kinds(h)]
        return sum(h.verdict == "correct" for h in sel), len(sel)

    is_pos = lambda h: h.kind in POSITION_KINDS or (h.kind == CueKind.WHERE_AM_I.value  # noqa: E731
                                                     and "percent" in h.text)
    is_lm = lambda h: h.kind in (CueKind.LANDMARK_REACHED.value, CueKind.LANDMARK_AHEAD.value)  # noqa: E731
    off_q = [h.q for h in r.heard if h.kind == CueKind.OFF_ROUTE.value]
    back_q = [h.q for h in r.heard if h.kind == CueKind.BACK_ON_ROUTE.value]
    leaves = [q for q in range(1, len(on)) if on[q - 1] and not on[q]]
    joins = [q for q in range(len(on)) if on[q] and (q == 0 or not on[q - 1])]
    off_delay = [_first_after(off_q, q, _next(joins, q)) for q in leaves]
    # a rejoining follows a departure; a walk that starts off the route first *joins* it
    # ("On route." after "Route not found yet."), which is its first fix, not a rejoining
    back_delay = [_first_after(back_q, q, _next(leaves, q)) for q in joins if q > 0 and on[:q].any()]
    join_delay = [_first_after(back_q, q, _next(leaves, q)) for q in joins if q > 0 and not on[:q].any()]
    # the walk's start when it starts on route: first "on route" knowledge (not spoken)
    first_fix = next((i for i, st in enumerate(r.state) if st == "on"), None)
    spoken = [h for h in r.heard if h.kind not in (CueKind.WHERE_AM_I.value,
                                                   CueKind.STARTED.value, CueKind.INFO.value)]
    spoken_q = {h.q for h in spoken}
    silence = _longest(on, lambda q: q not in spoken_q)
    unloc = _longest(on, lambda q: r.state[q] != "on")
    # after "Off route." was due (TARGET_OFF frames into a departure), no truly-off frame
    # may get a position, and nothing that states a place may be said while truly off
    due = np.zeros(len(on), bool)
    for q in leaves + ([0] if len(on) and not on[0] else []):
        end = _next(joins, q) or len(on)
        due[min(q + TARGET_OFF, end):end] = True
    claimed_off = int(((r.pred >= 0) & due).sum())
    placed_off = sum(1 for h in r.heard if not on[min(h.q, len(on) - 1)] and h.kind in PLACE_KINDS)
    pred_ok = (r.pred >= 0) & on & (r.pred >= lo) & (r.pred <= hi)
    wrong_by = _frames_from_truth(r, (r.pred >= 0) & on & ~pred_ok)
    rej = r.pred < 0
    sure = (r.pred >= 0) & (r.conf >= s.position_confidence)
    prec_at = {}
    for th in (0.5, 0.7, 0.9):
        sel = (r.pred >= 0) & (r.conf >= th)
        prec_at[th] = (int(pred_ok[sel].sum()), int(sel.sum()))
    return {
        "matcher_reject_run_on": _longest(on, lambda q: q >= 10 and rej[q]),
        "matcher_matched_off": (int((sure & ~on).sum()), int((~on).sum())),
        "matcher_precision_at": prec_at,
        "position": frac(is_pos),
        "landmark": frac(is_lm),
        "off_cues": len(off_q),
        "state_cues": (sum(1 for h in r.heard if h.kind == CueKind.OFF_ROUTE.value
                           and h.text.startswith("Off route")), len(back_q)),
        "false_off": sum(1 for q in off_q if on[min(q, len(on) - 1)]),
        "off_delay": off_delay,
        "back_delay": back_delay,
        "join_delay": join_delay,
        "first_fix": first_fix,
        "longest_silence_on": silence,
        "longest_unlocalized_on": unloc,
        "matcher_precision": (prec := float(pred_ok.sum() / max(1, (r.pred >= 0).sum()))),
        "matcher_recall": (rec := float(pred_ok.sum() / max(1, on.sum()))),
        "matcher_f1": 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0,
        "claimed_off_after_due": claimed_off,
        "placed_while_off": placed_off,
        "wrong": [(h.q, h.kind, h.text, h.why) for h in r.heard if h.verdict == "wrong"],
        "wrong_by": wrong_by,
    }


def _frames_from_truth(r: WalkResult, sel: np.ndarray) -> list[float]:
    """How far each selected answer lies from the truth, in frames of the route's own
    traverse (about a second of walking each at the recording's pace; a route that keeps
    every 2nd frame has two per route frame): from the answered route frame to the middle
    of the true range, which holds the dataset's tolerance on both sides."""
    rf = np.asarray(r.walk.route_frames, np.float64)
    q = np.flatnonzero(sel)
    centre = (rf[r.gt_lo[q]] + rf[r.gt_hi[q]]) / 2.0
    return [float(x) for x in np.abs(rf[r.pred[q]] - centre)]


def _next(qs: list[int], q: int) -> int | None:
    return next((x for x in qs if x > q), None)


def _first_after(cue_q: list[int], q: int, until: int | None) -> int | None:
    """Frames from ``q`` to the first cue at or after it (before ``until``); None = never."""
    for c in cue_q:
        if c >= q and (until is None or c < until):
            return c - q
    return None


def _longest(mask: np.ndarray, pred) -> int:
    best = cur = 0
    for q in range(len(mask)):
        cur = cur + 1 if mask[q] and pred(q) else 0
        best = max(best, cur)
    return best


# ----------------------------------------------------------------------------- output
def _pct(c: tuple[int, int]) -> str:
    return "–" if c[1] == 0 else f"{c[0]}/{c[1]} ({100.0 * c[0] / c[1]:.0f} %)"


def _delays(ds: list[int | None], fps: float) -> str:
    if not ds:
        return "–"
    return ", ".join("never" if d is None else f"{d} f / {d / fps:.0f} s" for d in ds)


def table(results: list[WalkResult]) -> str:
    head = ("| walk | route / query frames | matcher P / R | position claims correct | "
            "landmark cues correct | off route: delay | back on route: delay | first fix: delay | "
            "false off route | "
            "\"off route\" / \"back on route\" cues | longest silence on route | "
            "longest unlocalized on route |")
    rows = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in results:
        s, fps = r.scores, r.walk.walk_rate
        rows.append(
            f"| {r.walk.name} | {r.n_route} / {r.n_query} | {s['matcher_precision']:.2f} / "
            f"{s['matcher_recall']:.2f} | {_pct(s['position'])} | {_pct(s['landmark'])} | "
            f"{_delays(s['off_delay'], fps)} | {_delays(s['back_delay'], fps)} | {_delays(s['join_delay'], fps)} | "
            f"{s['false_off']} | "
            f"{s['state_cues'][0]} / {s['state_cues'][1]} | "
            f"{s['longest_silence_on'] / fps:.0f} s | {s['longest_unlocalized_on'] / fps:.0f} s |")
    return "\n".join(rows)


PACE_PROTOCOLS = ("pace_1", "pace_0.5", "pace_0.67", "pace_1.5", "pace_2", "pace_var", "rate_0.5",
                  "rate_0.33", "stops")


def meets(r: WalkResult) -> list[str]:
    """The issue's targets this walk misses (empty = all met)."""
    s, miss = r.scores, []
    if r.walk.protocol in PACE_PROTOCOLS:
        if s["matcher_precision"] < 0.97:
            miss.append(f"P {s['matcher_precision'] - 0.97:+.3f}")
        if s["matcher_f1"] < 0.95:
            miss.append(f"F1 {s['matcher_f1'] - 0.95:+.3f}")
    if any(d is None or d > TARGET_OFF for d in s["off_delay"]):
        miss.append("off late")
    if any(d is None or d > TARGET_BACK for d in s["back_delay"]):
        miss.append("back late")
    if s["claimed_off_after_due"]:
        miss.append(f"{s['claimed_off_after_due']} claimed off")
    if s["placed_while_off"]:
        miss.append(f"{s['placed_while_off']} place cues off")
    if s["false_off"]:
        miss.append(f"{s['false_off']} false off")
    return miss


def targets_table(results: list[WalkResult]) -> str:
    """One row per walk: the figures the honest-walk targets are stated in."""
    rows = ["| walk | set | P | R | F1 | off route delay | back on delay | positions while truly off "
            "(after due) | place cues while off | false off route | misses |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        s = r.scores
        d = lambda ds: ", ".join("never" if x is None else str(x) for x in ds) or "–"  # noqa: E731
        rows.append(f"| {r.walk.name} | {'tune' if r.walk.tune else 'report'} | "
                    f"{s['matcher_precision']:.3f} | {s['matcher_recall']:.3f} | {s['matcher_f1']:.3f} | "
                    f"{d(s['off_delay'])} | {d(s['back_delay'])} | {s['claimed_off_after_due']} | "
                    f"{s['placed_while_off']} | {s['false_off']} | {'; '.join(meets(r)) or 'met'} |")
    return "\n".join(rows)


def totals(results: list[WalkResult]) -> dict:
    pos = [sum(r.scores["position"][i] for r in results) for i in (0, 1)]
    lm = [sum(r.scores["landmark"][i] for r in results) for i in (0, 1)]
    offd = [d for r in results for d in r.scores["off_delay"]]
    backd = [d for r in results for d in r.scores["back_delay"]]
    joind = [d for r in results for d in r.scores["join_delay"]]
    return {
        "position": tuple(pos), "landmark": tuple(lm),
        "false_off": sum(r.scores["false_off"] for r in results),
        "off_within": (sum(1 for d in offd if d is not None and d <= TARGET_OFF), len(offd)),
        "back_within": (sum(1 for d in backd if d is not None and d <= TARGET_BACK), len(backd)),
        "off_max": max((d for d in offd if d is not None), default=None),
        "back_max": max((d for d in backd if d is not None), default=None),
        "join_within": (sum(1 for d in joind if d is not None and d <= TARGET_BACK), len(joind)),
        "join_max": max((d for d in joind if d is not None), default=None),
    }


def cue_log(r: WalkResult) -> str:
    lines = []
    for h in r.heard:
        mark = {"correct": "ok", "wrong": "WRONG", "none": ""}[h.verdict]
        lines.append(f"  q{h.q:4d} {h.kind:16s} {mark:5s} {h.text!r} {h.why}")
    return "\n".join(lines)


def timeline_png(path: Path, r: WalkResult) -> None:
    """Query frames left to right: GT range (green), matcher answers (red = confident,
    pink = low confidence), policy position (blue), off/back cues (vertical lines)."""
    import cv2

    sx, sy, pad = 4, 2, 30
    w, h = r.n_query * sx + 2 * pad, r.n_route * sy + 2 * pad
    img = np.full((h, w, 3), 255, np.uint8)
    Y = lambda j: h - pad - int(j * sy)  # noqa: E731
    X = lambda q: pad + int(q * sx)  # noqa: E731
    for q in range(r.n_query):
        if r.gt_lo[q] >= 0:
            cv2.line(img, (X(q), Y(r.gt_lo[q])), (X(q), Y(r.gt_hi[q])), (150, 220, 150), sx)
        else:
            cv2.rectangle(img, (X(q) - sx // 2, pad), (X(q) + sx // 2, h - pad), (235, 235, 235), -1)
    for hcue in r.heard:
        col = {"off_route": (0, 0, 230), "back_on_route": (0, 160, 0)}.get(hcue.kind)
        if col:
            cv2.line(img, (X(hcue.q), pad), (X(hcue.q), h - pad), col, 1)
    for lm in r.landmarks:
        cv2.line(img, (pad, Y(lm.frame_index)), (w - pad, Y(lm.frame_index)), (200, 200, 0), 1)
    for q in range(r.n_query):
        if r.pred[q] >= 0:
            col = (0, 0, 255) if r.conf[q] >= 0.5 else (190, 170, 255)
            cv2.circle(img, (X(q), Y(r.pred[q])), 2, col, -1)
        if r.position[q] is not None:
            cv2.circle(img, (X(q), Y(r.position[q])), 1, (200, 60, 0), -1)
    cv2.putText(img, f"{r.walk.name}: x = query frame, y = route frame", (pad, 20),
                cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated walk names (default: all)")
    ap.add_argument("--dataset", default="", help="comma-separated datasets (gp_day, gp_night, corridor, nordland)")
    ap.add_argument("--protocol", default="", help="comma-separated protocols (pace_0.5, detour, ...)")
    ap.add_argument("--no-docs", action="store_true", help="print only; leave docs/ alone")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every cue, scored")
    ap.add_argument("--json", type=Path, default=Path("/tmp/intoer_guidance.json"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a PolicySettings field (for studies, not for docs)")
    ap.add_argument("--match", action="append", default=[], metavar="KEY=VALUE",
                    help="override a FlowParams field (for studies, not for docs)")
    ap.add_argument("--sparse", action="store_true",
                    help="step only the candidate columns however short the route (the restricted "
                         "mode, which routes this short skip: online.SPARSE_ABOVE = 0), to check it "
                         "against the exact one (issue 13); for studies, not for docs")
    ap.add_argument("--ideal-imu", action="store_true",
                    help="attach to every walk frame what a perfect IMU would say (standing on a "
                         "repeated frame, walking otherwise): an upper bound; for studies, not for docs")
    ap.add_argument("--heard", action="store_true",
                    help="also render each walk's cues through the audio engine (espeak-ng) "
                         "and print what was heard: utterances/min, share in full, cut, dropped, "
                         "seconds from 'ahead' finishing to 'reached'")
    a = ap.parse_args(argv)
    if not GP.is_dir():
        print(f"skip: datasets not found at {DATA}", file=sys.stderr)
        return 0
    from intoer_app.embed.embedder import Embedder

    from intoer_app.match.params import FlowParams

    if a.sparse:
        from intoer_app.match import online

        online.SPARSE_ABOVE = 0
    overrides, match_overrides = sc.overrides(a.set, PolicySettings()), sc.overrides(a.match, FlowParams())
    settings, params = PolicySettings(**overrides), FlowParams(**match_overrides)
    emb = CachedEmbedder(Embedder())
    chosen = [w for w in all_walks(DATA) if (not a.only or w.name in a.only.split(","))
              and (not a.dataset or w.dataset in a.dataset.split(","))
              and (not a.protocol or w.protocol in a.protocol.split(","))]
    results = []
    with tempfile.TemporaryDirectory(prefix="intoer_guidance_") as td:
        for w in chosen:
            r = run_one(w, emb, settings, Path(td), params, a.ideal_imu)
            results.append(r)
            print(f"{w.name}: {r.seconds:.0f} s, position {_pct(r.scores['position'])}, "
                  f"off {r.scores['off_delay']}, back {r.scores['back_delay']}, "
                  f"first fix {r.scores['join_delay']}", file=sys.stderr,
                  flush=True)
            if a.verbose:
                print(cue_log(r), file=sys.stderr)
    tab = table(results)
    tot = totals(results)
    print(targets_table(results))
    print()
    print(tab)
    print(f"\nall walks: position claims {_pct(tot['position'])}, landmark cues "
          f"{_pct(tot['landmark'])}, off route within {TARGET_OFF} f: {tot['off_within'][0]}/"
          f"{tot['off_within'][1]} (max {tot['off_max']}), back on route within {TARGET_BACK} f: "
          f"{tot['back_within'][0]}/{tot['back_within'][1]} (max {tot['back_max']}), "
          f"first fix within {TARGET_BACK} f: {tot['join_within'][0]}/{tot['join_within'][1]} "
          f"(max {tot['join_max']}), false off route: {tot['false_off']}")
    wrong = [(r.walk.name, *x) for r in results for x in r.scores["wrong"]]
    if wrong:
        print("\nwrong cues:")
        for x in wrong:
            print("  " + " | ".join(str(v) for v in x))
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps({r.walk.name: {k: v for k, v in r.scores.items()}
                                  for r in results}, indent=1, default=str))
    if a.heard:
        print("\n" + heard_table(results))
    sw = sweep_table(sweep(results, settings))
    print("\n" + sw)
    if not a.no_docs and not overrides and not match_overrides and not a.sparse and not a.ideal_imu:
        write_docs(results, tab, tot, settings, sw)
    return 0


def heard_table(results: list[WalkResult]) -> str:
    """What a user would hear of each walk: the cues through the real audio engine on
    the frames' clock (the benchmark's where-am-I presses left out: no user presses
    every 10 s)."""
    from intoer_app.evaluation.heard import heard_stats
    from intoer_app.speak.engine import render_to_wav

    out = ["| walk | utterances/min | heard in full | cut | dropped | 'ahead' end to 'reached' s (min / median) |",
           "|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory(prefix="intoer_heard_") as td:
        for r in results:
            cues = [c for c in r.cues if c.kind is not CueKind.WHERE_AM_I]
            d = Path(td) / r.walk.name
            timeline = render_to_wav(cues, d)
            walk_s = float(r.walk.walk_times[-1] - r.walk.walk_times[0])
            h = heard_stats([dataclasses.asdict(e) for e in timeline], walk_s)
            dropped = ", ".join(f"{n} {k}" for k, n in h["dropped"].items()) or "0"
            out.append(f"| {r.walk.name} | {h['utterances_per_min']} | {h['heard_in_full']}/{h['cues']} | "
                       f"{h['cut']} | {dropped} | {h['ahead_to_reached_s_min']} / "
                       f"{h['ahead_to_reached_s_median']} |")
    return "\n".join(out)


def matcher_id() -> str:
    """Which matcher produced the numbers: FlowParams defaults, a hash of match/*.py and
    *.c, and whether the compiled step ran (its answers are the numpy step's)."""
    from intoer_app.match import kernel
    from intoer_app.match.params import FlowParams

    h = hashlib.sha256()
    match = REPO / "intoer_app" / "match"
    for f in sorted([*match.glob("*.py"), *match.glob("*.c")]):
        h.update(f.read_bytes())
    step = "compiled" if kernel.available() else "numpy"
    return f"`{FlowParams()!r}`, sources of `intoer_app/match/` sha256 {h.hexdigest()[:12]}, {step} step"


def matcher_table(results: list[WalkResult]) -> str:
    out = ["| walk | longest run of rejections while truly on route | truly-off frames matched with "
           "confidence >= position_confidence | precision of matches with confidence >= 0.5 / 0.7 / 0.9 "
           "| wrong positions on the route: frames from the truth, median / most (how many 6 or more) |",
           "|---|---|---|---|---|"]
    for r in results:
        s = r.scores
        pa = s["matcher_precision_at"]
        off = np.asarray(s["wrong_by"])
        far = (f"{np.median(off):g} / {off.max():g} ({int((off >= 6).sum())} of {off.size})"
               if off.size else "–")
        out.append(f"| {r.walk.name} | {s['matcher_reject_run_on']} | {s['matcher_matched_off'][0]} of "
                   f"{s['matcher_matched_off'][1]} | " + " / ".join(_pct(pa[k]) for k in (0.5, 0.7, 0.9))
                   + f" | {far} |")
    return "\n".join(out)


def summary_table(results: list[WalkResult]) -> str:
    """Per protocol, over the datasets: mean F1 and the worst walk, tuning set apart."""
    rows = ["| protocol | tuning set (gp_day) F1 | report-only F1 (gp_night / corridor / nordland) | walks meeting every target |",
            "|---|---|---|---|"]
    protos = list(dict.fromkeys(r.walk.protocol for r in results))
    for pr in protos:
        sel = [r for r in results if r.walk.protocol == pr]
        tune = [f"{r.scores['matcher_f1']:.3f}" for r in sel if r.walk.tune]
        rep = {r.walk.dataset: [] for r in sel if not r.walk.tune}
        for r in sel:
            if not r.walk.tune:
                rep[r.walk.dataset].append(f"{r.scores['matcher_f1']:.3f}")
        met = sum(1 for r in sel if not meets(r))
        rows.append(f"| {pr} | {', '.join(tune) or '–'} | "
                    f"{' / '.join(', '.join(v) for v in rep.values()) or '–'} | {met}/{len(sel)} |")
    return "\n".join(rows)


def write_docs(results, tab, tot, settings, sw) -> None:
    """``docs/honest_walks.md``: the page around the numbers (text in honest_doc.md.in)."""
    from datetime import date

    tmpl = (REPO / "benchmarks" / "honest_doc.md.in").read_text(encoding="utf-8")
    page = tmpl.format(date=date.today().isoformat(), matcher=matcher_id(),
                       summary=summary_table(results), targets=targets_table(results),
                       details=tab, matcher_table=matcher_table(results),
                       totals=(f"position claims {_pct(tot['position'])}, landmark cues {_pct(tot['landmark'])}, "
                               f"off route within {TARGET_OFF} f: {tot['off_within'][0]}/{tot['off_within'][1]}, "
                               f"back on route within {TARGET_BACK} f: {tot['back_within'][0]}/"
                               f"{tot['back_within'][1]}, false off route: {tot['false_off']}"))
    (REPO / "docs" / "honest_walks.md").write_text(page, encoding="utf-8")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.exit(main())
