"""`intoer replay SESSION`: re-run navigation on a recorded session, deterministically.

The session's manifest names the route file, the model and every setting the live run
used; the same frames, events and settings go through the same core, and the result is
compared row by row with what the live run wrote: the positions, the cues the policy
issued, and what the user heard (``heard.csv``: each cue played, cut or dropped, at what
time), the replay's cues being rendered by the same audio engine on the frames' clock.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from intoer_app.capture.session import (CUES_HEADER, POSITIONS_HEADER, cue_row, position_row,
                                        read_csv_rows, write_csv)
from intoer_app.capture.session_camera import SessionCamera
from intoer_app.errors import CaptureError, ModelError


HEARD_TOLERANCE_S = 0.5  # a cue is offered to live audio one embed+match after its frame


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="replay a recorded session through the navigation core",
                       description="Run the navigation core on a session folder written by "
                                   "`intoer navigate --session-out` and check that it gives the "
                                   "same cues and positions as the live run.")
    p.add_argument("session", type=Path, help="session folder (with manifest.json)")
    p.add_argument("--out", type=Path, default=None,
                   help="folder for the replay's cues.csv, positions.csv and replay.json")
    p.add_argument("--route", type=Path, default=None,
                   help="route file (default: the one named in the session manifest)")
    p.add_argument("--model-dir", type=Path, default=None,
                   help="model folder (default: the bundled one; must match the session's model)")
    p.add_argument("--paced", action="store_true", help="replay at the recorded rate")
    p.add_argument("--time-tolerance", type=float, default=HEARD_TOLERANCE_S, metavar="S",
                   help="how far (s) a heard cue's time may differ from the live run's "
                        f"(live audio starts a cue when the CPU got to it; default {HEARD_TOLERANCE_S})")
    p.set_defaults(func=run)


def resolve_route(session: Path, manifest: dict, override: Path | None) -> Path:
    """The route the live run navigated: ``--route``, else the manifest's ``route_file``
    (absolute; older sessions hold it as typed, relative to the live run's working
    folder), else ``route_file_relative`` to the session folder (session and routes
    moved together), else a file of that name inside the session folder."""
    if override is not None:
        return override
    mpath = session / "manifest.json"
    name = manifest.get("route_file")
    if not name:
        raise CaptureError(f"{mpath}: no route_file; pass --route")
    tried = [Path(name)]
    if manifest.get("route_file_relative"):
        tried.append(session / manifest["route_file_relative"])
    tried.append(session / Path(name).name)
    for path in tried:
        if path.is_file():
            return path
    raise CaptureError(f"{mpath}: route_file {name!r} not found (looked at "
                       f"{', '.join(str(p) for p in tried)}); pass --route")


def _stored(cls, section: str, settings: dict, session: Path):
    """A settings dataclass from the manifest, through the same validation as TOML."""
    from intoer_app.config import build

    table = settings.get(section, {})
    if not isinstance(table, dict):
        raise CaptureError(f"{session / 'manifest.json'}: settings.{section} is not an object")
    return build(cls, section, {section: table}, source=f"{session / 'manifest.json'} settings")


def build_core(session: Path, manifest: dict, route: Path | None = None,
               model_dir: Path | None = None):
    """The navigation core exactly as the live run configured it (from the manifest)."""
    from intoer_app.match.params import FlowParams
    from intoer_app.nav.assemble import build_pipeline
    from intoer_app.nav.policy import PolicySettings

    mpath = session / "manifest.json"
    settings = manifest.get("settings", {})
    spacing = settings.get("frame_spacing_m")
    if spacing is not None and (isinstance(spacing, bool) or not isinstance(spacing, (int, float))):
        raise CaptureError(f"{mpath}: settings.frame_spacing_m is {spacing!r}, not a number")
    for key in ("model_dir", "matcher"):
        if settings.get(key) is not None and not isinstance(settings[key], str):
            raise CaptureError(f"{mpath}: settings.{key} is {settings[key]!r}, not text")
    model_dir = model_dir or (Path(settings["model_dir"]) if settings.get("model_dir") else None)
    pipe = build_pipeline(resolve_route(session, manifest, route), model_dir=model_dir,
                          matcher=settings.get("matcher", "online"),
                          params=_stored(FlowParams, "match", settings, session),
                          policy=_stored(PolicySettings, "policy", settings, session),
                          frame_spacing_m=spacing)
    want = manifest.get("model_manifest_sha256")
    if want and want != pipe.embedder.manifest_sha256:
        raise ModelError(f"{session}: recorded with model {want[:12]}, but the model in use is "
                         f"{pipe.embedder.manifest_sha256[:12]}; pass --model-dir")
    return pipe.core


def compare(session: Path, cue_rows: list[list[str]], pos_rows: list[list[str]]) -> dict:
    """Row-by-row comparison with the live run's cues.csv/positions.csv."""
    result = {}
    for name, rows in (("cues", cue_rows), ("positions", pos_rows)):
        live = read_csv_rows(session / f"{name}.csv")
        diff = next((i for i, (a, b) in enumerate(zip(live, rows)) if a != b), None)
        if diff is None and len(live) != len(rows):
            diff = min(len(live), len(rows))
        result[name] = {"live": len(live), "replay": len(rows), "identical": diff is None,
                        "first_difference": diff}
    return result


