#!/usr/bin/env bash
# One-time set-up of a development / CI checkout on Debian or Raspberry Pi OS:
# system packages (espeak-ng for speech, python3-venv, a C compiler for the matcher's
# compiled step), a virtual environment in .venv,
# and the project installed into it. Safe to run again; it only adds what is missing.
#   INTOER_EXTRAS=test,build  pip extras to install (default: test)
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""
if [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1; then SUDO="sudo"; fi

need_apt=()
command -v espeak-ng >/dev/null 2>&1 || need_apt+=(espeak-ng)
python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || need_apt+=(python3-venv)
command -v cc >/dev/null 2>&1 || need_apt+=(gcc libc6-dev)
if [ ${#need_apt[@]} -gt 0 ]; then
    if command -v apt-get >/dev/null 2>&1; then
        echo "setup: installing system packages: ${need_apt[*]}"
        $SUDO apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
    else
        echo "setup: please install ${need_apt[*]} (no apt-get here)" >&2
        exit 1
    fi
fi

python3 - <<'PY'
import sys
if sys.version_info < (3, 11):
    sys.exit(f"setup: Python 3.11+ is needed, this is {sys.version.split()[0]}")
PY

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
extras="${INTOER_EXTRAS:-test}"
.venv/bin/python -m pip install -q -e ".[${extras}]" 2>&1 \
    | grep -v -E "^WARNING: Location|^[[:space:]]*$|BuildBackendWarning|^ *!!$|^ *\*+$|same$|name as your package|with strategy, WheelFile" \
    || true
.venv/bin/python -c "import intoer_app, onnxruntime, ortools, cv2" \
    || { echo "setup: the installation is incomplete" >&2; exit 1; }
kernel=$(.venv/bin/python -c "from intoer_app.match import kernel; print('compiled' if kernel.available() else 'numpy (no C compiler at install)')")
# this script installs a C compiler, so without the compiled loops their build failed:
# pip's optional build says nothing, and the kernel's tests would skip
if [ "${kernel}" != compiled ] && [ "${INTOER_KERNEL:-}" != numpy ] && command -v cc >/dev/null 2>&1; then
    echo "setup: intoer_app/match/_kernel.c did not build with this machine's C compiler ('.venv/bin/python -m pip install -v -e .' shows why)" >&2
    exit 1
fi
echo "setup: ready (.venv, extras: ${extras}, matcher step: ${kernel})"
