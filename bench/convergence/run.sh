#!/usr/bin/env bash
# Convergence of the cook integrator (issue 5, item 8): RMSE against a high-spp render of the
# same scene for 1…256 spp, Owen-scrambled Sobol vs independent random samples, and the
# log-log slope of each (−0.5 is 1/√spp).
#
#   bench/convergence/run.sh [WIDTH HEIGHT REFERENCE_SPP]    (default 200 128 4096)
#
# Outputs go to ${CARGO_TARGET_DIR:-target}/convergence/; the table is printed and written
# to table.md there.
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${1:-200}; H=${2:-128}; REF_SPP=${3:-4096}
TARGET=${CARGO_TARGET_DIR:-target}
OUT="$TARGET/convergence"
mkdir -p "$OUT"
cargo build --release -q -p prism
PRISM="$TARGET/release/prism"
SCENE=bench/convergence/glossy-dof.toml
render() { "$PRISM" render "$SCENE" --integrator cook --width "$W" --height "$H" "$@" >/dev/null 2>&1; }
if [ ! -f "$OUT/reference-$W-$H-$REF_SPP.exr" ]; then
  echo "reference: $REF_SPP spp (seed 1000)…"
  render --spp "$REF_SPP" --seed 1000 -o "$OUT/reference-$W-$H-$REF_SPP.exr"
fi
{
  echo "| spp | Sobol RMSE | independent RMSE | independent / Sobol |"
  echo "|---:|---:|---:|---:|"
} > "$OUT/table.md"
: > "$OUT/points.txt"
for spp in 1 2 4 8 16 32 64 128 256; do
  row=()
  for seq in sobol independent; do
    render --spp "$spp" --seed 7 --sequence "$seq" -o "$OUT/$seq-$spp.exr"
    r=$("$PRISM" compare "$OUT/$seq-$spp.exr" "$OUT/reference-$W-$H-$REF_SPP.exr" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["rmse"])')
    row+=("$r")
  done
  echo "$spp ${row[0]} ${row[1]}" >> "$OUT/points.txt"
  python3 -c "print(f'| $spp | {${row[0]}:.5f} | {${row[1]}:.5f} | {${row[1]}/${row[0]}:.2f} |')" >> "$OUT/table.md"
done
python3 - "$OUT/points.txt" >> "$OUT/table.md" <<'PY'
import math, sys
pts = [list(map(float, l.split())) for l in open(sys.argv[1])]
def slope(col):
    xs = [math.log(p[0]) for p in pts]; ys = [math.log(p[col]) for p in pts]
    n = len(xs); mx = sum(xs) / n; my = sum(ys) / n
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
print(f"\nlog-log slope of RMSE over spp: Sobol {slope(1):.3f}, independent {slope(2):.3f} (−0.5 = 1/√spp)")
PY
cat "$OUT/table.md"
