#!/usr/bin/env bash
# Scaling series of Prism's BVH (issue 3, item 6): build time and Mrays/s (primary, diffuse,
# shadow; one thread) from about 6 k to 4.4 M triangles, the meshes of ../shared/scenes
# subdivided 1 → 4 per level (`prism bench rays --subdivide`).
# Writes target/bench-scaling/scaling.md (a markdown table) and scaling.jsonl (raw results).
# Usage: bench/scaling.sh [MESH:LEVELS ...]    (default: the series below)
# Environment: PRISM (the binary; default: build and use target/release/prism), THREADS (1).
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/bench-scaling
mkdir -p "$out"
if [ -z "${PRISM:-}" ]; then
  cargo build --release -q -p prism
  PRISM=${CARGO_TARGET_DIR:-target}/release/prism
fi
threads=${THREADS:-1}
s=../shared/scenes
specs=("$@")
if [ ${#specs[@]} -eq 0 ]; then
  specs=("$s/spot-obj/spot.obj:0" "$s/suzanne-obj/suzanne.obj:2" "$s/spot-obj/spot.obj:1"
         "$s/stanford-bunny-obj/stanford-bunny.obj:0" "$s/nefertiti-obj/nefertiti.obj:0"
         "$s/stanford-bunny-obj/stanford-bunny.obj:1" "$s/nefertiti-obj/nefertiti.obj:1"
         "$s/stanford-bunny-obj/stanford-bunny.obj:2" "$s/nefertiti-obj/nefertiti.obj:2"
         "$s/stanford-bunny-obj/stanford-bunny.obj:3")
fi
jsonl=$out/scaling.jsonl
: >"$jsonl"
for spec in "${specs[@]}"; do
  mesh=${spec%%:*}; sub=${spec##*:}
  name=$(basename "${mesh%.*}")-s$sub
  tri=$out/$name.tri
  "$PRISM" bench rays --mesh "$mesh" --subdivide "$sub" --write-tri "$tri" --reps 1 \
    --generate primary --out "$out/$name.primary" >/dev/null
  for set in diffuse shadow; do
    "$PRISM" bench rays --mesh "$tri" --reps 1 --generate $set --out "$out/$name.$set" >/dev/null
  done
  for set in primary diffuse shadow; do
    q=closest; [ $set = shadow ] && q=any
    "$PRISM" bench rays --mesh "$tri" --rays "$out/$name.$set" --query $q --threads "$threads" --json \
      | jq -c --arg name "$name" --arg set $set '. + {name: $name, set: $set}' >>"$jsonl"
  done
  rm -f "$tri" "$out/$name".{primary,diffuse,shadow}
done
{
  echo "Prism BVH scaling, $threads thread(s), $(date -u +%Y-%m-%d) ($(uname -m)); best of 3 each"
  echo
  echo "| mesh | triangles | build ms | primary Mrays/s | diffuse Mrays/s | shadow Mrays/s | bytes/triangle |"
  echo "|---|---:|---:|---:|---:|---:|---:|"
  jq -rs 'group_by(.name) | sort_by(.[0].triangles) | .[] |
    (map({(.set): .}) | add) as $r |
    "| \($r.primary.name) | \($r.primary.triangles) | \([.[].build_ms] | min | .*10 | round / 10) | " +
    "\($r.primary.mrays_per_second * 100 | round / 100) | \($r.diffuse.mrays_per_second * 100 | round / 100) | " +
    "\($r.shadow.mrays_per_second * 100 | round / 100) | \($r.primary.bytes_per_triangle * 10 | round / 10) |"' "$jsonl"
} >"$out/scaling.md"
cat "$out/scaling.md"
