"""The embedded default walk: a route and a repeat walk along one synthetic street.

A fresh install has no camera and no dataset, and the project ships no third-party
images, so ``intoer demo`` walks a street this module draws itself. The repeat walk is
what makes the demo worth watching: other light (low sun, shadows, warm cast, darker),
a shifted viewpoint (another lateral line, camera height, pitch and field of view),
changing pace (slow, a stop, fast) and a detour down one side street and back up the
next, whose frames have no match on the route. Ground truth follows from the camera
positions; the tolerance (±2 route frames) is the Gardens Point convention.

Everything is a pure function of the seed: the same seed gives identical bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from intoer_app.demo.render import Camera, Pose
from intoer_app.demo.street import RESIDENTIAL, Lighting, build_street, light_street, render_frame
from intoer_app.errors import ConfigError

ROUTE_LIGHT = Lighting()
QUERY_LIGHT = Lighting(
    sky_top=(215, 160, 105), sky_bottom=(170, 200, 235), haze_bgr=(170, 195, 225),
    haze_m=200.0, clouds=2, sun=True,
)
DETOUR_LIGHT = Lighting(
    sky_top=(215, 160, 105), sky_bottom=(170, 200, 235), haze_bgr=(170, 195, 225),
    haze_m=200.0, clouds=2, sun=True, sun_elevation_deg=30.0,
)


@dataclass(frozen=True)
class WalkPlan:
    """Where the repeat walk changes pace and leaves the route, as fractions of the
    route length; speeds are multiples of the recording pace."""

    slow: tuple[float, float] = (0.16, 0.32)
    slow_speed: float = 0.55
    stop_at: float = 0.32
    stop_frames: int = 5
    detour_from: float = 0.45  # side street where the walker leaves the route
    detour_to: float = 0.62  # side street where the walker comes back
    detour_frames: int = 14
    fast: tuple[float, float] = (0.64, 0.82)
    fast_speed: float = 1.6


@dataclass(frozen=True)
class RepeatLook:
    """How the repeat walk's camera differs from the recording's (route: 70 deg field of
    view, 1.40 m high, pitched 0.04 rad down, on the line y = 0)."""

    hfov_deg: float = 68.0
    height_m: float = 1.48
    pitch: float = 0.055
    lateral_m: float = 0.3  # mean sideways offset, toward the façade (+-0.15 m drift)
    yaw_sway: float = 0.02  # radians of body sway (chest camera)
    sun: bool = True  # low sun with shadows instead of overcast
    grade: bool = True  # darker, gamma, warm cast, more sensor noise


@dataclass
class SyntheticWalk:
    """Two traverses of one street plus ground truth.

    ``gt[q]`` is the inclusive (lo, hi) range of route frames that match query frame
    ``q``, or (-1, -1) while the walker is off the route. ``landmarks`` are
    (route frame index, kind, label). ``route_s`` / ``query_s`` are the camera
    positions along the street in metres (``nan`` on the detour), kept for plots.
    """

    route_frames: list[np.ndarray]
    query_frames: list[np.ndarray]
    gt: list[tuple[int, int]]
    landmarks: list[tuple[int, str, str]]
    fps: float
    route_s: list[float] = field(default_factory=list)
    query_s: list[float] = field(default_factory=list)
    seed: int = 0

    @property
    def detour(self) -> tuple[int, int]:
        """First and last query index of the off-route stretch."""
        off = [i for i, g in enumerate(self.gt) if g[0] < 0]
        return (off[0], off[-1]) if off else (-1, -1)

    def write_gt_csv(self, path: str | Path) -> Path:
        """``query_index,db_index_lo,db_index_hi`` rows, as in shared/datasets."""
        return _write_csv(path, ["query_index", "db_index_lo", "db_index_hi"],
                          ([q, lo, hi] for q, (lo, hi) in enumerate(self.gt)))

    def write_landmarks_csv(self, path: str | Path) -> Path:
        """``frame_index,kind,label`` rows for the route's landmarks."""
        return _write_csv(path, ["frame_index", "kind", "label"], self.landmarks)

    def write_folders(self, out_dir: str | Path, ext: str = ".png") -> tuple[Path, Path]:
        """Write the traverses as ``out_dir/route/`` and ``out_dir/query/`` image folders
        (zero-padded names, so sorted order is walk order; PNG is lossless) and return
        the two folders. Ground truth and landmarks have their own writers."""
        out = Path(out_dir)
        dirs = (out / "route", out / "query")
        for folder, frames in zip(dirs, (self.route_frames, self.query_frames)):
            folder.mkdir(parents=True, exist_ok=True)
            for i, img in enumerate(frames):
                path = folder / f"{i:05d}{ext}"
                if not cv2.imwrite(str(path), img):
                    raise OSError(f"{path}: could not write image")
        return dirs


