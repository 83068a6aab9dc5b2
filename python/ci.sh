#!/usr/bin/env bash
# The Python module's CI step: bash python/ci.sh, from the repository root.
#
# A venv under target/pyvenv (kept between runs) with pinned maturin, pytest, numpy and
# pyvista from PyPI; the CLI for the tests that compare with it (TETCAST_BIN: taken as
# given when the caller sets it, e.g. to the binary `cargo test --release` built; else
# built with cargo, incremental); the module built by pip (maturin) in the same target
# directory (same release profile and dependency versions: the compiled dependencies are
# reused); then pytest. Needs python3 >= 3.9 (python3-venv is installed with apt-get when
# `python3 -m venv` does not work) and a Rust toolchain.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
START=$SECONDS
last=$SECONDS
lap() {
    echo "python/ci.sh: $1: $((SECONDS - last)) s"
    last=$SECONDS
}

PY=${PYTHON:-python3}
VENV=$ROOT/target/pyvenv
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import sys" 2>/dev/null; then
    rm -rf "$VENV"
    if ! "$PY" -m venv "$VENV" 2>/dev/null; then
        echo "python/ci.sh: '$PY -m venv' failed; installing python3-venv"
        rm -rf "$VENV"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv python3-dev >/dev/null
        "$PY" -m venv "$VENV"
    fi
fi
export PATH="$VENV/bin:$PATH"
export PIP_DISABLE_PIP_VERSION_CHECK=1
python -m pip install -q maturin==1.16.0 pytest==9.0.3 numpy==2.4.6 pyvista==0.49.3
lap "venv and test dependencies"

# The CLI (tests compare with its output), in the root build's target directory.
CLI_TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
if [ -n "${TETCAST_BIN:-}" ] && [ -x "$TETCAST_BIN" ]; then
    echo "python/ci.sh: CLI: TETCAST_BIN=$TETCAST_BIN"
else
    CARGO_TARGET_DIR=$CLI_TARGET nice cargo build --release --quiet --bin tetcast
    export TETCAST_BIN=$CLI_TARGET/release/tetcast
    lap "cargo build --release (CLI)"
fi

# The module: pip install ./python (maturin), in the same target directory: the same
# release profile and dependency versions, so the CLI's compiled dependencies are reused.
CARGO_TARGET_DIR=$CLI_TARGET nice python -m pip install -q --no-build-isolation \
    --force-reinstall --no-deps ./python
lap "pip install ./python"

# From the repository root, so that `import tetcast` is the installed package.
python -m pytest -q -p no:cacheprovider python/tests
lap "pytest"
echo "python/ci.sh: total $((SECONDS - START)) s"
