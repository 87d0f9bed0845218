#!/usr/bin/env bash
# Generate configs/data/luna_cpu.yaml (issue 11) zone by zone, smallest first, so the test
# zone can be evaluated while the train zone renders. A rerun resumes where it stopped
# (complete shards are kept, see planet_nn/data/generate.py). Meant for the background:
#   mkdir -p logs && nohup bash scripts/generate_luna_cpu.sh data/luna_cpu > logs/luna_cpu.log 2>&1 &
set -euo pipefail
out=${1:-data/luna_cpu}
workers=${WORKERS:-2}
for zone in test val train; do
    echo "$(date -u +%FT%TZ) zone $zone"
    /usr/bin/time -v planet-nn generate --config configs/data/luna_cpu.yaml --out "$out" \
        --workers "$workers" --zone "$zone"
done
echo "$(date -u +%FT%TZ) done"
