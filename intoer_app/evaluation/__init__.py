"""Evaluation: the field's metrics and the accuracy studies.

- ``metrics.py``: ground truth (``load_gt``) and ``evaluate`` (seed 002 Eq. 1-3, Table 4,
  recall@1, recall at 100 % precision, AUC-PR), pure functions on arrays;
- ``product_walk.py``: the one evaluation path (record a route file, ``build_pipeline``
  + ``run_walk``), used by ``intoer eval``, the benchmarks and the studies;
- ``embed_cache.py``: the embedder remembered per image (memory and disk), so reruns
  do not re-run the network;
- ``runner.py``: per-query answers (``RunResult``) and the SeqSLAM baseline's runner;
- ``descriptors.py``: the per-image code store and the per-folder row cache
  (``$INTOER_CACHE_DIR``);
- ``plots.py``: PR curve and similarity-matrix PNGs with OpenCV;
- ``intoer eval`` (``commands/eval.py``) ties them together; ``benchmarks/study_*.py``
  are the studies written up in ``docs/accuracy_history.md``.
"""
