"""Figures for docs/accuracy_history.md: PR curves and similarity matrices (seed 002 Fig. 16-18).

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/study_figures.py

Runs ``intoer eval --plots`` (its function) on Gardens Point day_right vs day_left, whole
route and with the first third of the database removed (Fig. 18 protocol), and on the
corridor, then writes small copies (<= 300 px, PNG level 9) into ``docs/img/``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_common as sc  # noqa: E402
from intoer_app.commands.eval import evaluate_folders, summary  # noqa: E402

RUNS = {
    "gp_right_left_online": (sc.GP / "day_left", sc.GP / "day_right", sc.GP / "gt_aligned_pm2.csv", "online", None),
    "gp_right_left_drop_first_third": (sc.GP / "day_left", sc.GP / "day_right", sc.GP / "gt_aligned_pm2.csv", "online", (0, 66)),
    "gp_right_left_seqslam": (sc.GP / "day_left", sc.GP / "day_right", sc.GP / "gt_aligned_pm2.csv", "seqslam", None),
    "corridor_online": (sc.DATA / "corridor" / "ref", sc.DATA / "corridor" / "query", sc.DATA / "corridor" / "gt_query_ref.csv", "online", None),
}


def shrink(src: Path, dst: Path, side: int = 300) -> None:
    img = cv2.imread(str(src))
    s = min(1.0, side / max(img.shape[:2]))
    if s < 1:
        img = cv2.resize(img, (int(img.shape[1] * s), int(img.shape[0] * s)), interpolation=cv2.INTER_AREA)
    dst.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(dst), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])


def main() -> int:
    out = sc.REPO / "docs" / "img"
    with tempfile.TemporaryDirectory() as tmp:
        for name, (db, q, gt, m, drop) in RUNS.items():
            res = evaluate_folders(db, q, gt, m, None, drop, plots=Path(tmp) / name)
            print(summary(res) + "\n")
            shrink(Path(tmp) / name / "similarity.png", out / f"{name}_similarity.png")
            shrink(Path(tmp) / name / "pr_curve.png", out / f"{name}_pr.png", 360)
    return 0


if __name__ == "__main__":
    sys.exit(main())
