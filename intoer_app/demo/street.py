"""The demo street as geometry: façades, ground, side streets and street furniture.

``build_street`` draws every texture once from a seed (:class:`StreetTextures`);
``light_street`` turns them into renderable planes under one lighting (the route and
the repeat walk share the textures, so the place is the same and only light differs);
``render_frame`` paints one camera view. Street coordinates: ``s`` metres along the
street, ``y`` metres to the walker's right, ``z`` up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from intoer_app.demo import textures as tx
from intoer_app.demo.render import Camera, Plane, Pose, View, make_plane

FACADE_PPM = 32.0
GROUND_PPM = 16.0
PROP_PPM = 32.0
FACADE_H = 24.0
PROP_RANGE_M = 50.0


@dataclass(frozen=True)
class Layout:
    """Lateral positions (metres, right positive) of the street's long edges."""

    facade_right: float = 3.0
    kerb: float = -1.6
    road_far: float = -10.6
    facade_left: float = -13.6
    side_depth: float = 25.0


SHOPPING = Layout()
RESIDENTIAL = Layout(facade_right=3.2, kerb=-1.4, road_far=-7.4, facade_left=-10.0, side_depth=20.0)


@dataclass(frozen=True)
class Prop:
    """A billboard (tree, pole, car) standing at ``(s, y)``; ``where`` says which
    traverses see it ('both', 'route', 'query') so parked cars can come and go."""

    s: float
    y: float
    texture: np.ndarray
    width_m: float
    height_m: float
    where: str = "both"


@dataclass
class StreetTextures:
    """Everything drawn for one street, before lighting."""

    layout: Layout
    length_m: float
    gaps: list[tuple[float, float]]  # side-street mouths on the right, in s metres
    right: np.ndarray  # BGRA, columns along +s
    left: np.ndarray
    right_heights: np.ndarray  # building height (m) per right-façade column
    left_heights: np.ndarray
    ground: np.ndarray  # BGRA, columns along +s, rows along +y from facade_left
    end_wall: np.ndarray
    side_walls: list[tuple[float, np.ndarray]]  # (s of the wall, texture along +y)
    backdrops: list[tuple[float, np.ndarray]]  # (gap start s, texture along +s)
    props: list[Prop]
    landmarks: list[tuple[float, str, str]] = field(default_factory=list)  # (s, kind, label)
    _planes: dict = field(default_factory=dict, repr=False)  # lighting-independent planes, built once


@dataclass(frozen=True)
class Lighting:
    """How a traverse is lit: sky colours, haze, and whether the sun casts the opposite
    buildings' shadows across the road and up the right-hand façade."""

    sky_top: tuple[int, int, int] = (200, 170, 140)
    sky_bottom: tuple[int, int, int] = (235, 225, 215)
    haze_bgr: tuple[int, int, int] = (215, 210, 205)
    haze_m: float = 260.0
    clouds: int = 4
    sun: bool = False
    sun_elevation_deg: float = 38.0
    shade_bgr: tuple[float, float, float] = (0.72, 0.57, 0.47)  # shade relative to sunlit


@dataclass
class LitStreet:
    """Planes ready to render, in back-to-front order, plus the sky."""

    background: list[Plane]
    ground: Plane
    facades: list[Plane]
    props: list[tuple[float, float, Plane]]  # (s, y, plane)
    lighting: Lighting
    sky: np.ndarray | None = None


