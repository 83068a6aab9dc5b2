#!/usr/bin/env bash
# The GPU step of CI: bash .ci/gpu.sh, from the repository root, after the other steps (it
# rebuilds target/release/tetcast with the `gpu` feature). Installs Mesa's software Vulkan
# (lavapipe: mesa-vulkan-drivers, with the Vulkan loader) with apt-get when no Vulkan driver
# is there, lints the `gpu` feature, then runs the GPU backend's tests (tests/gpu.rs: its
# images against the CPU's, through the library and through the real binary's --backend).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! compgen -G "/usr/share/vulkan/icd.d/lvp_icd*.json" >/dev/null \
    || ! compgen -G "/usr/lib/*/libvulkan.so.1" >/dev/null; then
    echo ".ci/gpu.sh: installing mesa-vulkan-drivers and libvulkan1"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi
# The feature's code (the library's render::gpu, the CLI's --backend, tests/gpu.rs); the
# rest was linted and tested without the feature by .ci/run.
cargo clippy --features gpu --lib --bins --test gpu -- -D warnings
cargo test --release --features gpu --test gpu
