#!/usr/bin/env bash
# The FactorVAE experiment of docs/vae.md, one run after another on one thread (niced):
# the gamma sweep on `all` (35, 10; seed 0), then `one` at the better gamma, the beta-VAE and
# VAE baselines, and the VAE on the grid without the facing fix. Every run is scored and
# recorded under docs/vae/results. Resumable: rerun it and finished runs are skipped (their
# checkpoints are complete), an interrupted one continues from its checkpoint.
#   STEPS (default 1800)  RUNS (default out/vae)  SEED (default 0)  LR (default 1e-3)
#   GAMMA=G: skip the sweep and the dark-data run (the extra seeds of the four variants at the
#   gamma seed 0 chose), e.g. `GAMMA=35 SEED=1 scripts/vae_experiment.sh`
#   CACHE (default RUNS/cache): two seeds run side by side each build their own
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=${STEPS:-1800}
RUNS=${RUNS:-out/vae}
SEED=${SEED:-0}
LR=${LR:-1e-3}
RESULTS=docs/vae/results
PY=".venv/bin/python"
CACHE=${CACHE:-$RUNS/cache}
NICE=${NICE:-15}
run() {   # name, then train flags
    local name=$1; shift
    nice -n $NICE $PY -m sdfcore.cli vae train "$@" --steps "$STEPS" --seed "$SEED" --lr "$LR" \
        --disc-lr "$LR" --cache "$CACHE" --out "$RUNS/$name"
    nice -n $NICE $PY -m sdfcore.cli vae score "$RUNS/$name" --cache "$CACHE" \
        --record "$RESULTS" --name "$name"
}
if [ -n "${GAMMA:-}" ]; then
    run "all-g$GAMMA-s$SEED" --variant all --gamma "$GAMMA"
    run "one-g$GAMMA-s$SEED" --variant one --gamma "$GAMMA"
    run "beta-s$SEED" --variant beta
    run "vae-s$SEED" --variant vae
    exit 0
fi
run "all-g35-s$SEED" --variant all --gamma 35
run "all-g10-s$SEED" --variant all --gamma 10
GAMMA=$($PY -c "
import json, sys
a, b = (json.load(open(f'$RUNS/all-g{g}-s$SEED/scores.json'))['factorvae'] for g in (35, 10))
print(35 if a >= b else 10)")
echo "gamma chosen from the sweep: $GAMMA"
run "one-g$GAMMA-s$SEED" --variant one --gamma "$GAMMA"
run "beta-s$SEED" --variant beta
run "vae-s$SEED" --variant vae
run "vae-dark-s$SEED" --variant vae --data factors-dark
