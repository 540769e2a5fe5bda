#!/usr/bin/env bash
# The main job on a small default: set-up; the default training data set (scripts/generate on
# lammps-inputs/sweeps/default.toml, resumable) and its stress-strain plot; training and
# validation of the per-contact learned model; the same uniaxial
# compression of a dense polydisperse packing (4000 spheres, two types) run with pair granular
# and with pair gnn none, their per-atom agreement, and the pair-time ratio (bench_pair.sh);
# the error-against-run-time report of all models (scripts/report); the stability suite
# (scripts/stability) with the default model; the cross-check against LIGGGHTS (scripts/crosscheck).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
data="$root/build/datasets/default"
"$root/scripts/generate" "$root/lammps-inputs/sweeps/default.toml" --out "$data"
PYTHONPATH="$root/scripts" "$root/.venv/bin/python" -m gnndata.plot "$data"
# the models on that data set: per-contact (M = 0), small and default message passing, and M = 0
# fine-tuned with the rollout loss; their test figures; the validation of m0 inside LAMMPS
# against pair granular on packings no training run used
models="$root/build/models"
mkdir -p "$models"
for m in m0 small default; do
  "$root/target/release/gnn-train" train --data "$data" --config "$root/scripts/configs/$m.toml" --out "$models/$m.gnn"
done
"$root/target/release/gnn-train" train --data "$data" --config "$root/scripts/configs/m0_rollout.toml" --init "$models/m0.gnn" --out "$models/m0_rollout.gnn"
for m in m0 small default m0_rollout; do
  "$root/target/release/gnn-train" eval --model "$models/$m.gnn" --data "$data" --split test --out "$models/$m-eval"
done
PYTHONPATH="$root/scripts" "$root/.venv/bin/python" -m gnndata.validate --model "$root/build/models/m0.gnn"
out="$root/runs/main"
mkdir -p "$out"
deck="$root/lammps-inputs/parity/in.dense_compression"
for style in granular "gnn none"; do
  tag="$(echo "$style" | tr -d ' ')"
  echo "main: running $style"
  (cd "$out" && lmp -in "$deck" -var style "$style" -var nsteps 2000 -var out "$tag" -log "$tag.log" -screen none -nocite)
done
echo "main: pair gnn none against pair granular (same deck, same pair_coeff)"
"$root/.venv/bin/python" "$root/scripts/compare_dumps.py" "$out/granular.dump" "$out/gnnnone.dump"
bash "$root/scripts/bench_pair.sh" --runs 3 --steps 500 --model hertz_cr
# error against run time of every model on one unseen packing, and the cost at three sizes
"$root/scripts/report" --out "$root/build/report"
# the stability suite with pair granular, pair gnn none and the default model (README table)
"$root/scripts/stability" --model "$root/build/models/default.gnn" --readme
# the cross-check against LIGGGHTS 3.8: binary impacts and the compression (README tables)
"$root/scripts/crosscheck" --model "$root/build/models/default.gnn" --readme
