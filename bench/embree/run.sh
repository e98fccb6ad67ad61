#!/usr/bin/env bash
# Side-by-side ray benchmark: Prism's BVH against Embree 3 on the same triangles and rays,
# one thread, in one sitting. Installs Embree (Debian libembree-dev) for measurement only.
# Usage: bench/embree/run.sh [MESH ...]   (default: the bunny, Dabrovic Sponza, bunny x16)
set -euo pipefail
cd "$(dirname "$0")/../.."
if [ ! -f /usr/include/embree3/rtcore.h ]; then
  apt-get update -q >/dev/null && apt-get install -y -q libembree-dev >/dev/null
fi
out=target/bench-embree
mkdir -p "$out"
gcc -O3 -march=native -o "$out/trace" bench/embree/trace.c -lembree3 -lm
cargo build --release -q -p prism
prism=${CARGO_TARGET_DIR:-target}/release/prism
meshes=("$@")
if [ ${#meshes[@]} -eq 0 ]; then
  meshes=(../shared/scenes/stanford-bunny-obj/stanford-bunny.obj
          ../shared/scenes/sponza-dabrovic/sponza.obj
          "../shared/scenes/stanford-bunny-obj/stanford-bunny.obj:2")
fi
for spec in "${meshes[@]}"; do
  mesh=${spec%%:*}; sub=0; [ "$spec" != "$mesh" ] && sub=${spec##*:}
  name=$(basename "${mesh%.*}")-s$sub
  "$prism" bench rays --mesh "$mesh" --subdivide "$sub" --write-tri "$out/$name.tri" \
    --generate primary --out "$out/$name.primary" >/dev/null
  for set in diffuse shadow; do
    "$prism" bench rays --mesh "$out/$name.tri" --generate $set --out "$out/$name.$set" >/dev/null
  done
  for set in primary diffuse shadow; do
    q=closest; [ $set = shadow ] && q=any
    for t in 1 2; do
      "$prism" bench rays --mesh "$out/$name.tri" --rays "$out/$name.$set" --query $q --threads $t --json \
        | sed "s/^{/{\"engine\":\"prism\",\"set\":\"$set\",\"name\":\"$name\",/"
    done
    "$prism" bench rays --mesh "$out/$name.tri" --rays "$out/$name.$set" --query $q --packet 16 --json \
      | sed "s/^{/{\"engine\":\"prism\",\"set\":\"$set\",\"name\":\"$name\",/"
    "$out/trace" "$out/$name.tri" "$out/$name.$set" $q | sed "s/^{/{\"set\":\"$set\",\"name\":\"$name\",/"
  done
done
