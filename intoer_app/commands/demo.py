"""`intoer demo`: record a route and navigate it end to end, with no camera or dataset.

By default it uses the project's own deterministic synthetic street walk (the project
may not ship third-party images); with ``--db/--query`` it runs the same steps on real
image folders such as those in ``../shared/datasets``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import shutil
from pathlib import Path

from intoer_app.capture.camera import frames
from intoer_app.capture.replay import ImageFolderCamera
from intoer_app.commands.common import (add_config_flag, add_match_flags, add_model_flag,
                                        match_params, policy_settings, settings_table)
from intoer_app.embed.embedder import Embedder
from intoer_app.evaluation.heard import heard_stats
from intoer_app.errors import ConfigError
from intoer_app.nav.assemble import build_pipeline
from intoer_app.nav.walk import run_walk
from intoer_app.route.landmarks import read_landmarks
from intoer_app.route.recorder import record_route
from intoer_app.route.store import remove_route_file
from intoer_app.speak.cue import CueKind

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="record + navigate a walk end to end and write cues.wav",
                       description="Record the first traverse, navigate the second, and write "
                                   "DIR/cues.wav, DIR/timeline.csv and DIR/summary.json. Without "
                                   "--db/--query it uses the built-in synthetic street walk.")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--db", type=Path, default=None, help="image folder of the recorded walk")
    p.add_argument("--query", type=Path, default=None, help="image folder of the later walk")
    p.add_argument("--gt", type=Path, default=None,
                   help="ground truth CSV query_index,db_index_lo,db_index_hi (-1 = off route)")
    p.add_argument("--landmarks", type=Path, default=None, help="landmarks file for --db")
    p.add_argument("--fps", type=float, default=None, help="frame rate of the image folders (default: walk's own, or 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the synthetic walk")
    add_match_flags(p)
    add_model_flag(p)
    add_config_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    summary = run_demo(args)
    print(summary_table(summary))
    return 0


def summary_table(summary: dict) -> str:
    """A few lines a person reads at the end of the demo (the JSON is in summary.json)."""
    h = summary["heard"]
    lines = [f"demo: {summary['source']}: route {summary['route_frames']} frames, "
             f"walk {summary['frames']} frames, {summary['matched']} given a position"]
    if "precision" in summary:
        lines.append(f"  precision {summary['precision']:.3f}  recall {summary['recall']:.3f}  "
                     f"F1 {summary['f1']:.3f}  off-route frames caught "
                     f"{summary['off_route_frames_caught']}/{summary['off_route_frames_true']}")
    dropped = ", ".join(f"{n} {why}" for why, n in h["dropped"].items()) or "none"
    lines.append(f"  heard: {h['utterances']} utterances ({h['utterances_per_min']}/min), "
                 f"{h['heard_in_full']} of {h['cues']} cues in full, {h['cut']} cut, "
                 f"dropped: {dropped}")
    lines.append("  time     cue               status     text")
    for r in summary["timeline"]:
        lines.append(f"  {r['time_s']:>7.2f}  {r['cue']:<16}  {r['status']:<9}  {r['text']}")
    o = summary["outputs"]
    lines.append(f"  wrote {o['wav']}, {o['timeline']}, {Path(o['wav']).with_name('summary.json')}")
    return "\n".join(lines)


def _prepare_inputs(args: argparse.Namespace) -> tuple[Path, Path, Path | None, Path | None, float, str]:
    out: Path = args.out
    if args.db or args.query:
        if not (args.db and args.query):
            raise ConfigError("demo: --db and --query go together")
        return args.db, args.query, args.gt, args.landmarks, args.fps or 2.0, f"folders {args.db.name}"
    from intoer_app.demo.synthetic import generate_walk
    walk = generate_walk(seed=args.seed)
    frames_dir = out / "frames"
    if frames_dir.exists():
        shutil.rmtree(frames_dir)
    db_dir, q_dir = walk.write_folders(frames_dir)
    gt = out / "ground_truth.csv"
    walk.write_gt_csv(gt)
    lm = walk.write_landmarks_csv(out / "landmarks.txt")
    return db_dir, q_dir, gt, lm, args.fps or walk.fps, f"synthetic(seed={args.seed})"


def run_demo(args: argparse.Namespace) -> dict:
    from intoer_app.commands.audio import wav_audio
    from intoer_app.evaluation.metrics import evaluate, load_gt

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    table = settings_table(args)
    db_dir, q_dir, gt_path, lm_path, fps, source = _prepare_inputs(args)
    embedder = Embedder(args.model_dir)
    route_path = out / "route.sqlite"
    remove_route_file(route_path)
    landmarks = read_landmarks(lm_path) if lm_path else []
    # The route's name is what "Navigation started. Route ..." says.
    name = db_dir.name if args.db else "demo street"
    rec = record_route(frames(ImageFolderCamera(db_dir, fps=fps)), embedder, route_path,
                       camera=f"folder:{db_dir}", landmarks=landmarks, name=name)
    pipe = build_pipeline(route_path, matcher=args.matcher, params=match_params(args, table),
                          policy=policy_settings(args, table), embedder=embedder)
    with wav_audio(out, table) as audio:
        walk = run_walk(frames(ImageFolderCamera(q_dir, fps=fps)), pipe.core, say=audio.say)
    pred = walk.predicted_indices()
    timeline = [dataclasses.asdict(e) for e in sorted(audio.timeline, key=lambda e: e.time_s)]
    walk_s = walk.steps[-1].timestamp - walk.steps[0].timestamp if walk.steps else 0.0
    summary: dict = {
        "source": source, "route_frames": rec["frames"], "frames": len(pred),
        "matched": sum(p >= 0 for p in pred), "off_route_frames_detected": sum(p < 0 for p in pred),
        "cues": [{"time": round(c.time, 2), "kind": c.kind.value, "text": c.text} for c in walk.cues],
        "timeline": timeline, "heard": heard_stats(timeline, walk_s),
        "off_route_announced": any(c.kind == CueKind.OFF_ROUTE for c in walk.cues),
        "outputs": {"wav": str(out / "cues.wav"), "timeline": str(out / "timeline.csv"),
                    "route": str(route_path)},
    }
    if gt_path:
        m = evaluate(pred, load_gt(gt_path))
        gt = load_gt(gt_path)
        summary.update({k: m[k] for k in ("precision", "recall", "f1")})
        summary["off_route_frames_true"] = int((~gt.has_match).sum())
        summary["off_route_frames_caught"] = int(sum(
            1 for p, h in zip(pred, gt.has_match) if p < 0 and not h))
    (out / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return summary
