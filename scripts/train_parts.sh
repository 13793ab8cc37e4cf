#!/usr/bin/env bash
# Trains the per-part proposal network (sdfcore/learn/explain/weights/parts.safetensors):
# one process streams fresh generated regions into shards, the other trains on them as they
# arrive. The schedule runs on wall time (55 minutes by default, cosine-annealed to the end)
# on the 2-core VM. Usage: bash scripts/train_parts.sh [DATA_DIR] [MINUTES] [SCENES]
# The shipped weights: 38,400 scenes (75 shards of 512, seed 5000; 55,404 regions), 55 minutes,
# trainer seed 0, the cores shared with other jobs. Which shards a step sees depends on how
# fast the generator ran, so a rerun is equivalent, not bit-identical.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-/tmp/sdfnet-parts}"
MINUTES="${2:-55}"
SCENES="${3:-38400}"
mkdir -p "$DATA"
.venv/bin/python -m sdfcore.learn.explain.part_train gen --out "$DATA" --seed 5000 --count "$SCENES" &
GEN=$!
trap 'kill $GEN 2>/dev/null || true' EXIT
until ls "$DATA"/shard-*.npz >/dev/null 2>&1; do sleep 5; done
.venv/bin/python -m sdfcore.learn.explain.part_train train --data "$DATA" --minutes "$MINUTES" --seed 0
