#!/usr/bin/env bash
# Create .venv and install everything dancebench needs, Debian packages included.
# Idempotent: packages already present are not reinstalled.
set -euo pipefail
cd "$(dirname "$0")/.."

DEBIAN_PACKAGES="libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libopengl0 libgles2 libosmesa6 libsndfile1 chromium fluidsynth fluid-soundfont-gm"
missing=""
for p in $DEBIAN_PACKAGES; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
    if [ "$(id -u)" = 0 ]; then
        echo "setup: installing Debian packages:$missing"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing
    else
        echo "setup: missing Debian packages:$missing (run as root, or: sudo apt-get install$missing)" >&2
        exit 1
    fi
fi

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
.venv/bin/python -m pip install -q -e '.[dev,peers]'
# aniposelib 0.7.2 without its dependencies: it requires opencv-contrib-python, which would
# replace the headless build above (its other needs come with the peers extra); 0.8
# triangulates through jax. See docs/plugins.md.
.venv/bin/python -m pip install -q --no-deps 'aniposelib==0.7.2'
touch .venv/.installed
