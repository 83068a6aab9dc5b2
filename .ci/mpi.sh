#!/usr/bin/env bash
# The MPI step of CI: bash .ci/mpi.sh, from the repository root, after the other steps (it
# rebuilds target/release/tetcast with the `mpi` feature). Installs Open MPI and libclang
# (rsmpi's bindings are made by bindgen) with apt-get when missing, lints the `mpi` feature,
# then runs the MPI tests: the real binary under `mpirun --allow-run-as-root --oversubscribe`
# on loopback, 1 to 8 ranks, and the Python module's render_distributed with mpi4py.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v mpirun >/dev/null || ! command -v mpicc >/dev/null \
    || ! compgen -G "/usr/lib/llvm-*/lib/libclang*.so*" >/dev/null; then
    echo ".ci/mpi.sh: installing openmpi-bin, libopenmpi-dev and libclang-dev"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq openmpi-bin libopenmpi-dev libclang-dev >/dev/null
fi
# The feature's code (the library's mpi module, the CLI's MPI start, tests/mpi.rs); the
# rest was linted and tested without the feature by .ci/run.
cargo clippy --features mpi --lib --bins --test mpi -- -D warnings
cargo test --release --features mpi --test mpi
# The Python module with mpi4py (python/ci.sh made the venv and installed the module).
VENV=target/pyvenv
if [ -x "$VENV/bin/python" ]; then
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check mpi4py==4.1.2
    TETCAST_MPI=1 "$VENV/bin/python" -m pytest -q -p no:cacheprovider python/tests/test_mpi4py.py
else
    echo ".ci/mpi.sh: no $VENV (run python/ci.sh first)" >&2
    exit 1
fi
