#!/usr/bin/env bash
# All set-up, then the main job on the embedded default: the demo walk.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/intoer demo --out "${1:-demo-out}"