def build_street(rng: np.random.Generator, length_m: float, gaps: list[tuple[float, float]],
                 style: str = "shops", layout: Layout = SHOPPING) -> StreetTextures:
    """Draw a street ``length_m`` long with side streets opening on the right at ``gaps``."""
    # Right façade is seen facing +y: its viewer-left is +s, so draw mirrored and flip.
    rgaps = [(length_m - b, length_m - a) for a, b in gaps]
    right = tx.draw_facade(length_m, FACADE_H, FACADE_PPM, rng, rgaps, style)
    left = tx.draw_facade(length_m, FACADE_H, FACADE_PPM, rng, [], style)
    end = tx.draw_facade(layout.facade_right - layout.facade_left + 2, FACADE_H, FACADE_PPM, rng, [], "shops")
    side_walls, backdrops = [], []
    for a, b in gaps:
        wall = tx.draw_facade(layout.side_depth, FACADE_H, FACADE_PPM, rng, [], "homes")
        side_walls.append((b, wall.bgra()))
        back = tx.draw_facade(b - a, FACADE_H, FACADE_PPM, rng, [], "homes")
        backdrops.append((a, back.bgra(mirror=True)))
    ground = _ground(rng, length_m, gaps, layout)
    props = _props(rng, length_m, gaps, layout, style)
    landmarks = []
    for door in right.doors:
        s = length_m - door.x_m
        if not any(a - 1 <= s <= b + 1 for a, b in gaps):
            landmarks.append((s, "door", door.label))
    for k, (a, b) in enumerate(gaps):
        landmarks.append((a, "crossing", f"crossing at side street {k + 1}"))
    return StreetTextures(
        layout=layout, length_m=length_m, gaps=list(gaps),
        right=right.bgra(mirror=True), left=left.bgra(),
        right_heights=right.heights[::-1].copy(), left_heights=left.heights.copy(),
        ground=ground, end_wall=end.bgra(), side_walls=side_walls, backdrops=backdrops,
        props=props, landmarks=sorted(landmarks),
    )


