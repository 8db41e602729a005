"""Process-wide settings of every intoer process (intoer_app/runtime.py), each checked in
a fresh interpreter, since both act before or beside numpy's own start-up."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from intoer_app.evaluation.bench import THREAD_ENV
from intoer_app.match import kernel


def _python(code: str, **env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k not in (*THREAD_ENV, "MALLOC_MMAP_THRESHOLD_", "INTOER_KERNEL")}
    out = subprocess.run([sys.executable, "-c", code], env={**base, **env}, capture_output=True, text=True,
                         check=True)
    return out.stdout.strip()


def test_the_command_line_runs_one_blas_thread():
    """Every `intoer` process pins BLAS to one thread before numpy loads (its threads
    would spin beside onnxruntime's); an explicit setting in the environment wins."""
    probe = ("import intoer_app.cli, numpy; from intoer_app.evaluation.bench import blas_threads; "
             "print(blas_threads())")
    found = _python(probe)
    if found == "None":
        pytest.skip("no OpenBLAS / MKL found in this numpy")
    assert found == "1"
    if (os.cpu_count() or 1) > 1:
        assert _python(probe, OPENBLAS_NUM_THREADS="2") == "2"


@pytest.mark.skipif(platform.system() != "Linux" or not platform.libc_ver()[0] == "glibc",
                    reason="the mmap threshold is glibc's")
def test_the_mmap_threshold_is_fixed_only_with_the_compiled_step():
    probe = "from intoer_app.runtime import fix_mmap_threshold; print(fix_mmap_threshold())"
    if kernel.available():
        assert _python(probe) == "True"
    assert _python(probe, INTOER_KERNEL="numpy") == "False"  # its 4 MB chunks would be mapped afresh
    assert _python(probe, MALLOC_MMAP_THRESHOLD_="262144") == "False"  # the environment's wins
