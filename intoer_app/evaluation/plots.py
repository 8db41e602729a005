"""Evaluation figures drawn with OpenCV (matplotlib is not a runtime dependency).

* ``pr_curve_png``: precision-recall curve from sweeping the matcher's confidence, with
  the operating point marked (seed 002 Fig. 17's axes).
* ``similarity_png``: the query x route similarity matrix with the ground truth (green)
  and the matcher's answers (red = matched, nothing drawn = rejected) on top, dropped
  route frames darkened (seed 002 Fig. 16/18).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from intoer_app.evaluation.metrics import GroundTruth

_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _write(path: Path, img: np.ndarray) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), img):
        raise OSError(f"{path}: could not write PNG")
    return path


def pr_curve_png(path: Path | str, curves: dict[str, tuple[np.ndarray, np.ndarray]],
                 points: dict[str, tuple[float, float]] | None = None, title: str = "") -> Path:
    """``curves``: name -> (recall, precision) arrays; ``points``: name -> (recall, precision)."""
    w, h, m = 520, 440, 50
    img = np.full((h, w, 3), 255, np.uint8)
    x0, y0, x1, y1 = m, h - m, w - 20, 30

    def px(r: float, p: float) -> tuple[int, int]:
        return int(round(x0 + r * (x1 - x0))), int(round(y0 - p * (y0 - y1)))

    for v in np.linspace(0, 1, 6):
        cv2.line(img, px(v, 0), px(v, 1), (225, 225, 225), 1)
        cv2.line(img, px(0, v), px(1, v), (225, 225, 225), 1)
        cv2.putText(img, f"{v:.1f}", (px(v, 0)[0] - 10, y0 + 18), _FONT, 0.4, (0, 0, 0), 1)
        cv2.putText(img, f"{v:.1f}", (x0 - 32, px(0, v)[1] + 4), _FONT, 0.4, (0, 0, 0), 1)
    cv2.rectangle(img, px(0, 0), px(1, 1), (0, 0, 0), 1)
    cv2.putText(img, "recall", ((x0 + x1) // 2 - 20, h - 12), _FONT, 0.5, (0, 0, 0), 1)
    cv2.putText(img, "precision", (4, 20), _FONT, 0.5, (0, 0, 0), 1)
    if title:
        cv2.putText(img, title[:60], (x0 + 60, 20), _FONT, 0.45, (0, 0, 0), 1)
    colours = [(40, 40, 220), (200, 90, 20), (30, 150, 30), (150, 30, 150), (20, 140, 200), (90, 90, 90)]
    for k, (name, (r, p)) in enumerate(curves.items()):
        col = colours[k % len(colours)]
        if len(r):
            pts = np.array([px(0.0, float(p[0]))] + [px(float(a), float(b)) for a, b in zip(r, p)], np.int32)
            cv2.polylines(img, [pts], False, col, 2, cv2.LINE_AA)
        cv2.putText(img, name[:28], (x1 - 200, y1 + 20 + 18 * k), _FONT, 0.45, col, 1)
    for k, (name, (r, p)) in enumerate((points or {}).items()):
        col = colours[k % len(colours)]
        cv2.circle(img, px(r, p), 6, col, 2, cv2.LINE_AA)
    return _write(Path(path), img)


def similarity_png(path: Path | str, sim: np.ndarray, gt: GroundTruth | None = None,
                   pred: np.ndarray | None = None, dropped: tuple[int, int] | None = None,
                   max_side: int = 800) -> Path:
    """``sim`` (queries x route, original numbering); ``pred`` original route index or -1."""
    q, n = sim.shape
    s = np.asarray(sim, np.float64)
    lo, hi = np.percentile(s, [1, 99.5]) if s.size else (0.0, 1.0)
    grey = np.clip((s - lo) / max(hi - lo, 1e-9) * 255, 0, 255).astype(np.uint8)
    scale = min(max_side / max(q, n), 4.0)
    W, H = max(int(round(n * scale)), 1), max(int(round(q * scale)), 1)
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_NEAREST
    img = cv2.applyColorMap(cv2.resize(grey, (W, H), interpolation=interp), cv2.COLORMAP_BONE)
    if dropped is not None and dropped[1] > dropped[0]:
        a, b = int(dropped[0] * scale), int(dropped[1] * scale)
        img[:, a:b] = (img[:, a:b] * 0.35).astype(np.uint8)
    r = max(1, int(round(scale / 2)))
    if gt is not None:
        for i in np.flatnonzero(gt.has_match):
            y = int((i + 0.5) * scale)
            cv2.line(img, (int(gt.lo[i] * scale), y), (int((gt.hi[i] + 1) * scale), y), (0, 200, 0), max(1, r))
    if pred is not None:
        for i in np.flatnonzero(np.asarray(pred) >= 0):
            cv2.circle(img, (int((pred[i] + 0.5) * scale), int((i + 0.5) * scale)), r + 1, (0, 0, 255), -1)
    pad = np.full((24, W, 3), 255, np.uint8)
    cv2.putText(pad, "x: route frame  y: query frame  green: GT  red: matched", (4, 16), _FONT,
                0.4 if W >= 380 else 0.3, (0, 0, 0), 1)
    return _write(Path(path), np.vstack([pad, img]))


def loglog_png(path: Path | str, series: dict[str, tuple[np.ndarray, np.ndarray]], x_label: str,
               y_label: str, title: str = "") -> Path:
    """``series``: name -> (x, y) with positive values, drawn on log-log axes (decades
    gridded): a growth law reads as a slope (1 = linear)."""
    w, h, m = 560, 440, 60
    img = np.full((h, w, 3), 255, np.uint8)
    xs = np.concatenate([np.asarray(x, float) for x, _ in series.values()])
    ys = np.concatenate([np.asarray(y, float) for _, y in series.values()])
    lx = np.floor(np.log10(xs.min())), np.ceil(np.log10(xs.max()))
    ly = np.floor(np.log10(ys.min())), np.ceil(np.log10(ys.max()))
    x0, y0, x1, y1 = m, h - m, w - 20, 30

    def px(x: float, y: float) -> tuple[int, int]:
        fx = (np.log10(x) - lx[0]) / max(lx[1] - lx[0], 1)
        fy = (np.log10(y) - ly[0]) / max(ly[1] - ly[0], 1)
        return int(round(x0 + fx * (x1 - x0))), int(round(y0 - fy * (y0 - y1)))

    for e in range(int(lx[0]), int(lx[1]) + 1):
        cv2.line(img, px(10.0 ** e, 10.0 ** ly[0]), px(10.0 ** e, 10.0 ** ly[1]), (225, 225, 225), 1)
        cv2.putText(img, f"1e{e}", (px(10.0 ** e, 10.0 ** ly[0])[0] - 12, y0 + 18), _FONT, 0.4, (0, 0, 0), 1)
    for e in range(int(ly[0]), int(ly[1]) + 1):
        cv2.line(img, px(10.0 ** lx[0], 10.0 ** e), px(10.0 ** lx[1], 10.0 ** e), (225, 225, 225), 1)
        cv2.putText(img, f"1e{e}", (x0 - 40, px(10.0 ** lx[0], 10.0 ** e)[1] + 4), _FONT, 0.4, (0, 0, 0), 1)
    cv2.rectangle(img, px(10.0 ** lx[0], 10.0 ** ly[0]), px(10.0 ** lx[1], 10.0 ** ly[1]), (0, 0, 0), 1)
    cv2.putText(img, x_label, ((x0 + x1) // 2 - 40, h - 14), _FONT, 0.5, (0, 0, 0), 1)
    cv2.putText(img, y_label, (4, 20), _FONT, 0.5, (0, 0, 0), 1)
    if title:
        cv2.putText(img, title[:60], (x0 + 90, 20), _FONT, 0.45, (0, 0, 0), 1)
    colours = [(40, 40, 220), (200, 90, 20), (30, 150, 30), (150, 30, 150)]
    for k, (name, (x, y)) in enumerate(series.items()):
        col = colours[k % len(colours)]
        pts = np.array([px(float(a), float(b)) for a, b in zip(x, y)], np.int32)
        cv2.polylines(img, [pts], False, col, 2, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, (int(p[0]), int(p[1])), 4, col, -1, cv2.LINE_AA)
        cv2.putText(img, name[:40], (x0 + 10, y1 + 20 + 18 * k), _FONT, 0.45, col, 1)
    return _write(Path(path), img)
