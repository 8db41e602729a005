#!/usr/bin/env bash
# Install intoer on a Raspberry Pi OS / Debian board (bookworm or newer: Python 3.11).
#
#   sudo deploy/install.sh [--src DIR] [--camera oak|realsense|webcam] [--no-service]
#
# Installs system packages, a venv at /opt/intoer/venv with the project (model included)
# and only the fitted camera's library (--camera, default oak; --realsense = --camera
# realsense), the OAK-D udev rule, a system user "intoer", /etc/intoer/config.toml (kept
# if present) and the systemd unit. Safe to run again to upgrade or change camera.
set -euo pipefail

SRC="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PREFIX=/opt/intoer
VENV="$PREFIX/venv"
ETC=/etc/intoer
STATE=/var/lib/intoer
CAMERA=oak
SERVICE=1

while [ $# -gt 0 ]; do
    case "$1" in
        --src) SRC="$(cd "$2" && pwd)"; shift 2 ;;
        --camera) CAMERA="${2:-}"; shift $(( $# > 1 ? 2 : 1 )) ;;
        --realsense) CAMERA=realsense; shift ;;
        --no-service) SERVICE=0; shift ;;
        -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
        *) echo "install.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
# The board installs what it runs: the fitted camera's library and no other.
case "$CAMERA" in
    oak) EXTRAS="[oak]" ;;
    realsense) EXTRAS="[realsense]" ;;
    webcam) EXTRAS="" ;;
    *) echo "install.sh: --camera wants oak, realsense or webcam, got '$CAMERA'" >&2; exit 2 ;;
esac

if [ "$(id -u)" -ne 0 ]; then
    echo "install.sh: run as root (sudo $0)" >&2
    exit 2
fi
if [ ! -f "$SRC/pyproject.toml" ]; then
    echo "install.sh: $SRC is not the intoer source folder (no pyproject.toml)" >&2
    exit 2
fi

echo "== system packages"
export DEBIAN_FRONTEND=noninteractive
apt-get update
# BLAS: libopenblas0 on bookworm; older images ship libatlas3-base instead.
BLAS=libopenblas0
apt-cache show libopenblas0 >/dev/null 2>&1 || BLAS=libatlas3-base
# gcc + libc6-dev: pip builds the matcher's compiled step on the board itself
# (intoer_app/match/_kernel.c; without them the numpy step runs, slower).
apt-get install -y --no-install-recommends \
    python3 python3-venv python3-pip python3-dev gcc libc6-dev \
    espeak-ng libespeak-ng1 alsa-utils \
    "$BLAS" libusb-1.0-0 udev \
    libgl1 libglib2.0-0
# GPIO button support where the board has it (Raspberry Pi OS).
apt-get install -y --no-install-recommends python3-gpiozero python3-lgpio 2>/dev/null || true

echo "== system user"
if ! id intoer >/dev/null 2>&1; then
    useradd --system --home-dir "$STATE" --no-create-home --shell /usr/sbin/nologin intoer
fi
for group in audio dialout video plugdev gpio; do
    if getent group "$group" >/dev/null; then
        usermod -aG "$group" intoer
    fi
done

echo "== python venv in $VENV"
mkdir -p "$PREFIX"
# --system-site-packages lets the venv see the apt gpiozero/lgpio builds for the Pi.
[ -x "$VENV/bin/python" ] || python3 -m venv --system-site-packages "$VENV"
"$VENV/bin/pip" install --upgrade pip
"$VENV/bin/pip" install "$SRC$EXTRAS"
# A camera library left from an earlier install for another camera (depthai was once
# always installed) goes: it is the largest part of the venv.
for sdk in depthai:oak pyrealsense2:realsense; do
    [ "${sdk#*:}" = "$CAMERA" ] || "$VENV/bin/pip" uninstall -y -q "${sdk%%:*}" >/dev/null 2>&1 || true
done
rm -rf "$PREFIX/src"
mkdir -p "$PREFIX/src"
cp -r "$SRC/deploy" "$PREFIX/src/"
# The model ships inside the package; an older install's copy of the same model goes
# (a different model someone put there, with its INTOER_MODEL_DIR line, is kept).
if [ -f "$PREFIX/models/manifest.json" ] \
    && cmp -s "$PREFIX/models/manifest.json" "$SRC/intoer_app/models/manifest.json"; then
    rm -rf "$PREFIX/models"
    [ -f "$ETC/intoer.env" ] && sed -i "\|^INTOER_MODEL_DIR=$PREFIX/models\$|d" "$ETC/intoer.env"
fi

echo "== OAK-D udev rule (camera for the intoer group only)"
install -m 0644 "$SRC/deploy/80-movidius.rules" /etc/udev/rules.d/80-movidius.rules
udevadm control --reload-rules
udevadm trigger || true

echo "== config and state"
install -d -m 0755 "$ETC"
if [ ! -f "$ETC/config.toml" ]; then
    install -m 0644 "$SRC/deploy/config.toml" "$ETC/config.toml"
else
    echo "keeping existing $ETC/config.toml"
fi
if [ ! -f "$ETC/intoer.env" ]; then
    cat > "$ETC/intoer.env" <<ENV
# Camera for the service (the route is $STATE/routes/current.sqlite, a symlink).
INTOER_CAMERA=$CAMERA
# e.g. --gnss /dev/serial/by-id/usb-u-blox... --session-out $STATE/sessions/latest
INTOER_EXTRA_ARGS=
# INTOER_MODEL_DIR=DIR   another model folder than the one in the package
ENV
else
    # the camera whose library was just installed is the one the service opens
    sed -i "s|^INTOER_CAMERA=.*|INTOER_CAMERA=$CAMERA|" "$ETC/intoer.env"
fi
install -d -o intoer -g intoer -m 0750 "$STATE" "$STATE/routes" "$STATE/sessions"

if [ "$SERVICE" -eq 1 ]; then
    echo "== systemd service"
    install -m 0644 "$SRC/deploy/intoer.service" /etc/systemd/system/intoer.service
    systemctl daemon-reload
    systemctl enable intoer.service
    echo "enabled; it starts at boot once $STATE/routes/current.sqlite exists"
    echo "start now with: systemctl start intoer"
fi

echo "== check"
"$VENV/bin/intoer" --version
"$VENV/bin/intoer" devices || true
echo "done."
