#!/usr/bin/env bash
# All set-up, then the whole test suite. Tests that need ../shared/datasets skip (and
# say why) when it is absent. The build extra (torch, CPU) is installed so the model
# export is tested too; INTOER_EXTRAS=test skips that download.
set -euo pipefail
cd "$(dirname "$0")/.."
INTOER_EXTRAS="${INTOER_EXTRAS:-test,build}" bash scripts/setup.sh
exec .venv/bin/python -m pytest -q -rs "$@"
