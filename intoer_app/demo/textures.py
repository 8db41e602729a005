"""Procedural textures for the demo street: façades, ground, trees, poles, cars.

Everything is drawn with OpenCV primitives from a seeded ``numpy`` generator, so the
same seed gives the same bytes. The aim is variety a ConvNet can latch onto: building
widths, heights and colours, window rhythms, shop signs with words, doors, awnings,
skyline, street furniture. Textures are straight BGRA uint8 (alpha 0 = see-through).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import cv2
import numpy as np

SHOP_NAMES = (
    "BAKERY", "PHARMACY", "CAFE ROMA", "BOOKS", "FLOWERS", "BANK", "HOTEL", "SHOES",
    "DELI", "OPTICIAN", "TOYS", "BARBER", "PIZZA", "MARKET", "POST OFFICE", "LAUNDRY",
    "KEBAB", "SUSHI", "MUSIC", "HARDWARE", "TAILOR", "FISH", "WINE", "GIFTS", "NEWS",
    "TEA HOUSE", "BIKES", "PHONES", "DENTIST", "GALLERY", "BUTCHER", "CINEMA",
)


def bgr(h: float, s: float, v: float) -> tuple[int, int, int]:
    """HSV in [0, 1] to an OpenCV BGR tuple."""
    r, g, b = colorsys.hsv_to_rgb(h % 1.0, min(max(s, 0.0), 1.0), min(max(v, 0.0), 1.0))
    return int(b * 255), int(g * 255), int(r * 255)


def smooth_noise(rng: np.random.Generator, h: int, w: int, cell: int, amp: float) -> np.ndarray:
    """Blotchy multiplicative noise (1 +- amp) of shape (h, w, 1), cheap at any size."""
    small = rng.random((max(2, h // cell + 2), max(2, w // cell + 2)), dtype=np.float32)
    big = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)
    return (1.0 + amp * (2.0 * big - 1.0))[..., None]


@dataclass(frozen=True)
class Door:
    """A door drawn on a façade: ``x_m`` its centre in texture metres, ``label`` spoken."""

    x_m: float
    label: str


class Facade:
    """A long façade texture drawn building by building (viewer's left to right)."""

    def __init__(self, length_m: float, height_m: float, ppm: float, rng: np.random.Generator) -> None:
        self.ppm, self.rng = ppm, rng
        self.w = int(round(length_m * ppm))
        self.h = int(round(height_m * ppm))
        self.img = np.zeros((self.h, self.w, 3), np.uint8)
        self.alpha = np.zeros((self.h, self.w), np.uint8)
        self.doors: list[Door] = []
        self.heights = np.zeros(self.w, np.float32)  # building height per column (m)

    # coordinate helpers: x in metres from the left, z in metres above ground
    def col(self, x: float) -> int:
        return int(round(x * self.ppm))

    def row(self, z: float) -> int:
        return int(round(self.h - z * self.ppm))

    def rect(self, x0, z0, x1, z1, color, thickness=-1) -> None:
        cv2.rectangle(self.img, (self.col(x0), self.row(z1)), (self.col(x1) - 1, self.row(z0) - 1), color, thickness)

    def building(self, x0: float, x1: float, style: str, used_names: set[str]) -> None:
        """Draw one building between x0 and x1 (metres); ``style`` 'shops' or 'homes'."""
        rng, ppm = self.rng, self.ppm
        width = x1 - x0
        if style == "shops":
            height = float(rng.uniform(9.0, 21.0))
            ground_h = float(rng.uniform(3.8, 4.6))
        else:
            height = float(rng.uniform(6.0, 10.5))
            ground_h = float(rng.uniform(2.9, 3.4))
        height = min(height, self.h / ppm - 1.0)
        c0, c1 = self.col(x0), self.col(x1)
        r_top = self.row(height)
        hue = float(rng.choice([0.02, 0.06, 0.09, 0.12, 0.15, 0.3, 0.55, 0.6, 0.08, 0.0, 0.95]))
        sat = float(rng.uniform(0.05, 0.55))
        val = float(rng.uniform(0.45, 0.95))
        wall = bgr(hue + rng.uniform(-0.02, 0.02), sat, val)
        # wall with weathering blotches, optional brick courses
        block = np.empty((self.h - r_top, c1 - c0, 3), np.float32)
        block[:] = wall
        block *= smooth_noise(rng, block.shape[0], block.shape[1], int(rng.integers(6, 30)), 0.12)
        if rng.random() < 0.35:
            course = max(3, int(0.25 * ppm))
            block[::course] *= 0.78
        self.img[r_top:, c0:c1] = np.clip(block, 0, 255).astype(np.uint8)
        self.alpha[r_top:, c0:c1] = 255
        self.heights[c0:c1] = height
        # gable or cornice on top
        accent = bgr(hue + rng.uniform(0.3, 0.7), rng.uniform(0.1, 0.6), rng.uniform(0.2, 0.9))
        if style == "homes" and rng.random() < 0.6:
            roof = bgr(rng.choice([0.02, 0.0, 0.6]), rng.uniform(0.3, 0.7), rng.uniform(0.25, 0.5))
            peak = self.row(height + min(width * 0.35, 3.5))
            pts = np.array([[c0, r_top], [c1 - 1, r_top], [(c0 + c1) // 2, peak]], np.int32)
            cv2.fillPoly(self.img, [pts], roof)
            cv2.fillPoly(self.alpha, [pts], 255)
            self.heights[c0:c1] = np.maximum(self.heights[c0:c1], height + 1.0)
        else:
            self.rect(x0, height - 0.55, x1, height, accent)
        # upper floors
        floor_h = float(rng.uniform(2.9, 3.5))
        win_w = float(rng.uniform(0.8, 1.6))
        win_h = float(rng.uniform(1.2, 1.9))
        pitch = win_w + float(rng.uniform(0.7, 2.2))
        n_win = max(1, int((width - 0.8) // pitch))
        frame = bgr(rng.choice([0.1, 0.6, 0.0]), rng.uniform(0, 0.4), rng.choice([0.95, 0.2, 0.5]))
        shutters = rng.random() < 0.3
        shutter_col = bgr(rng.choice([0.33, 0.08, 0.6, 0.0]), 0.6, rng.uniform(0.3, 0.6))
        balcony = rng.random() < 0.3
        band = rng.random() < 0.5
        z = ground_h
        while z + floor_h <= height - 0.5:
            if band:
                self.rect(x0, z - 0.12, x1, z + 0.08, accent)
            zb = z + 0.6 * (floor_h - win_h)
            for k in range(n_win):
                xc = x0 + (width - n_win * pitch) / 2 + (k + 0.5) * pitch
                self.window(xc - win_w / 2, zb, xc + win_w / 2, zb + win_h, frame)
                if shutters:
                    self.rect(xc - win_w / 2 - 0.45, zb, xc - win_w / 2 - 0.05, zb + win_h, shutter_col)
                    self.rect(xc + win_w / 2 + 0.05, zb, xc + win_w / 2 + 0.45, zb + win_h, shutter_col)
                if balcony and k % 2 == 0:
                    self.rect(xc - win_w / 2 - 0.3, zb - 0.1, xc + win_w / 2 + 0.3, zb + 0.45, (40, 40, 40), 2)
            z += floor_h
        self.ground_floor(x0, x1, ground_h, style, hue, used_names)
        # drainpipe at a building edge
        if rng.random() < 0.5:
            self.rect(x1 - 0.25, 0, x1 - 0.12, height - 0.3, (90, 95, 100))

    def window(self, x0, z0, x1, z1, frame) -> None:
        rng = self.rng
        c0, c1, r0, r1 = self.col(x0), self.col(x1), self.row(z1), self.row(z0)
        if c1 - c0 < 3 or r1 - r0 < 3:
            return
        kind = rng.random()
        if kind < 0.15:  # lit window, curtains
            glass = np.array(bgr(rng.uniform(0.08, 0.15), 0.6, 0.95), np.float32)
        elif kind < 0.3:
            glass = np.array(bgr(rng.random(), 0.5, 0.55), np.float32)  # coloured curtain
        else:
            glass = np.array(bgr(0.58, 0.35, rng.uniform(0.2, 0.45)), np.float32)
        ramp = np.linspace(1.35, 0.75, r1 - r0, dtype=np.float32)[:, None, None]
        self.img[r0:r1, c0:c1] = np.clip(glass * ramp, 0, 255).astype(np.uint8)
        t = max(1, int(0.08 * self.ppm))
        cv2.rectangle(self.img, (c0, r0), (c1 - 1, r1 - 1), frame, t)
        cv2.line(self.img, ((c0 + c1) // 2, r0), ((c0 + c1) // 2, r1 - 1), frame, max(1, t // 2))
        if rng.random() < 0.5:
            cv2.line(self.img, (c0, (r0 + 2 * r1) // 3), (c1 - 1, (r0 + 2 * r1) // 3), frame, max(1, t // 2))
        cv2.rectangle(self.img, (c0 - t, r1), (c1 + t, r1 + t), (200, 200, 200), -1)  # sill

    def ground_floor(self, x0, x1, ground_h, style, hue, used_names) -> None:
        rng = self.rng
        width = x1 - x0
        if style == "shops" and rng.random() < 0.8 and width > 4.5:
            names = [n for n in SHOP_NAMES if n not in used_names] or list(SHOP_NAMES)
            name = str(rng.choice(names))
            used_names.add(name)
            sign = bgr(rng.random(), rng.uniform(0.5, 1.0), rng.uniform(0.35, 0.95))
            text = (255, 255, 255) if sum(sign) < 380 else (20, 20, 20)
            self.rect(x0 + 0.3, ground_h - 0.95, x1 - 0.3, ground_h - 0.2, sign)
            scale = min(1.6, (width - 1.0) * self.ppm / (len(name) * 22.0 + 1))
            (tw, th), _ = cv2.getTextSize(name, cv2.FONT_HERSHEY_DUPLEX, scale, 2)
            org = (self.col((x0 + x1) / 2) - tw // 2, self.row(ground_h - 0.575) + th // 2)
            cv2.putText(self.img, name, org, cv2.FONT_HERSHEY_DUPLEX, scale, text, 2, cv2.LINE_AA)
            if rng.random() < 0.5:  # striped awning
                a_col = bgr(rng.random(), 0.8, 0.8)
                self.rect(x0 + 0.2, ground_h - 1.5, x1 - 0.2, ground_h - 1.0, (235, 235, 235))
                stripe = 0.5
                x = x0 + 0.2
                while x < x1 - 0.2:
                    self.rect(x, ground_h - 1.5, min(x + stripe / 2, x1 - 0.2), ground_h - 1.0, a_col)
                    x += stripe
            door_x = float(rng.uniform(x0 + 1.0, x1 - 2.0))
            self.rect(x0 + 0.4, 0.5, x1 - 0.4, ground_h - 1.6, (60, 55, 50))
            # display window with goods
            self.rect(x0 + 0.5, 0.6, x1 - 0.5, ground_h - 1.7, bgr(0.58, 0.25, 0.35))
            for _ in range(int(width * 2)):
                gx = float(rng.uniform(x0 + 0.6, x1 - 0.9))
                gz = float(rng.uniform(0.7, ground_h - 2.2))
                self.rect(gx, gz, gx + rng.uniform(0.1, 0.4), gz + rng.uniform(0.1, 0.5),
                          bgr(rng.random(), rng.uniform(0.3, 1), rng.uniform(0.4, 1)))
            self.rect(door_x, 0.0, door_x + 1.0, 2.3, (50, 45, 40))
            self.rect(door_x + 0.1, 0.1, door_x + 0.9, 2.2, bgr(0.55, 0.3, 0.5))
            self.doors.append(Door(door_x + 0.5, f"{name.lower()} door"))
        else:
            door_col = bgr(rng.choice([0.0, 0.08, 0.33, 0.6, 0.75]), rng.uniform(0.4, 0.9), rng.uniform(0.25, 0.7))
            door_x = float(rng.uniform(x0 + 0.6, max(x0 + 0.7, x1 - 1.9)))
            self.rect(door_x - 0.15, 0.0, door_x + 1.35, 2.7, (230, 230, 225))
            self.rect(door_x, 0.15, door_x + 1.2, 2.5, door_col)
            self.rect(door_x + 0.15, 1.4, door_x + 1.05, 2.3, tuple(int(c * 0.7) for c in door_col), 2)
            self.rect(door_x + 0.15, 0.3, door_x + 1.05, 1.2, tuple(int(c * 0.7) for c in door_col), 2)
            self.rect(door_x - 0.3, 0.0, door_x + 1.5, 0.15, (150, 150, 150))  # step
            number = int(self.rng.integers(1, 120))
            cv2.putText(self.img, str(number), (self.col(door_x + 1.45), self.row(2.2)),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.5, (30, 30, 30), 1, cv2.LINE_AA)
            self.doors.append(Door(door_x + 0.6, f"entrance number {number}"))
            # small ground-floor windows with bars
            for wx in (x0 + 0.4, x1 - 1.6):
                if abs(wx - door_x) > 1.7 and wx + 1.2 <= x1:
                    self.window(wx, 0.9, wx + 1.2, 2.3, (60, 60, 60))
            if style == "homes" and rng.random() < 0.6:  # hedge in the front garden
                hedge = bgr(0.3, 0.6, rng.uniform(0.25, 0.45))
                for hx0, hx1 in ((x0, door_x - 0.4), (door_x + 1.6, x1)):
                    if hx1 - hx0 > 0.5:
                        self.rect(hx0, 0.0, hx1, 1.1, hedge)
        # posters / graffiti on the ground floor
        if rng.random() < 0.3:
            px = float(rng.uniform(x0, x1 - 0.8))
            self.rect(px, 1.0, px + 0.7, 2.0, bgr(rng.random(), 0.7, 0.9))
            self.rect(px + 0.1, 1.6, px + 0.6, 1.8, bgr(rng.random(), 0.9, 0.3))

    def bgra(self, mirror: bool = False) -> np.ndarray:
        """The texture as BGRA; ``mirror`` flips it left-right (for walls seen facing +y)."""
        out = cv2.merge([*cv2.split(self.img), self.alpha])
        return cv2.flip(out, 1) if mirror else out


def draw_facade(length_m: float, height_m: float, ppm: float, rng: np.random.Generator,
                gaps: list[tuple[float, float]], style: str) -> Facade:
    """Buildings of random widths filling [0, length_m] except the ``gaps`` (metres)."""
    fac = Facade(length_m, height_m, ppm, rng)
    used: set[str] = set()
    edges = [0.0]
    for a, b in sorted(gaps):
        edges += [a, b]
    edges.append(length_m)
    lo_w, hi_w = (6.0, 17.0) if style == "shops" else (6.0, 11.0)
    for a, b in zip(edges[0::2], edges[1::2]):
        x = a
        while b - x > 0.5:
            w = float(rng.uniform(lo_w, hi_w))
            if b - (x + w) < lo_w * 0.7:
                w = b - x
            fac.building(x, x + w, style, used)
            x += w
    return fac


def sky(h: int, w: int, top, bottom, rng: np.random.Generator, clouds: int) -> np.ndarray:
    """Screen-space sky gradient with a few soft clouds (float32 BGR)."""
    t = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None, None]
    img = np.array(top, np.float32) * (1 - t) + np.array(bottom, np.float32) * t
    img = np.repeat(img, w, axis=1)
    mask = np.zeros((h, w), np.float32)
    for _ in range(clouds):
        cx, cy = int(rng.integers(0, w)), int(rng.integers(0, h // 3))
        for _ in range(5):
            ax, ay = int(rng.integers(15, 45)), int(rng.integers(6, 14))
            cv2.ellipse(mask, (cx + int(rng.integers(-30, 30)), cy + int(rng.integers(-6, 6))),
                        (ax, ay), 0, 0, 360, 1.0, -1)
    mask = cv2.GaussianBlur(mask, (0, 0), 6)[..., None] * 0.8
    return img * (1 - mask) + 245.0 * mask


def tree(rng: np.random.Generator, ppm: float) -> tuple[np.ndarray, float, float]:
    """A street tree billboard: (BGRA texture, width m, height m)."""
    w_m, h_m = float(rng.uniform(3.0, 5.0)), float(rng.uniform(5.5, 9.0))
    w, h = int(w_m * ppm), int(h_m * ppm)
    img = np.zeros((h, w, 3), np.uint8)
    alpha = np.zeros((h, w), np.uint8)
    trunk_w = max(2, int(0.25 * ppm))
    crown_base = int(h * rng.uniform(0.35, 0.55))
    cv2.rectangle(img, (w // 2 - trunk_w // 2, crown_base), (w // 2 + trunk_w // 2, h - 1), (40, 60, 85), -1)
    cv2.rectangle(alpha, (w // 2 - trunk_w // 2, crown_base), (w // 2 + trunk_w // 2, h - 1), 255, -1)
    hue = float(rng.uniform(0.2, 0.38))
    for _ in range(int(rng.integers(9, 16))):
        cx = int(rng.uniform(0.25, 0.75) * w)
        cy = int(rng.uniform(0.12, 0.45) * h + 0.2 * crown_base)
        r = int(rng.uniform(0.15, 0.3) * w)
        col = bgr(hue + rng.uniform(-0.03, 0.03), rng.uniform(0.5, 0.85), rng.uniform(0.25, 0.6))
        cv2.circle(img, (cx, min(cy, crown_base)), r, col, -1)
        cv2.circle(alpha, (cx, min(cy, crown_base)), r, 255, -1)
    img = np.clip(img * smooth_noise(rng, h, w, 4, 0.3), 0, 255).astype(np.uint8)
    return np.dstack([img, alpha]), w_m, h_m


def pole(rng: np.random.Generator, ppm: float, kind: str) -> tuple[np.ndarray, float, float]:
    """Lamp post, traffic sign or bus stop sign billboards."""
    if kind == "lamp":
        w_m, h_m = 1.4, 6.0
    elif kind == "bus":
        w_m, h_m = 0.8, 3.0
    else:
        w_m, h_m = 0.8, 2.8
    w, h = int(w_m * ppm), int(h_m * ppm)
    img = np.zeros((h, w, 3), np.uint8)
    alpha = np.zeros((h, w), np.uint8)
    pw = max(2, int(0.1 * ppm))
    color = (70, 70, 70) if kind == "lamp" else (160, 160, 160)
    for im, c in ((img, color), (alpha, 255)):
        cv2.rectangle(im, (w // 2 - pw // 2, int(0.05 * h)), (w // 2 + pw // 2, h - 1), c, -1)
    if kind == "lamp":
        for im, c in ((img, (60, 60, 60)), (alpha, 255)):
            cv2.rectangle(im, (w // 2 - pw // 2, int(0.05 * h)), (w - 2, int(0.05 * h) + pw), c, -1)
            cv2.rectangle(im, (w - int(0.5 * ppm), int(0.05 * h)), (w - 1, int(0.05 * h) + 2 * pw), c, -1)
    elif kind == "bus":
        for im, c in ((img, (0, 200, 240)), (alpha, 255)):
            cv2.rectangle(im, (0, 0), (w - 1, int(0.25 * h)), c, -1)
        cv2.putText(img, "BUS", (3, int(0.18 * h)), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (30, 30, 30), 1, cv2.LINE_AA)
    else:
        r = w // 2 - 1
        col = [(40, 40, 220), (200, 90, 20), (255, 255, 255)][int(rng.integers(0, 3))]
        for im, c in ((img, col), (alpha, 255)):
            cv2.circle(im, (w // 2, r + 1), r, c, -1)
        cv2.rectangle(img, (w // 2 - r // 2, r - 2), (w // 2 + r // 2, r + 3), (250, 250, 250), -1)
    return np.dstack([img, alpha]), w_m, h_m


def car(rng: np.random.Generator, ppm: float) -> tuple[np.ndarray, float, float]:
    """A parked car seen from behind."""
    w_m, h_m = 1.8, float(rng.uniform(1.4, 1.7))
    w, h = int(w_m * ppm), int(h_m * ppm)
    body = bgr(rng.random(), rng.uniform(0.0, 0.8), rng.uniform(0.2, 0.95))
    img = np.zeros((h, w, 3), np.uint8)
    alpha = np.zeros((h, w), np.uint8)
    roof = int(0.45 * h)
    pts = np.array([[int(0.15 * w), 0], [int(0.85 * w), 0], [w - 1, roof], [w - 1, h - 6], [0, h - 6], [0, roof]], np.int32)
    cv2.fillPoly(img, [pts], body)
    cv2.fillPoly(alpha, [pts], 255)
    cv2.fillPoly(img, [np.array([[int(0.2 * w), 3], [int(0.8 * w), 3], [int(0.92 * w), roof - 2], [int(0.08 * w), roof - 2]], np.int32)], (60, 50, 45))
    cv2.rectangle(img, (2, roof + 4), (int(0.18 * w), roof + 12), (30, 30, 200), -1)
    cv2.rectangle(img, (w - int(0.18 * w), roof + 4), (w - 3, roof + 12), (30, 30, 200), -1)
    cv2.rectangle(img, (int(0.38 * w), roof + 14), (int(0.62 * w), roof + 22), (230, 230, 230), -1)
    for x in (int(0.08 * w), int(0.72 * w)):
        cv2.rectangle(img, (x, h - 10), (x + int(0.2 * w), h - 1), (20, 20, 20), -1)
        cv2.rectangle(alpha, (x, h - 10), (x + int(0.2 * w), h - 1), 255, -1)
    return np.dstack([img, alpha]), w_m, h_m
