"""Process-wide settings every ``intoer`` process starts with (the shell's, not the core's).

- **One BLAS thread.** The matcher's matrix-vector products are small, and OpenBLAS's own
  threads (one per core by default) spin beside onnxruntime's and the camera's: with two
  the replay loop ran 51 frames/s on the numpy step, with one 113 (`intoer bench`, 2
  cores); issue 13 saw `intoer navigate` 1.6x faster. It must be set before numpy loads,
  so this module imports nothing that loads it; an explicit setting in the environment
  wins.
- **A fixed mmap threshold (1 MB) with the compiled step.** At the free start of a long
  route the matcher holds (9 x 216k) arrays of 8 MB; glibc raises its mmap threshold
  each time such an array is freed, so the next ones come from the heap and their memory
  stays with the process. Fixed at 1 MB, the free start's arrays are mapped and given
  back when freed: peak memory on the 36k-frame route 499-503 -> 489 MB, per-frame time
  unchanged. Not with the numpy step, whose 4 MB float chunks of the cosines would then
  be mapped afresh every frame (36k: 16 -> 20 ms a frame). ``MALLOC_MMAP_THRESHOLD_`` in
  the environment wins; other C libraries than glibc are left alone.
"""

from __future__ import annotations

import ctypes
import os

BLAS_THREAD_ENV = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
MMAP_THRESHOLD = 1 << 20
_M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter


def pin_blas_threads() -> None:
    """One BLAS thread, unless the environment says otherwise (before numpy loads)."""
    for var in BLAS_THREAD_ENV:
        os.environ.setdefault(var, "1")


def fix_mmap_threshold() -> bool:
    """The 1 MB mmap threshold where the compiled step runs on glibc; whether it was set."""
    from intoer_app.match import kernel

    if "MALLOC_MMAP_THRESHOLD_" in os.environ or not kernel.available():
        return False
    try:  # the process's own symbols: libc is loaded already (no ldconfig run to find it)
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
