#!/usr/bin/env bash
# The viewer in a real browser (tests/browser/test_view.py): Debian's headless Chromium driven
# by Playwright from PyPI (its own browser download is never used: the test launches
# /usr/bin/chromium). Installs chromium with apt-get when it is missing, makes a venv under
# target/, and runs the test against $TETCAST_BIN (default target/release/tetcast).
set -euo pipefail
cd "$(dirname "$0")/.."
export TETCAST_BIN=${TETCAST_BIN:-$PWD/target/release/tetcast}
if [ ! -x "$TETCAST_BIN" ]; then
    cargo build --release
fi
if ! command -v chromium >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi
venv=target/browser-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import sys" 2>/dev/null; then
    rm -rf "$venv"
    if ! python3 -m venv "$venv" 2>/dev/null; then
        rm -rf "$venv"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
        python3 -m venv "$venv"
    fi
fi
export PIP_DISABLE_PIP_VERSION_CHECK=1
"$venv/bin/pip" install -q playwright==1.66.1 pytest==9.2.0
CHROMIUM=$(command -v chromium) "$venv/bin/python" -m pytest tests/browser -q -p no:cacheprovider
