"""Would local features (geometric verification) sharpen what the descriptor cannot?

The misses of ``docs/honest_walks.md`` come down to two things the shipped descriptor
does poorly: telling a route frame from its neighbours (a walk at another pace is placed
1-3 frames off) and telling the route frames just after a detour's cut from the detour
itself. Re-ranking by keypoint matches that agree on one homography is the standard
remedy in place recognition, and OpenCV (already a dependency) has ORB and SIFT. This
measures both questions on the tuning set only (Gardens Point day: ``day_right`` frames
against ``day_left``, truth frame j <-> j, ``gt_aligned_pm2.csv``), before anything is
built into the product:

1. among the 13 route frames j-6..j+6, is the best one within the tolerance (±2) of the
   truth, by the shipped descriptor's cosine, by inliers, and by the two combined;
2. the most inliers a walk frame has with the 5 route frames around where the matcher
   would place it: around the truth for on-route frames, and for the frames of the
   ``detour_a`` cut (80..119, which the route lacks) around the route frames recorded
   right after the cut, which is where the shipped matcher carries such a walk on.

With ``--walks`` it also runs the honest walks of the tuning set (``guidance_walks.py``'s
path) with a prototype in the matcher: a walk frame with fewer than ``--inliers`` SIFT
inliers with the route frames around the last answer (1 back, 3 on) makes every matched
node of that step dearer by ``--beta`` x the shortfall's share (the same as a lower
hidden cost for that frame alone), and prints the figures that differ from the shipped
matcher. The prototype patches the matcher's cost step from here; nothing of it ships.

    nice .venv/bin/python benchmarks/study_local_features.py [--walks --beta 0.1 --inliers 10]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_common import GP, app_codes  # noqa: E402

from intoer_app.capture.replay import list_images, read_image  # noqa: E402
from intoer_app.embed.embedder import Embedder  # noqa: E402
from intoer_app.match.similarity import l2_normalize, route_stats, standardize  # noqa: E402

WIDTH = 320  # px the keypoints are found at (the frames are 960x540)
REACH = 6  # route frames either side of the truth among which the best is picked
TOL = 2
CUT = range(80, 120)  # detour_a: 40-60 % of the 200-frame span


def unit_rows(emb: Embedder, set_name: str) -> np.ndarray:
    """The shipped codes of a traverse, standardized on its whole mean and unit length (a
    live walk has only running statistics: this is a study of the descriptor, not a walk)."""
    codes = emb.decode(app_codes(set_name, emb)[0])
    mean, std = route_stats(codes)
    return l2_normalize(standardize(codes, mean, std))


class Verifier:
    """Keypoints of every frame, and the homography inliers between two frames."""

    def __init__(self, kind: str) -> None:
        if kind == "orb":
            self.det, norm = cv2.ORB_create(nfeatures=500), cv2.NORM_HAMMING
        else:
            self.det, norm = cv2.SIFT_create(nfeatures=500), cv2.NORM_L2
        self.matcher = cv2.BFMatcher(norm)

    def of(self, image_bgr: np.ndarray):
        grey = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)
        h = round(grey.shape[0] * WIDTH / grey.shape[1])
        return self.det.detectAndCompute(cv2.resize(grey, (WIDTH, h), interpolation=cv2.INTER_AREA), None)

    def features(self, folder) -> list:
        return [self.of(read_image(f)) for f in list_images(folder)]

    def inliers(self, a, b) -> int:
        (ka, da), (kb, db) = a, b
        if da is None or db is None or len(ka) < 8 or len(kb) < 8:
            return 0
        pairs = self.matcher.knnMatch(da, db, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < 0.8 * p[1].distance]
        if len(good) < 8:
            return 0
        pa = np.float32([ka[g.queryIdx].pt for g in good])
        pb = np.float32([kb[g.trainIdx].pt for g in good])
        _, mask = cv2.findHomography(pa, pb, cv2.RANSAC, 6.0)
        return int(mask.sum()) if mask is not None else 0


def frames_study(emb: Embedder) -> None:
    zl, zr = unit_rows(emb, "gp_day_left"), unit_rows(emb, "gp_day_right")
    walk = range(REACH, len(zr) - REACH)
    print(f"Gardens Point day, {len(walk)} walk frames; best of route frames j-{REACH}..j+{REACH} "
          f"within ±{TOL} of the truth:")
    cos = {j: np.array([zr[j] @ zl[i] for i in range(j - REACH, j + REACH + 1)]) for j in walk}
    print(f"  shipped descriptor (cosine): {sum(abs(int(np.argmax(cos[j])) - REACH) <= TOL for j in walk)}")
    for kind in ("orb", "sift"):
        v = Verifier(kind)
        t0 = time.perf_counter()
        fl, fr = v.features(GP / "day_left"), v.features(GP / "day_right")
        t_feat = (time.perf_counter() - t0) * 1000 / (len(fl) + len(fr))
        t0 = time.perf_counter()
        inl = {j: np.array([v.inliers(fr[j], fl[i]) for i in range(j - REACH, j + REACH + 1)]) for j in walk}
        t_pair = (time.perf_counter() - t0) * 1000 / (len(walk) * (2 * REACH + 1))
        best = {lam: sum(abs(int(np.argmax(cos[j] + lam * inl[j])) - REACH) <= TOL for j in walk)
                for lam in (0.002, 0.005, 0.01, 0.02)}
        print(f"  {kind} inliers: {sum(abs(int(np.argmax(inl[j])) - REACH) <= TOL for j in walk)}; "
              f"cosine + lambda x inliers: " + ", ".join(f"{lam} {n}" for lam, n in best.items())
              + f"  ({t_feat:.1f} ms a frame for keypoints, {t_pair:.1f} ms a pair, this machine)")
        on = np.array([inl[j][REACH - TOL:REACH + TOL + 1].max() for j in walk])
        off = np.array([max(v.inliers(fr[j], fl[i]) for i in range(j + 40 - TOL, j + 40 + TOL + 1))
                        for j in CUT])
        print(f"    most inliers with the 5 route frames around: on the route median {np.median(on):.0f} "
              f"(10th percentile {np.percentile(on, 10):.0f}); detour_a's cut, around where the path "
              f"carries it on, median {np.median(off):.0f} (90th {np.percentile(off, 90):.0f})")
        for thr in (6, 7, 8, 10):
            low = on < thr
            runs = int(np.sum(np.convolve(low, np.ones(3, int), "valid") == 3))
            print(f"    below {thr}: {low.mean():.0%} of on-route frames ({runs} runs of 3), "
                  f"{np.mean(off < thr):.0%} of the cut's")


class _Verification:
    """What the patched matcher sees: the route's keypoints (the first frames embedded
    in a walk run are the route's, recorded before the walk), the newest walk frame's,
    and the matcher's last answer."""

    def __init__(self, verifier: Verifier, beta: float, min_inliers: int) -> None:
        self.v, self.beta, self.min_inliers = verifier, beta, min_inliers
        self.start(0)

    def start(self, n_route: int) -> None:
        self.n_route, self.route, self.frame, self.last = n_route, [], None, None

    def shortfall(self) -> float:
        if self.last is None or self.frame is None:
            return 0.0
        lo, hi = max(0, self.last - 1), min(len(self.route), self.last + 4)
        best = max((self.v.inliers(self.frame, self.route[i]) for i in range(lo, hi)), default=0)
        return min(1.0, max(0.0, (self.min_inliers - best) / self.min_inliers))


