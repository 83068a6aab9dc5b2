#!/usr/bin/env bash
# capi/ci.sh: build the C ABI (libtetcast_c), run its Rust tests (the header is current, the
# ABI's errors, images equal to the Rust API's), then compile and run the C, C++ and Fortran
# solver examples and compare their images with the `tetcast` command's, float by float.
#
# Run from the repository root: capi/ci.sh. Uses $CARGO_TARGET_DIR (default: target/ of
# the repository, shared with the root build). Fortran: gfortran is installed with apt-get
# when missing and running as root; otherwise the run fails with a SKIPPED line, unless
# TETCAST_ALLOW_NO_FORTRAN=1.
set -euo pipefail

cd "$(dirname "$0")/.."
root=$PWD
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target}
lib=$CARGO_TARGET_DIR/release
work=$(mktemp -d "${TMPDIR:-/tmp}/tetcast-capi-ci.XXXXXX")
trap 'rm -rf "$work"' EXIT
scene=$root/capi/examples/heat.scene.json
# No fused multiply-add contraction: the three languages then do the same IEEE operations.
cflags=(-O2 -ffp-contract=off -I"$root/capi/include")
libs=(-lm -lpthread -ldl)

t_all=$(date +%s%N)
t_last=$t_all
lap() {
    local now ms
    now=$(date +%s%N)
    ms=$(((now - t_last) / 1000000))
    printf 'capi/ci.sh: %-50s %4d.%01d s\n' "$1" $((ms / 1000)) $((ms % 1000 / 100))
    t_last=$now
}

# The CLI (the comparisons render with it): TETCAST_BIN when the caller gives one (.ci/run
# passes the binary `cargo test --release` built), else built here.
if [ -z "${TETCAST_BIN:-}" ] || [ ! -x "$TETCAST_BIN" ]; then
    cargo build --release --quiet --bin tetcast
    TETCAST_BIN=$CARGO_TARGET_DIR/release/tetcast
fi
lap "tetcast CLI ($TETCAST_BIN)"
(cd capi && cargo build --release --quiet)
lap "libtetcast_c built (static and shared)"
if ! (cd capi && cargo test --release --quiet) >"$work/test.log" 2>&1; then
    tail -60 "$work/test.log" >&2
    echo "capi/ci.sh: FAILED: cargo test --release in capi/" >&2
    exit 1
fi
grep '^test result' "$work/test.log"
lap "capi Rust tests (header, ABI, images)"

# The comparison tool and the headers compiled strictly as C and C++.
cc -std=c99 -Wall -Wextra -Werror "${cflags[@]}" capi/examples/compare.c -lm -o "$work/compare"
printf '#include "tetcast.h"\nint main(void) { return tetcast_last_error()[0]; }\n' >"$work/h.c"
cc -std=c99 -pedantic -Wall -Wextra -Werror "${cflags[@]}" "$work/h.c" "$lib/libtetcast_c.a" "${libs[@]}" -o "$work/h"
"$work/h"

# C, linked to the shared library (the C++ and Fortran examples use the static one).
cc -std=c99 -Wall -Wextra -Werror "${cflags[@]}" capi/examples/solver.c -L"$lib" -ltetcast_c \
    -Wl,-rpath,"$lib" "${libs[@]}" -o "$work/solver_c"
c++ -std=c++11 -Wall -Wextra -Werror "${cflags[@]}" capi/examples/solver.cpp "$lib/libtetcast_c.a" \
    "${libs[@]}" -o "$work/solver_cpp"
# The per-step benchmark (capi/README.md): compiled here, run by hand.
cc -std=c99 -Wall -Wextra -Werror "${cflags[@]}" capi/examples/bench.c "$lib/libtetcast_c.a" "${libs[@]}" \
    -o "$work/bench"
# The automatic scene, the bounds and partial scenes from C (capi/tests/partial.c).
cc -std=c99 -Wall -Wextra -Werror "${cflags[@]}" capi/tests/partial.c "$lib/libtetcast_c.a" "${libs[@]}" \
    -o "$work/partial"
"$work/partial" "$work"
lap "C and C++ examples compiled, C partial-scene checks"

have_fortran=1
if ! command -v gfortran >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "capi/ci.sh: installing gfortran (apt-get)"
        if ! apt-get install -y -qq gfortran >/dev/null 2>&1; then
            apt-get update -qq >/dev/null 2>&1 || true
            apt-get install -y -qq gfortran >/dev/null 2>&1 || true
        fi
    fi
fi
if command -v gfortran >/dev/null; then
    gfortran -std=f2008 -Wall -Werror -J "$work" "${cflags[@]}" capi/examples/solver.f90 "$lib/libtetcast_c.a" \
        "${libs[@]}" -o "$work/solver_f90"
    lap "Fortran example compiled"
else
    echo "capi/ci.sh: *** SKIPPED: the Fortran example (no gfortran, and it could not be installed) ***"
    [ "${TETCAST_ALLOW_NO_FORTRAN:-0}" = 1 ] || exit 1
    have_fortran=0
fi

steps=10
mkdir -p "$work/c" "$work/cpp" "$work/f90"
"$work/solver_c" "$scene" "$work/c" $steps
lap "C solver ($steps steps, $((steps + 1)) frames)"
# The CLI renders the mesh and field the C example wrote at its first and last steps.
for tag in first last; do
    "$TETCAST_BIN" render "$work/c/heat_$tag.vtk" --scene "$scene" \
        -o "$work/cli_$tag.png" --raw "$work/cli_$tag.npy" --quiet
    "$work/compare" "$work/cli_$tag.npy" "$work/c/frame_$tag.raw" 1e-6
done
lap "C frames vs tetcast render (CLI)"
"$work/solver_cpp" "$scene" "$work/cpp" $steps
for tag in first last; do "$work/compare" "$work/c/frame_$tag.raw" "$work/cpp/frame_$tag.raw" 1e-6; done
lap "C++ solver, frames vs C"
if [ $have_fortran = 1 ]; then
    "$work/solver_f90" "$scene" "$work/f90" $steps
    for tag in first last; do "$work/compare" "$work/c/frame_$tag.raw" "$work/f90/frame_$tag.raw" 1e-6; done
    lap "Fortran solver, frames vs C"
fi
for d in c cpp f90; do
    [ $d = f90 ] && [ $have_fortran = 0 ] && continue
    n=$(find "$work/$d" -name 'frame_*.png' | wc -l)
    [ "$n" = $((steps + 1)) ] || { echo "capi/ci.sh: FAILED: $d wrote $n PNG frames, not $((steps + 1))" >&2; exit 1; }
done
t_last=$t_all
lap "all passed, total"
