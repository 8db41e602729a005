"""Metrics against values worked out by hand (seed 002 Eq. 1-3, Table 4)."""

from pathlib import Path

import numpy as np
import pytest

from intoer_app.errors import IntoerError
from intoer_app.evaluation.metrics import GroundTruth, evaluate, load_gt, pr_curve

# q:     0      1      2     3      4     5
# GT:  [0,2] [1,3]    -1   [5,5]   -1  [7,9]
# pred:  1      5      4    -1     -1     9
#        TP   FP(e=2) FP    FN     TN    TP
GT = GroundTruth(np.array([0, 1, -1, 5, -1, 7]), np.array([2, 3, -1, 5, -1, 9]))
PRED = np.array([1, 5, 4, -1, -1, 9])
SCORES = np.array([0.9, 0.5, 0.7, 0.99, 0.1, 0.8])
BEST = np.array([2, 5, 4, 5, 0, 6])


def test_counts_precision_recall_f1():
    m = evaluate(PRED, GT)
    assert (m["tp"], m["fp"], m["fn"], m["tn"]) == (2, 2, 1, 1)
    assert m["precision"] == pytest.approx(0.5)
    assert m["recall"] == pytest.approx(2 / 3)
    assert m["f1"] == pytest.approx(4 / 7)
    assert m["n_queries"] == 6 and m["n_matched"] == 4
    # without scores the sweep metrics are undefined, not invented
    assert m["auc_pr"] is None and m["recall_at_100p"] is None and m["max_f1"] is None


def test_index_error_and_within5():
    m = evaluate(PRED, GT)
    assert m["mean_index_error"] == pytest.approx(2 / 3)  # errors 0, 2, 0
    assert m["precision_within_5"] == pytest.approx(3 / 4)  # q2 (no true match) counts as wrong
    far = evaluate(np.array([1, 9, -1, -1, -1, 9]), GT)  # q1: nearest true index 3 -> error 6
    assert far["mean_index_error"] == pytest.approx(2.0)
    assert far["precision_within_5"] == pytest.approx(2 / 3)


def test_recall_at_1_uses_unthresholded_best():
    assert evaluate(PRED, GT, best_index=BEST)["recall_at_1"] == pytest.approx(0.5)
    # falling back on pred_index: q0, q5 right, q3 rejected -> 2 of 4
    assert evaluate(PRED, GT)["recall_at_1"] == pytest.approx(0.5)
    assert evaluate(PRED, GT, best_index=np.array([0, 1, 0, 5, 0, 8]))["recall_at_1"] == 1.0


def test_sweep_by_hand():
    c = pr_curve(PRED, GT, SCORES)
    # accepted in order q0(TP) q5(TP) q2(FP) q1(FP); rejected q3 never accepted
    np.testing.assert_allclose(c["precision"], [1, 1, 2 / 3, 0.5])
    np.testing.assert_allclose(c["recall"], [0.25, 0.5, 0.5, 2 / 3])
    m = evaluate(PRED, GT, SCORES)
    assert m["recall_at_100p"] == pytest.approx(0.5)
    assert m["auc_pr"] == pytest.approx(0.25 + 0.25 + (1 / 6) * 0.5)
    assert m["max_f1"] == pytest.approx(2 / 3)
    # lowest threshold reproduces the unswept operating point
    assert c["precision"][-1] == pytest.approx(m["precision"])
    assert c["recall"][-1] == pytest.approx(m["recall"])


def test_tied_scores_accepted_together_and_wrong_top_gives_zero():
    gt = GroundTruth(np.array([0, 10]), np.array([2, 12]))
    m = evaluate(np.array([1, 0]), gt, np.array([0.5, 0.5]))
    assert m["recall_at_100p"] == 0.0  # the only threshold accepts the FP too
    m = evaluate(np.array([1, 0]), gt, np.array([0.4, 0.6]))
    assert m["recall_at_100p"] == 0.0 and m["max_f1"] == pytest.approx(2 / 3)


def test_all_rejected():
    m = evaluate(np.array([-1, -1]), GT_small := GroundTruth(np.array([0, -1]), np.array([1, -1])),
                 np.zeros(2))
    assert m["precision"] is None and m["recall"] == 0.0 and m["tn"] == 1
    assert m["recall_at_100p"] == 0.0 and m["mean_index_error"] is None
    assert len(GT_small) == 2


def test_length_mismatch_is_user_error():
    with pytest.raises(IntoerError, match="6 queries"):
        evaluate(np.array([1, 2]), GT)


def test_load_gt_roundtrip_and_errors(tmp_path: Path):
    f = tmp_path / "gt.csv"
    f.write_text("query_index,db_index_lo,db_index_hi\n0,0,2\n1,-1,-1\n2,3,5\n")
    gt = load_gt(f)
    np.testing.assert_array_equal(gt.lo, [0, -1, 3])
    np.testing.assert_array_equal(gt.hi, [2, -1, 5])
    bad = {"0,0\n": "3 columns", "0,a,2\n": "non-integer", "1,0,2\n": "expected 0",
           "0,3,2\n": "bad range", "0,-1,4\n": "bad range", "": "no ground-truth"}
    for text, what in bad.items():
        f.write_text(text)
        with pytest.raises(IntoerError, match=what) as err:
            load_gt(f)
        assert str(f) in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(IntoerError, match="cannot read"):
        load_gt(tmp_path / "missing.csv")


def test_drop_db_remaps():
    gt = GroundTruth(np.array([0, 3, 4, 8, 2, -1]), np.array([2, 5, 6, 9, 9, -1]))
    d = gt.drop_db(3, 7)  # route frames 3,4,5,6 removed; 7 -> 3, 8 -> 4, 9 -> 5
    np.testing.assert_array_equal(d.lo, [0, -1, -1, 4, 2, -1])
    np.testing.assert_array_equal(d.hi, [2, -1, -1, 5, 5, -1])
    d0 = gt.drop_db(0, 3)
    np.testing.assert_array_equal(d0.lo, [-1, 0, 1, 5, 0, -1])
    np.testing.assert_array_equal(d0.hi, [-1, 2, 3, 6, 6, -1])


def test_real_gt_file_loads():
    f = Path(__file__).resolve().parents[2] / "shared" / "datasets" / "gardens_point_walking" / "gt_offroute_db_first100.csv"
    if not f.exists():
        pytest.skip("../shared/datasets not present")
    gt = load_gt(f)
    assert len(gt) == 200 and int((~gt.has_match).sum()) == 98