def _ground(rng, length_m, gaps, lay: Layout) -> np.ndarray:
    ppm = GROUND_PPM
    y0, y1 = lay.facade_left, lay.facade_right + lay.side_depth
    w, h = int(length_m * ppm), int((y1 - y0) * ppm)

    def row(y: float) -> int:
        return int(round((y - y0) * ppm))

    def col(s: float) -> int:
        return int(round(s * ppm))

    img = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.uint8)
    # far sidewalk, road, kerb, near sidewalk
    img[: row(lay.road_far)] = (165, 170, 172)
    img[row(lay.road_far) : row(lay.kerb)] = (75, 78, 80)
    img[row(lay.kerb) : row(lay.kerb + 0.25)] = (190, 195, 195)
    img[row(lay.kerb + 0.25) : row(lay.facade_right)] = (150, 165, 185)
    alpha[: row(lay.facade_right)] = 255
    for a, b in gaps:  # the side street: asphalt running off to the right
        img[row(lay.kerb) : h, col(a) : col(b)] = (75, 78, 80)
        alpha[:, col(a) : col(b)] = 255
    img *= tx.smooth_noise(rng, h, w, 3, 0.10)
    img *= tx.smooth_noise(rng, h, w, 40, 0.12)
    tile = int(0.6 * ppm)
    for y_lo, y_hi in ((lay.facade_left, lay.road_far), (lay.kerb + 0.25, lay.facade_right)):
        img[row(y_lo) : row(y_hi), ::tile] *= 0.8
        img[row(y_lo) : row(y_hi) : tile] *= 0.8
    centre = (lay.road_far + lay.kerb) / 2
    for s in np.arange(0.0, length_m, 6.0):  # dashed centre line
        img[row(centre - 0.07) : row(centre + 0.07), col(s) : col(s + 3.0)] = (230, 230, 230)
    park = lay.kerb - 2.2
    img[row(park - 0.05) : row(park + 0.05)] = (200, 200, 200)
    for a, b in gaps:
        g = img[:, col(a) : col(b)]
        for s in np.arange(0.4, b - a - 0.4, 1.0):  # zebra across the side street mouth
            c = col(s)
            g[row(lay.kerb + 0.3) : row(lay.facade_right + 0.8), c : c + int(0.5 * ppm)] = (235, 235, 235)
        for s in (a - 1.2, b + 0.2):  # tactile paving before and after the crossing
            img[row(lay.kerb + 0.3) : row(lay.facade_right - 0.2), col(s) : col(s + 1.0)] = (40, 200, 230)
    # zebra crossings over the main road, and manholes
    for s in rng.uniform(10, length_m - 10, size=max(1, int(length_m // 80))):
        for y in np.arange(lay.road_far + 0.5, lay.kerb - 0.4, 1.0):
            img[row(y) : row(y + 0.5), col(s) : col(s + 3.0)] = (235, 235, 235)
    for s in rng.uniform(0, length_m, size=int(length_m // 15)):
        y = float(rng.uniform(lay.road_far + 1, lay.kerb - 1))
        cx, cy, r = col(s), row(y), int(0.35 * ppm)
        img[cy - r : cy + r, cx - r : cx + r] *= 0.55
    return np.dstack([np.clip(img, 0, 255).astype(np.uint8), alpha])


def _props(rng, length_m, gaps, lay: Layout, style: str) -> list[Prop]:
    props: list[Prop] = []

    def free(s: float, margin: float = 1.5) -> bool:
        return not any(a - margin <= s <= b + margin for a, b in gaps)

    tree_gap = (8.0, 16.0) if style == "shops" else (6.0, 11.0)
    for y, skip in ((lay.kerb + 0.35, False), (lay.road_far - 0.6, True)):
        s = float(rng.uniform(2, 8))
        while s < length_m - 2:
            if free(s) or skip:
                tex, w, h = tx.tree(rng, PROP_PPM)
                props.append(Prop(s, y, tex, w, h))
            s += float(rng.uniform(*tree_gap))
        s = float(rng.uniform(5, 20))
        while s < length_m - 2:
            tex, w, h = tx.pole(rng, PROP_PPM, "lamp")
            props.append(Prop(s, y, tex, w, h))
            s += float(rng.uniform(20, 30))
    for _ in range(int(length_m // 25)):
        s = float(rng.uniform(3, length_m - 3))
        if free(s):
            kind = "bus" if rng.random() < 0.25 else "sign"
            tex, w, h = tx.pole(rng, PROP_PPM, kind)
            props.append(Prop(s, lay.kerb + 0.3, tex, w, h))
    s = float(rng.uniform(0, 10))
    while s < length_m - 5:  # parked cars; some only on one of the two walks
        if free(s, 3.0):
            tex, w, h = tx.car(rng, PROP_PPM)
            where = str(rng.choice(["both", "both", "both", "route", "query"]))
            props.append(Prop(s, lay.kerb - 1.1, tex, w, h, where))
        s += float(rng.uniform(5, 22))
    return props


def light_street(st: StreetTextures, light: Lighting, traverse: str) -> LitStreet:
    """Planes of ``st`` as seen under ``light`` by the ``traverse`` ('route'/'query')."""
    lay = st.layout
    right, left, ground = st.right, st.left, st.ground
    if light.sun:
        right, left, ground = _sun(st, light)
    t = 1.0 / FACADE_PPM
    if "background" not in st._planes:  # the sun does not reach these: same for both walks
        background = [make_plane((st.length_m, lay.facade_left - 1, FACADE_H), (0, 1, 0), (0, 0, -1), st.end_wall, t)]
        for (a, tex) in st.backdrops:
            background.append(make_plane((a, lay.facade_right + lay.side_depth, FACADE_H), (1, 0, 0), (0, 0, -1), tex, t))
        for (b, tex) in st.side_walls:
            background.append(make_plane((b, lay.facade_right, FACADE_H), (0, 1, 0), (0, 0, -1), tex, t))
        st._planes["background"] = background
        st._planes["props"] = [
            (p, make_plane((p.s, p.y - p.width_m / 2, p.height_m), (0, 1, 0), (0, 0, -1), p.texture, 1.0 / PROP_PPM, 3))
            for p in st.props
        ]
    background = st._planes["background"]
    gplane = make_plane((0.0, lay.facade_left, 0.0), (1, 0, 0), (0, 1, 0), ground, 1.0 / GROUND_PPM)
    facades = [
        make_plane((0.0, lay.facade_left, FACADE_H), (1, 0, 0), (0, 0, -1), left, t),
        make_plane((0.0, lay.facade_right, FACADE_H), (1, 0, 0), (0, 0, -1), right, t),
    ]
    props = [(p.s, p.y, plane) for p, plane in st._planes["props"] if p.where in ("both", traverse)]
    return LitStreet(background, gplane, facades, props, light)


def _sun(st: StreetTextures, light: Lighting):
    """Shadows of the left-hand buildings thrown across the road and up the right façade;
    the left façade itself is in its own shade (the sun is behind it). Gains are relative
    to sunlit surfaces; the warm cast of sunlight is the repeat walk's colour grade."""
    lay = st.layout
    k = 1.0 / np.tan(np.radians(light.sun_elevation_deg))
    shade = np.array(light.shade_bgr, np.float32)
    # shadow reach on the ground (y) per metre of street, from the left façade heights
    reach = lay.facade_left + k * st.left_heights[:: int(FACADE_PPM)]
    left = _shade(st.left, None, shade * 0.9)
    gh, gw = st.ground.shape[:2]
    ys = lay.facade_left + (np.arange(gh) + 0.5) / GROUND_PPM
    s_idx = np.minimum((np.arange(gw) / GROUND_PPM).astype(int), len(reach) - 1)
    ground = _shade(st.ground, ys[:, None] < reach[s_idx][None, :], shade)
    # right façade: shadowed below z = (reach - facade_right) / k
    rh, rw = st.right.shape[:2]
    s_idx = np.minimum((np.arange(rw) / FACADE_PPM).astype(int), len(reach) - 1)
    z_line = (reach[s_idx] - lay.facade_right) / k
    zs = FACADE_H - (np.arange(rh) + 0.5) / FACADE_PPM
    right = _shade(st.right, zs[:, None] < z_line[None, :], shade)
    return right, left, ground


def _shade(bgra: np.ndarray, mask: np.ndarray | None, gain: np.ndarray) -> np.ndarray:
    """Colour times ``gain`` where ``mask`` (everywhere if None); only the rows that hold
    shadow are multiplied."""
    scalar = tuple(float(g) for g in gain) + (1.0,)
    if mask is None:
        return cv2.multiply(bgra, scalar)
    out = bgra.copy()
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size:
        r0, r1 = int(rows[0]), int(rows[-1]) + 1
        np.copyto(out[r0:r1], cv2.multiply(bgra[r0:r1], scalar), where=mask[r0:r1, :, None])
    return out


def render_frame(lit: LitStreet, cam: Camera, pose: Pose, sky_rng: np.random.Generator | None = None) -> np.ndarray:
    """Paint one BGR uint8 view of the lit street from ``pose``."""
    light = lit.lighting
    if lit.sky is None or lit.sky.shape[:2] != (cam.height, cam.width):
        sky = tx.sky(cam.height, cam.width, light.sky_top, light.sky_bottom,
                     sky_rng if sky_rng is not None else np.random.default_rng(0), light.clouds)
        lit.sky = np.clip(sky + 0.5, 0, 255).astype(np.uint8)
    view = View(cam, pose, light.haze_bgr, light.haze_m)
    view.canvas[:] = lit.sky
    for plane in lit.background:
        view.draw(plane)
    view.draw(lit.ground)
    for plane in lit.facades:
        view.draw(plane)
    near = [(s, p) for s, _, p in lit.props if -1.0 < s - pose.s < PROP_RANGE_M]
    for _, plane in sorted(near, key=lambda sp: -(sp[0] - pose.s)):
        view.draw(plane)
    return view.result()
