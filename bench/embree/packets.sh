#!/usr/bin/env bash
# One-ray against 16-ray packets against Embree's rtcIntersect16/rtcOccluded16, one thread,
# best of REPS passes (default 3) for every engine alike, in one sitting, on the bunny, the
# Sponza interior and the bunny subdivided twice (issue 3). Prints one line per case: Mrays/s
# of each and the packet/one-ray ratio. (On the memory-bound sets both engines read higher
# with more passes: on the bunny ×16's diffuse rays 10 passes gave both 10–35 % more than 3.)
# Set PRISM_BEFORE to another prism binary to add its packet16 column (e.g. a build of the
# previous commit). Set PRISM_QUALITY=high to trace Prism's SBVH (`--quality high`) instead of
# its default build. Set EMBREE_ROBUST=1 to trace Embree in its watertight mode
# (RTC_SCENE_FLAG_ROBUST: Pluecker triangle test), the guarantee Prism's kernels always give;
# the default compares Embree's default mode (Moeller-Trumbore). Needs Embree 3 (see run.sh).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=target/bench-embree
mkdir -p "$out"
gcc -O3 -march=native -o "$out/trace" bench/embree/trace.c -lembree3 -lm
cargo build --release -q -p prism
prism=${CARGO_TARGET_DIR:-target}/release/prism
bunny=../shared/scenes/stanford-bunny-obj/stanford-bunny.obj
gen() { # name mesh subdivide [camera args]
  local name=$1 mesh=$2 sub=$3; shift 3
  "$prism" bench rays --mesh "$mesh" --subdivide "$sub" --write-tri "$out/$name.tri" "$@" \
    --generate primary --out "$out/$name.primary" >/dev/null
  for set in diffuse shadow; do
    "$prism" bench rays --mesh "$out/$name.tri" "$@" --generate $set --out "$out/$name.$set" >/dev/null
  done
}
gen bunny-s0 "$bunny" 0
gen sponza-in ../shared/scenes/sponza-dabrovic/sponza.obj 0 --eye=-14,3,0 --target 10,5,0
gen bunny-s2 "$bunny" 2
# The Mrays/s of the JSON line (of mode $1 when given).
mrays() {
  python3 -c 'import json,sys
for l in sys.stdin:
    j = json.loads(l)
    if len(sys.argv) < 2 or j.get("mode") == sys.argv[1]: print("%.2f" % j["mrays_per_second"])' "$@"
}
printf '%-10s %-8s %8s %8s %8s %8s %8s  %s\n' mesh set one-ray before packet16 embree1 embree16 \
  packet/one
for name in bunny-s0 sponza-in bunny-s2; do
  for set in primary diffuse shadow; do
    q=closest; [ $set = shadow ] && q=any
    args=(bench rays --mesh "$out/$name.tri" --rays "$out/$name.$set" --query $q --threads 1 --json
          --reps "${REPS:-3}"
          --quality "${PRISM_QUALITY:-fast}")
    one=$("$prism" "${args[@]}" | mrays)
    pk=$("$prism" "${args[@]}" --packet 16 | mrays)
    before=-
    [ -n "${PRISM_BEFORE:-}" ] && before=$("$PRISM_BEFORE" "${args[@]}" --packet 16 | mrays)
    em=$(TRACE_REPS="${REPS:-3}" "$out/trace" "$out/$name.tri" "$out/$name.$set" $q)
    em1=$(mrays single <<<"$em"); em16=$(mrays packet16 <<<"$em")
    printf '%-10s %-8s %8s %8s %8s %8s %8s  %.2f\n' $name $set "$one" "$before" "$pk" "$em1" "$em16" \
      "$(awk "BEGIN{print $pk / $one}")"
  done
done
