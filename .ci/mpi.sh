#!/usr/bin/env bash
# The MPI step of CI: bash .ci/mpi.sh, from the repository root, after the other steps (it
# rebuilds target/release/tetcast with the `mpi` feature). Installs Open MPI and libclang
# (rsmpi's bindings are made by bindgen) with apt-get when missing, lints the `mpi` feature,
# then runs the MPI tests: the real binary under `mpirun --allow-run-as-root --oversubscribe`
# on loopback, 1 to 8 ranks.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v mpirun >/dev/null || ! command -v mpicc >/dev/null \
    || ! compgen -G "/usr/lib/llvm-*/lib/libclang*.so*" >/dev/null; then
    echo ".ci/mpi.sh: installing openmpi-bin, libopenmpi-dev and libclang-dev"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq openmpi-bin libopenmpi-dev libclang-dev >/dev/null
fi
cargo clippy --features mpi --all-targets -- -D warnings
cargo test --release --features mpi --test mpi --test distributed
