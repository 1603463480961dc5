#!/bin/bash
# fp32 against bf16 training, from the shipped checkpoint: four short runs of 120 steps (3,840
# samples, one cyclical learning-rate cycle up to 1e-4), two at a time on one thread each, each
# validated at its end. fp32 and bf16 from the same seed (parity), a second fp32 seed (the
# seed-to-seed spread), and the metric (l2) chamfer beside the squared one.
#
#   benchmarks/train_parity.sh DATA VAL [RUNS]     # gen-data folders; runs go to RUNS (runs/parity)
#
# Each run's val.csv holds its numbers; a finished run is skipped when the script is rerun.
set -euo pipefail
data=${1:?usage: benchmarks/train_parity.sh DATA VAL [RUNS]}
val=${2:?usage: benchmarks/train_parity.sh DATA VAL [RUNS]}
runs=${3:-runs/parity}
mkdir -p "$runs"
common=(--init perception/checkpoints/cpu --data "$data" --val "$val" --max-steps 120
        --lr-max 1e-4 --lr-half-cycle 60 --val-every 120 --w-sep 0.01 --lying-weight 5
        --threads 1 --hours 1)
run() {
  local name=$1; shift
  [ -f "$runs/$name/val.csv" ] || .venv/bin/inkl-grasp train "${common[@]}" --out "$runs/$name" \
      "$@" > "$runs/$name.log" 2>&1
}
run fp32_squared_seed0 --precision fp32 --chamfer squared --seed 0 &
run bf16_squared_seed0 --precision bf16 --chamfer squared --seed 0 &
wait
run fp32_squared_seed1 --precision fp32 --chamfer squared --seed 1 &
run bf16_l2_seed0 --precision bf16 --chamfer l2 --seed 0 &
wait
for f in "$runs"/*/val.csv; do echo "$(dirname "$f"): $(tail -1 "$f")"; done