def query_positions(n_route: int, step_m: float, plan: WalkPlan) -> list[float]:
    """Camera position (metres along the street) of every repeat-walk frame; ``nan``
    marks a frame on the detour. Pure function of the plan."""
    length = (n_route - 1) * step_m
    out: list[float] = []
    s = 0.0

    def walk_to(target: float, speed: float) -> None:
        nonlocal s
        while s < target - 1e-9:
            out.append(s)
            s += step_m * speed

    walk_to(plan.slow[0] * length, 1.0)
    walk_to(plan.slow[1] * length, plan.slow_speed)
    s = max(s, plan.stop_at * length)
    out.extend([s] * plan.stop_frames)
    walk_to(plan.detour_from * length, 1.0)
    out.extend([math.nan] * plan.detour_frames)
    s = plan.detour_to * length
    walk_to(plan.fast[0] * length, 1.0)
    walk_to(plan.fast[1] * length, plan.fast_speed)
    walk_to(length, 1.0)
    out.append(length)
    return out


def ground_truth(query_s: list[float], n_route: int, step_m: float, tolerance: int) -> list[tuple[int, int]]:
    """Inclusive route-index range within ``tolerance`` frames of each query position."""
    gt = []
    for s in query_s:
        if math.isnan(s):
            gt.append((-1, -1))
        else:
            c = int(round(s / step_m))
            gt.append((max(0, c - tolerance), min(n_route - 1, c + tolerance)))
    return gt


def _gaps(length: float, plan: WalkPlan, route_len: float) -> list[tuple[float, float]]:
    """Side streets: the two the detour uses, and one more so gaps are not a giveaway."""
    width = min(9.0, 0.12 * route_len)
    centres = [plan.detour_from * route_len, plan.detour_to * route_len, 0.9 * route_len]
    return [(c - width / 2, c + width / 2) for c in centres if c + width < length]


