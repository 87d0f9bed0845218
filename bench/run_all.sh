#!/usr/bin/env bash
# Run every benchmark one after another (nothing else should load the machine) and keep
# each one's JSON in OUT (default runs/bench). Usage: bash bench/run_all.sh [OUT]
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/bench}
mkdir -p "$out"
run() {
  local name=$1; shift
  echo "== $name: $*" >&2
  local t0=$SECONDS
  python "$@" > "$out/$name.json" 2> "$out/$name.log"
  echo "   rc=$? in $((SECONDS - t0)) s -> $out/$name.json" >&2
}
run world bench/world.py --threads 2
run orbital bench/orbital.py --zone-sizes 120,500,1050
run render bench/render.py --batch-size 8 --repeats 3
run generate bench/generate.py --locations 24
run train bench/train.py --threads 2
run search_v0 bench/search.py --preset v0 --repeat 3 --batch-size 4
run search_v0_tiny bench/search.py --preset v0_tiny --repeat 5 --batch-size 16 --no-baselines
run rover_views bench/rover_views.py --repeats 20
run heading_align bench/heading_align.py --repeats 5
run twin_windows bench/twin_windows.py --zone-size 1050 --locations 8
run block_cost bench/block_cost.py --config configs/data/luna.yaml --zone train device=cpu
planet-nn demo --out "$out/demo" > "$out/demo.log" 2>&1
run localise_refine bench/localise_refine.py --map "$out/demo/orbital_test.png" --query "$out/demo/query_topdown.png"
