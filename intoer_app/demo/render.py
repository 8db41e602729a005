"""A tiny painter's-algorithm renderer for textured planar rectangles.

The demo street is built from flat pieces (façades, ground, trees, poles); a planar
piece seen by a pinhole camera is exactly a homography of its texture, so one
``cv2.warpPerspective`` per piece renders it with correct perspective. Pieces are drawn
back to front; textures carry premultiplied alpha so soft edges composite cleanly.
Long pieces are split by depth and sampled from a mip pyramid, so distant façades are
not aliased noise (which would differ between the two traverses for no real reason).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

NEAR_M = 0.35
FAR_M = 110.0


@dataclass(frozen=True)
class Camera:
    """Pinhole camera intrinsics; ``hfov_deg`` is the horizontal field of view."""

    width: int = 320
    height: int = 240
    hfov_deg: float = 70.0

    @property
    def focal(self) -> float:
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2)


@dataclass(frozen=True)
class Pose:
    """Camera position in street coordinates: ``s`` along the street (forward), ``y`` to
    the right, ``h`` height above ground (metres); ``yaw`` (right positive) and
    ``pitch`` (down positive) in radians."""

    s: float
    y: float = 0.0
    h: float = 1.4
    yaw: float = 0.0
    pitch: float = 0.0


@dataclass(frozen=True)
class Plane:
    """A textured rectangle: texel (u, v) of level 0 sits at ``origin + u*u_vec + v*v_vec``
    (world metres). ``levels`` is a mip pyramid of premultiplied BGRA textures."""

    origin: tuple[float, float, float]
    u_vec: tuple[float, float, float]
    v_vec: tuple[float, float, float]
    levels: tuple[np.ndarray, ...]
    texel_m: float

    @property
    def size(self) -> tuple[int, int]:
        h, w = self.levels[0].shape[:2]
        return w, h


def make_plane(origin, u_dir, v_dir, texture_bgra: np.ndarray, texel_m: float, n_levels: int = 5) -> Plane:
    """Plane from a straight (non-premultiplied) BGRA texture and unit axis directions."""
    tex = premultiply(texture_bgra)
    levels = [tex]
    for _ in range(n_levels - 1):
        if min(levels[-1].shape[:2]) < 8:
            break
        levels.append(cv2.pyrDown(levels[-1]))
    u = tuple(float(c) * texel_m for c in u_dir)
    v = tuple(float(c) * texel_m for c in v_dir)
    return Plane(tuple(map(float, origin)), u, v, tuple(levels), texel_m)


def premultiply(bgra: np.ndarray) -> np.ndarray:
    """Colour times alpha, so bilinear sampling at transparent edges does not bleed black."""
    a = bgra[..., 3]
    factor = cv2.merge([a, a, a, np.full_like(a, 255)])
    return cv2.multiply(bgra, factor, scale=1.0 / 255.0)


def _basis(pose: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cy, sy = math.cos(pose.yaw), math.sin(pose.yaw)
    cp, sp = math.cos(pose.pitch), math.sin(pose.pitch)
    fwd = np.array([cy, sy, 0.0])
    right = np.array([-sy, cy, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    fwd_p = fwd * cp - up * sp
    up_p = up * cp + fwd * sp
    return right, up_p, fwd_p


class View:
    """One frame being painted: camera basis, canvas, and plane drawing."""

    def __init__(self, cam: Camera, pose: Pose, haze_bgr: tuple[int, int, int], haze_m: float) -> None:
        self.cam, self.pose = cam, pose
        self.right, self.up, self.fwd = _basis(pose)
        self.eye = np.array([pose.s, pose.y, pose.h])
        self.f = cam.focal
        self.cx, self.cy = cam.width / 2.0, cam.height / 2.0
        self.canvas = np.zeros((cam.height, cam.width, 3), np.uint8)
        self.haze = tuple(float(c) for c in haze_bgr)
        self.haze_m = haze_m

    def to_cam(self, p: np.ndarray) -> np.ndarray:
        d = p - self.eye
        return np.array([d @ self.right, -(d @ self.up), d @ self.fwd])

    def draw(self, plane: Plane) -> None:
        """Paint ``plane`` over the canvas (caller orders planes back to front)."""
        o = np.array(plane.origin)
        u = np.array(plane.u_vec)
        v = np.array(plane.v_vec)
        w, h = plane.size
        oc = self.to_cam(o)
        uc = self.to_cam(o + u) - oc
        vc = self.to_cam(o + v) - oc
        lo, hi = 0.0, float(w)
        # depth is linear in u along each horizontal edge: keep the part in front of NEAR_M
        for z0 in (oc[2], oc[2] + h * vc[2]):
            lo, hi = _clip_linear(z0, uc[2], NEAR_M, FAR_M, lo, hi)
        if hi - lo < 1.0:
            return
        zmid = oc[2] + 0.5 * h * vc[2]
        d_base = self.f * plane.texel_m  # depth where one texel covers one pixel
        for a, b, level in _depth_segments(zmid, uc[2], d_base, lo, hi, len(plane.levels)):
            self._draw_segment(plane, oc, uc, vc, a, b, level)

    def _draw_segment(self, plane, oc, uc, vc, a, b, level) -> None:
        tex = plane.levels[level]
        scale = 2.0**level
        tw = tex.shape[1]
        h0 = plane.size[1]
        c0 = max(0, int(math.floor(a / scale)) - 1)
        c1 = min(tw, int(math.ceil(b / scale)) + 2)
        if c1 - c0 < 2:
            return
        # crop corners in level-0 texels, u clamped to the clipped range (never behind the eye)
        ua = min(max(c0 * scale, a - 0.5 * scale), b + 0.5 * scale)
        ub = min(max(c1 * scale, a - 0.5 * scale), b + 0.5 * scale)
        uu = np.array([ua, ub, ub, ua])
        vv = np.array([0.0, 0.0, h0, h0])
        pc = oc[None, :] + uu[:, None] * uc[None, :] + vv[:, None] * vc[None, :]
        dst = np.empty((4, 2), np.float32)
        dst[:, 0] = self.cx + self.f * pc[:, 0] / pc[:, 2]
        dst[:, 1] = self.cy + self.f * pc[:, 1] / pc[:, 2]
        x0 = max(0, int(math.floor(dst[:, 0].min())))
        y0 = max(0, int(math.floor(dst[:, 1].min())))
        x1 = min(self.cam.width, int(math.ceil(dst[:, 0].max())) + 1)
        y1 = min(self.cam.height, int(math.ceil(dst[:, 1].max())) + 1)
        if x1 <= x0 or y1 <= y0:
            return
        src = np.stack([uu / scale - c0, vv / scale], axis=1).astype(np.float32)
        dst[:, 0] -= x0
        dst[:, 1] -= y0
        m = cv2.getPerspectiveTransform(src, dst)
        patch = cv2.warpPerspective(
            tex[:, c0:c1], m, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0),
        )
        # premultiplied "over" in uint8 with OpenCV's saturating SIMD arithmetic
        a = patch[..., 3]
        a3 = cv2.merge([a, a, a])
        color = cv2.cvtColor(patch, cv2.COLOR_BGRA2BGR)
        if self.haze_m > 0:
            # haze at the segment's mean depth: a segment spans one depth octave, so the
            # steps between segments stay within a few grey levels
            t = 1.0 - math.exp(-float(np.mean(pc[:, 2])) / self.haze_m)
            haze = tuple(float(c) * t / 255.0 for c in self.haze)
            color = cv2.addWeighted(color, 1.0 - t, cv2.multiply(a3, haze), 1.0, 0.0)
        roi = self.canvas[y0:y1, x0:x1]
        self.canvas[y0:y1, x0:x1] = cv2.add(cv2.multiply(roi, 255 - a3, scale=1.0 / 255.0), color)

    def result(self) -> np.ndarray:
        return self.canvas


def _clip_linear(z0: float, dz: float, near: float, far: float, lo: float, hi: float) -> tuple[float, float]:
    """Restrict [lo, hi] to the u where near <= z0 + dz*u <= far."""
    if abs(dz) < 1e-12:
        return (lo, hi) if near <= z0 <= far else (0.0, -1.0)
    a, b = (near - z0) / dz, (far - z0) / dz
    if dz < 0:
        a, b = b, a
    return max(lo, a), min(hi, b)


def _depth_segments(z0, dz, d_base, lo, hi, n_levels):
    """Split [lo, hi] where the mip level (depth doubling) changes."""

    def level(z: float) -> int:
        return int(min(max(math.floor(math.log2(max(z, 1e-6) / d_base) + 0.5), 0), n_levels - 1))

    za, zb = z0 + dz * lo, z0 + dz * hi
    la, lb = level(za), level(zb)
    if la == lb or abs(dz) < 1e-12:
        return [(lo, hi, level(0.5 * (za + zb)))]
    step = 1 if lb > la else -1
    cuts = [lo]
    for k in range(la, lb, step):
        edge = k + 1 if step > 0 else k
        z_cut = d_base * 2.0 ** (edge - 0.5)
        cuts.append((z_cut - z0) / dz)
    cuts.append(hi)
    out = []
    lv = la
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a > 1e-6:
            out.append((a, b, lv))
        lv += step
    return out
