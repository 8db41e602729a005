"""The matcher's compiled loops (``intoer_app/match/_kernel.c``); everything else about the
package is in ``pyproject.toml``. ``optional``: without a C compiler the install still
succeeds and the matcher runs numpy (``intoer_app/match/kernel.py``). The library picks
its SSE4.1 / AVX2 / AVX-512 versions itself when it loads (``_kernel.c``), so no flag here ties a
build to the CPU it was built on."""

from setuptools import Extension, setup

# -fno-wrapv undoes Python's own -fwrapv (sysconfig CFLAGS), which made the step's loops
# 30-45 % slower (gp200 0.18 -> 0.12 ms a call without it). The loops need no wrapping:
# the step's sums stay below 2^31 by construction (costs capped at 2^29, every setting
# bounded), and the off-route row wraps its sums explicitly, in unsigned arithmetic.
# -ffp-contract=off: no fused multiply-add (a Raspberry Pi's default), so the query's
# statistics round as numpy's do, to the bit; -fno-math-errno lets sqrt vectorize.
setup(ext_modules=[Extension("intoer_app.match._kernel", ["intoer_app/match/_kernel.c"],
                             extra_compile_args=["-O3", "-fno-wrapv", "-ffp-contract=off", "-fno-math-errno"],
                             libraries=["m"], optional=True)])
