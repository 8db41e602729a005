"""The matcher's compiled loops (``intoer_app/match/_kernel.c``); everything else about the
package is in ``pyproject.toml``. ``optional``: without a C compiler the install still
succeeds and the matcher runs numpy (``intoer_app/match/kernel.py``). The library picks
its SSE4.1 / AVX2 versions itself when it loads (``_kernel.c``), so no flag here ties a
build to the CPU it was built on."""

from setuptools import Extension, setup

setup(ext_modules=[Extension("intoer_app.match._kernel", ["intoer_app/match/_kernel.c"],
                             extra_compile_args=["-O3"], optional=True)])