def generate_walk(
    seed: int = 0,
    n_route: int = 120,
    *,
    step_m: float = 1.25,
    fps: float = 1.0,
    width: int = 320,
    height: int = 240,
    tolerance: int = 2,
    plan: WalkPlan = WalkPlan(),
    look: RepeatLook = RepeatLook(),
) -> SyntheticWalk:
    """Render the route (``n_route`` frames, one every ``step_m`` metres) and the repeat
    walk with its detour. Deterministic in all arguments."""
    if n_route < 30:
        raise ConfigError(f"synthetic walk: n_route={n_route}, the walk needs at least 30 route frames")
    rng = np.random.default_rng(seed)
    route_len = (n_route - 1) * step_m
    length = route_len + 70.0
    gaps = _gaps(length, plan, route_len)
    street = build_street(rng, length, gaps, "shops")
    detour_len = plan.detour_frames * step_m + 80.0
    side = build_street(rng, detour_len, [], "homes", RESIDENTIAL)

    route_cam = Camera(width, height, 70.0)
    query_cam = Camera(width, height, look.hfov_deg)
    lit_route = light_street(street, ROUTE_LIGHT, "route")
    lit_query = light_street(street, QUERY_LIGHT if look.sun else ROUTE_LIGHT, "query")
    lit_side = light_street(side, DETOUR_LIGHT if look.sun else ROUTE_LIGHT, "query")
    sky_rng = np.random.default_rng([seed, 1])

    route_s = [i * step_m for i in range(n_route)]
    route_frames = []
    sensor = _Sensor(np.random.default_rng([seed, 2]), (height, width, 3))
    for i, s in enumerate(route_s):
        pose = Pose(s, 0.0, 1.40, 0.015 * math.sin(i * 0.7), 0.04 + 0.01 * math.sin(i * 0.45))
        img = render_frame(lit_route, route_cam, pose, sky_rng)
        route_frames.append(sensor.plain(img))

    query_s = query_positions(n_route, step_m, plan)
    query_frames = []
    sky_rng = np.random.default_rng([seed, 3])
    jitter = np.random.default_rng([seed, 4])
    detour_k = 0
    prev = None
    for q, s in enumerate(query_s):
        yaw = look.yaw_sway * math.sin(q * 0.9) + float(jitter.normal(0, 0.005))
        pitch = look.pitch + 0.015 * math.sin(q * 0.37)
        if math.isnan(s):
            pose = Pose(4.0 + detour_k * step_m, 0.4, look.height_m, yaw, pitch)
            img = render_frame(lit_side, query_cam, pose, sky_rng)
            detour_k += 1
        else:
            lateral = look.lateral_m + 0.15 * math.sin(2 * math.pi * s / 40.0)
            img = render_frame(lit_query, query_cam, Pose(s, lateral, look.height_m, yaw, pitch), sky_rng)
        speed = 0.0 if prev is None or math.isnan(s) or math.isnan(prev) else (s - prev) / step_m
        prev = s
        img = sensor.graded(img, blur=speed > 1.2) if look.grade else sensor.plain(img)
        query_frames.append(img)

    landmarks = []
    for s, kind, label in street.landmarks:
        i = int(round(s / step_m))
        if 0 <= i < n_route:
            landmarks.append((i, kind, label))
    landmarks = _thin_doors(landmarks, min_gap=8)
    return SyntheticWalk(
        route_frames=route_frames, query_frames=query_frames,
        gt=ground_truth(query_s, n_route, step_m, tolerance), landmarks=landmarks,
        fps=fps, route_s=route_s, query_s=query_s, seed=seed,
    )


def _thin_doors(landmarks: list[tuple[int, str, str]], min_gap: int) -> list[tuple[int, str, str]]:
    """Keep crossings, and doors at least ``min_gap`` frames apart (a cue for every door
    would be noise to a listener)."""
    out, last_door = [], -(10**9)
    for i, kind, label in sorted(landmarks):
        if kind == "door":
            if i - last_door < min_gap:
                continue
            last_door = i
        out.append((i, kind, label))
    return out


class _Sensor:
    """Camera noise and the repeat walk's colour grade, cheap per frame: noise comes from
    a small seeded bank of fields (random offsets), the grade from a lookup table."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, int, int], bank: int = 4) -> None:
        self.rng = rng
        h, w, c = shape
        self.noise = rng.standard_normal((bank, h + h // 2, w + w // 2, c), dtype=np.float32)
        x = np.arange(256, dtype=np.float32) / 255.0
        # late afternoon: darker, gamma, warm cast (BGR gains)
        lut = np.stack([np.power(x, 1.25) * g for g in (0.74, 0.83, 0.94)], axis=-1) * 255.0
        self.lut = np.clip(lut + 0.5, 0, 255).astype(np.uint8)[None]  # (1, 256, 3)

    def _noise(self, h: int, w: int, sigma: float) -> np.ndarray:
        k = int(self.rng.integers(len(self.noise)))
        y, x = (int(v) for v in self.rng.integers(0, [h // 2 + 1, w // 2 + 1]))
        return self.noise[k, y : y + h, x : x + w] * sigma

    def plain(self, img: np.ndarray, sigma: float = 2.0) -> np.ndarray:
        h, w = img.shape[:2]
        return np.clip(img + self._noise(h, w, sigma), 0, 255).astype(np.uint8)

    def graded(self, img: np.ndarray, blur: bool, sigma: float = 3.0) -> np.ndarray:
        """Late-afternoon camera: darker, gamma, warm cast, more noise; motion blur when fast."""
        out = self.plain(cv2.LUT(img, self.lut), sigma)
        return cv2.blur(out, (5, 1)) if blur else out


def _write_csv(path: str | Path, header: list[str], rows) -> Path:
    from intoer_app.capture.session import write_csv

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_csv(path, header, rows)
    return path
