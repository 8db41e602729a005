"""Evaluation: the field's metrics and the accuracy studies.

- ``metrics.py``: ground truth (``load_gt``) and ``evaluate`` (seed 002 Eq. 1-3, Table 4,
  recall@1, recall at 100 % precision, AUC-PR), pure functions on arrays;
- ``runner.py``: runs a matcher over db/query descriptors the way a walk does;
- ``descriptors.py``: per-folder descriptor cache (``$INTOER_CACHE_DIR``);
- ``plots.py``: PR curve and similarity-matrix PNGs with OpenCV;
- ``intoer eval`` (``commands/eval.py``) ties them together; ``benchmarks/study_*.py``
  are the studies written up in ``docs/accuracy.md``.
"""