def render_heard(cues, settings: dict, out: Path) -> list[dict]:
    """What the user would have heard of ``cues``: the audio engine on the cues' clock,
    with the live run's audio settings, into ``out`` (cues.wav + timeline.csv)."""
    from intoer_app.speak.engine import wav_engine
    from intoer_app.speak.settings import AudioSettings
    from intoer_app.speak.sinks import read_timeline

    engine = wav_engine(out, AudioSettings(**settings.get("audio", {})))
    engine.say_all(cues)  # in the order the live engine got them (not re-sorted by time)
    engine.close()
    return read_timeline(out / "timeline.csv")  # formatted as heard.csv was


def compare_heard(session: Path, replay: list[dict], tolerance_s: float) -> dict:
    """Same cues heard (kind, text, played/preempted/dropped) at times within tolerance."""
    from intoer_app.speak.sinks import read_timeline

    path = session / "heard.csv"
    if not path.exists():
        return {"live": 0, "replay": len(replay), "identical": None,
                "first_difference": None, "note": "session has no heard.csv (older session)"}
    live = read_timeline(path)

    def same(a: dict, b: dict) -> bool:
        return (a["cue"], a["text"], a["status"]) == (b["cue"], b["text"], b["status"]) \
            and abs(float(a["time_s"]) - float(b["time_s"])) <= tolerance_s
    diff = next((i for i, (a, b) in enumerate(zip(live, replay)) if not same(a, b)), None)
    if diff is None and len(live) != len(replay):
        diff = min(len(live), len(replay))
    out = {"live": len(live), "replay": len(replay), "identical": diff is None,
           "first_difference": diff}
    if diff is not None:
        def show(rows: list[dict]) -> str | None:
            r = rows[diff] if diff < len(rows) else None
            return None if r is None else f"{r['time_s']} {r['cue']} {r['status']} {r['text']!r}"
        out["live_row"], out["replay_row"] = show(live), show(replay)
    return out


def run(args: argparse.Namespace) -> int:
    from intoer_app.nav.realtime import replay_session

    camera = SessionCamera(args.session, paced=args.paced)
    manifest = camera.manifest
    if manifest.get("kind") != "navigate" and args.route is None:
        raise CaptureError(f"{args.session}: a {manifest.get('kind')} session has no route to "
                           "navigate; pass --route")
    core = build_core(args.session, manifest, args.route, args.model_dir)
    log = replay_session(camera, core)
    cue_rows = [cue_row(c) for c in log.cues]
    pos_rows = [position_row(seq, m) for seq, m in log.positions]
    result = {"session": str(args.session), "frames": log.frames, "cues": len(cue_rows),
              "compare": compare(args.session, cue_rows, pos_rows)}
    with tempfile.TemporaryDirectory(prefix="intoer-replay-") as tmp:
        audio_out = args.out if args.out is not None else Path(tmp)
        heard = render_heard(log.cues, manifest.get("settings", {}), audio_out)
        result["compare"]["heard"] = compare_heard(args.session, heard, args.time_tolerance)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        write_csv(args.out / "cues.csv", CUES_HEADER, cue_rows)
        write_csv(args.out / "positions.csv", POSITIONS_HEADER, pos_rows)
        (args.out / "replay.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result))
    same = all(v["identical"] for v in result["compare"].values() if v["live"])
    return 0 if same else 1
