#!/usr/bin/env bash
# How long the viewer's cook view of the Cook showcase takes to converge visually (issue 6,
# item 9).
#
#   bench/viewer_convergence.sh [FRAMES] [THREADS]     (default 128 frames, 2 threads)
#
# The viewer renders `scenes/cook-showcase.toml` headless with `--integrator cook` at its
# default 800×512, one sample per pixel per frame, and dumps the frames at 1, 2, 4, … spp.
# "Converged visually" is measured the way shared/refs/README.md measures a render against a
# reference, each N-spp frame against the 2N-spp frame of the same run (`prism compare`):
# the relative luminance error of 8×8 blocks (the references' measure) and of single pixels
# (`--block 1`: the noise one sees), mean and 95th percentile. The first N whose errors are
# within the whitted_classic tolerance (mean ≤ 1.5 %, p95 ≤ 3 %) is where the image stops
# changing visibly at that scale; its time is N × the viewer's rendering milliseconds per
# frame (the dumps' own time left out).
#
# Outputs go to ${CARGO_TARGET_DIR:-target}/viewer-convergence/; the table is printed.
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${1:-128}
THREADS=${2:-2}
TARGET=${CARGO_TARGET_DIR:-target}
OUT="$TARGET/viewer-convergence"
mkdir -p "$OUT"
cargo build --release -q -p prism
PRISM="$TARGET/release/prism"

dumps=()
n=1
while [ "$n" -le "$FRAMES" ]; do
    dumps+=(--dump-frame "$((n - 1))" "$OUT/spp-$n.exr")
    n=$((n * 2))
done
summary=$("$PRISM" view --headless scenes/cook-showcase.toml --integrator cook \
    --frames "$FRAMES" --threads "$THREADS" "${dumps[@]}" 2>&1 | tail -1)
echo "$summary"
# "… (X ms per frame, Y ms rendering)"
ms=$(sed -E 's/.* ([0-9.]+) ms rendering.*/\1/' <<<"$summary")

printf '\n| spp | seconds | 8×8 blocks: mean | p95 | pixels: mean | p95 |\n|---:|---:|---:|---:|---:|---:|\n'
field() { sed -E "s/.*\"$1\":([0-9.eE+-]+).*/\1/" <<<"$2"; }
n=1
while [ $((2 * n)) -le "$FRAMES" ]; do
    blocks=$("$PRISM" compare "$OUT/spp-$n.exr" "$OUT/spp-$((2 * n)).exr" --json)
    pixels=$("$PRISM" compare "$OUT/spp-$n.exr" "$OUT/spp-$((2 * n)).exr" --block 1 --json)
    awk -v n="$n" -v ms="$ms" \
        -v bm="$(field block_error_mean "$blocks")" -v bp="$(field block_error_p95 "$blocks")" \
        -v pm="$(field block_error_mean "$pixels")" -v pp="$(field block_error_p95 "$pixels")" \
        'BEGIN { printf "| %d | %.1f | %.2f %% | %.2f %% | %.2f %% | %.2f %% |\n",
                 n, n * ms / 1000, 100 * bm, 100 * bp, 100 * pm, 100 * pp }'
    n=$((2 * n))
done
