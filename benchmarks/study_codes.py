"""Studies (c) and (f): descriptor normalization and int8 vs fp32.

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/study_codes.py

All variants use the shipped cut (blocks 7+10) and the shipped selection (the 8192
indices stored in ``models/manifest.json``), so only the number representation changes:

(f) network precision and code, each with the app's standardization (route stats +
    causal running query stats):
    ``fp32``: PyTorch fp32 outputs (``study_features.py``); ``int8 float``: the shipped
    int8 ONNX model's outputs before the 8-bit code; ``int8 + affine`` (shipped): decode of
    the stored uint8 code; ``int8 + Eq. 4``: per-image min-max uint8 (code / 255).
(c) normalization, on fp32 and on the shipped int8 values:
    ``none``: plain cosine of the raw values (standardization switched off: mean 0,
    std 1, prior that never fades); ``Eq. 4 alone``: per-image min-max uint8 cast then
    plain cosine (the paper's descriptor); ``Eq. 4 + online std``: Eq. 4 then the app's
    per-traverse standardization with online statistics; ``online std``: the app;
    ``oracle std``: each traverse standardized with its own whole-traverse mean/std
    (not available to a live walk; the upper bound for the statistics).
Matcher: online flow, FlowParams defaults (c = auto), ``solver='dp'``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_common as sc  # noqa: E402
from intoer_app.embed import code as codes  # noqa: E402
from intoer_app.match.params import FlowParams  # noqa: E402

PAIRS = ("gp_right_vs_left", "gp_night_vs_day", "corridor", "nordland_300")


def oracle(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float64)
    return ((x - x.mean(0)) / np.maximum(x.std(0), 1e-6)).astype(np.float32)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", default=",".join(PAIRS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/intoer_study/codes.json"))
    a = ap.parse_args(argv)
    pairs = [p for p in a.pairs.split(",") if p]
    from intoer_app.embed.embedder import Embedder

    emb = Embedder()
    if list(emb.manifest["cut"]["blocks"]) != [7, 10]:
        sys.exit("study_codes expects the shipped cut 7+10")
    sel = emb.bundle.indices
    sets = sorted({s for p in pairs for s in sc.PAIRS[p][:2]})
    sc.ensure_features(sets)
    fp32 = {s: sc.load_features(s)["full"][:, sel].astype(np.float32) for s in sets}
    i8f = {s: sc.app_codes(s, emb, "float")[0] for s in sets}
    i8c = {s: emb.decode(sc.app_codes(s, emb, "codes")[0]) for s in sets}
    valid = {s: sc.app_codes(s, emb, "codes")[1] for s in sets}  # frames the app skips, for every variant
    base = FlowParams(solver="dp")
    off = base.with_(prior_frames=1e12)  # standardization switched off (prior never fades)
    variants = {
        "fp32 / online std": ("app", fp32),
        "int8 float / online std": ("app", i8f),
        "int8 + affine code / online std (shipped)": ("app", i8c),
        "int8 + Eq. 4 code / online std": ("app", {s: codes.minmax_decode(codes.minmax_encode(v)) for s, v in i8f.items()}),
        "fp32 / none": ("off", fp32),
        "fp32 / Eq. 4 alone": ("off", {s: codes.minmax_decode(codes.minmax_encode(v)) for s, v in fp32.items()}),
        "fp32 / Eq. 4 + online std": ("app", {s: codes.minmax_decode(codes.minmax_encode(v)) for s, v in fp32.items()}),
        "fp32 / oracle std": ("off", {s: oracle(v) for s, v in fp32.items()}),
        "int8 + affine / none": ("off", i8c),
        "int8 + affine / oracle std": ("off", {s: oracle(v) for s, v in i8c.items()}),
    }
    res: dict = {}
    for name, (mode, feats) in variants.items():
        for p in pairs:
            db_name, q_name, _ = sc.PAIRS[p]
            db, q, gt = feats[db_name], feats[q_name], sc.gt_for(p)
            if mode == "app":
                m = sc.run("online", db, q, gt, base, valid=(valid[db_name], valid[q_name]))
            else:
                d = db.shape[1]
                m = sc.run_fixed_stats("online", db, q, gt, off, np.zeros(d, np.float32), np.ones(d, np.float32),
                                       valid=(valid[db_name], valid[q_name]))
            res.setdefault(name, {})[p] = m
        print(f"{name}: " + " ".join(f"{p} R@1 {sc.fmt(res[name][p]['recall_at_1'], 2)} F1 {sc.fmt(res[name][p]['f1'], 2)}"
                                     for p in pairs), file=sys.stderr, flush=True)
    sc.write_json(a.out, {"flow_params": base.__dict__, **res})
    print("cells recall@1 / online F1 / AUC-PR\n")
    print("| descriptor / normalization | " + " | ".join(pairs) + " | mean F1 |\n|" + "---|" * (len(pairs) + 2))
    for name, r in res.items():
        print(f"| {name} | " + " | ".join(f"{sc.fmt(r[p]['recall_at_1'], 2)} / {sc.fmt(r[p]['f1'], 2)} / {sc.fmt(r[p]['auc_pr'], 2)}"
                                          for p in pairs) + f" | {np.mean([r[p]['f1'] or 0 for p in pairs]):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