class _VerifyingEmbedder:
    """The real (cached) embedder, remembering each frame's keypoints on the way."""

    def __init__(self, inner, ver: _Verification) -> None:
        self._inner, self._ver = inner, ver

    def embed(self, image: np.ndarray) -> np.ndarray:
        feats = self._ver.v.of(image)
        if len(self._ver.route) < self._ver.n_route:
            self._ver.route.append(feats)
        else:
            self._ver.frame = feats
        return self._inner.embed(image)

    def __getattr__(self, name):
        return getattr(self._inner, name)


def walks_study(emb: Embedder, beta: float, min_inliers: int) -> None:
    import guidance_walks as gw

    from intoer_app.evaluation.embed_cache import CachedEmbedder
    from intoer_app.evaluation.protocols import all_walks
    from intoer_app.match.online import OnlineFlowMatcher
    from intoer_app.match.stream import BIG
    from intoer_app.nav.policy import PolicySettings

    ver = _Verification(Verifier("sift"), 0.0, min_inliers)
    costs, push = OnlineFlowMatcher._matching_costs, OnlineFlowMatcher.push

    def verified_costs(self, z, frames, real, novelty_):
        sim, col_cost, d, hid = costs(self, z, frames, real, novelty_)
        delta = int(round(ver.beta * ver.shortfall() * self.params.scale))
        return sim, col_cost, (np.where(d < BIG, d + delta, d) if delta else d), hid

    def remembering_push(self, desc, timestamp=0.0, motion=None):
        res = push(self, desc, timestamp, motion)
        ver.last = res.route_index
        return res

    OnlineFlowMatcher._matching_costs, OnlineFlowMatcher.push = verified_costs, remembering_push
    cached = _VerifyingEmbedder(CachedEmbedder(emb), ver)
    keys = ("matcher_precision", "matcher_recall", "matcher_f1", "off_delay", "back_delay",
            "claimed_off_after_due", "placed_while_off", "false_off", "position", "landmark")
    print(f"\nhonest walks of the tuning set, SIFT check below {min_inliers} inliers, beta {beta} "
          "(shipped -> prototype, the figures that differ):")
    f1 = [[], []]
    for w in (w for w in all_walks(GP.parent) if w.dataset == "gp_day"):
        scores = []
        for b in (0.0, beta):
            ver.beta = b
            ver.start(len(w.route_frames))
            scores.append(gw.run_one(w, cached, PolicySettings()).scores)
            assert len(ver.route) == len(w.route_frames), "a route frame was not embedded"
        f1[0].append(scores[0]["matcher_f1"])
        f1[1].append(scores[1]["matcher_f1"])
        diff = [f"{k} {_fmt(scores[0][k])} -> {_fmt(scores[1][k])}" for k in keys if scores[0][k] != scores[1][k]]
        print(f"  {w.name}: {'; '.join(diff) or 'the same'}")
    print(f"  mean F1 {np.mean(f1[0]):.3f} -> {np.mean(f1[1]):.3f} over {len(f1[0])} walks")


def _fmt(x) -> str:
    return f"{x:.3f}" if isinstance(x, float) else str(x)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", action="store_true", help="also run the tuning set's honest walks with the prototype")
    ap.add_argument("--beta", type=float, default=0.1, help="cost of a frame with no inliers (distance units)")
    ap.add_argument("--inliers", type=int, default=10, help="inliers at which a frame is fully verified")
    a = ap.parse_args(argv)
    if not (GP / "day_left").is_dir():
        print(f"skipped: {GP} is not here (../shared/datasets)")
        return 0
    emb = Embedder()
    frames_study(emb)
    if a.walks:
        walks_study(emb, a.beta, a.inliers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
