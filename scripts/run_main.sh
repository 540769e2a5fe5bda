#!/usr/bin/env bash
# The main job.
#   bash scripts/run_main.sh            the quick default (under 20 minutes on a fresh clone of a
#                                       2-core machine, set-up included)
#   bash scripts/run_main.sh --retrain  the quick default, then the shipped models retrained, each
#                                       on the sweep its config names (the default sweep for most),
#                                       and their figures checked against their cards
#   bash scripts/run_main.sh --full     the whole pipeline: the default sweep, four models, their
#                                       evaluation and validation, the parity deck and benchmark,
#                                       then the report, stability suite and cross-check with them
# The quick default: set-up; the example decks with the shipped model m0 (lammps-inputs/models)
# and with pair gnn none; a small data set (lammps-inputs/sweeps/quick.toml) and one model trained
# briefly on it and evaluated, to show the pipeline; then, with the shipped model, the
# error-against-run-time report, the stability suite and the cross-check against LIGGGHTS.
# Every phase prints a line with the elapsed time and an estimate. Outputs go to build/main/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mode=quick
for a in "$@"; do
  case "$a" in
    --full) mode=full ;;
    --retrain) mode=retrain ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "run_main: unknown option $a (valid: --full, --retrain, --help)" >&2; exit 2 ;;
  esac
done
start=$SECONDS
phases=0
phase() { # phase TOTAL NAME ESTIMATE_SECONDS
  phases=$((phases + 1))
  printf '\n[main %d/%d | %d s elapsed] %s (about %s s)\n' "$phases" "$1" "$((SECONDS - start))" "$2" "$3"
}

if [ "$mode" = full ]; then
  n=12
  phase $n "set-up (venv, torch, LIGGGHTS, builds; seconds when done before)" 600
  bash "$root/scripts/setup.sh"
  source "$root/scripts/env.sh"
  data="$root/build/datasets/default"
  phase $n "the default training data set (scripts/generate, resumable)" 200
  "$root/scripts/generate" "$root/lammps-inputs/sweeps/default.toml" --out "$data"
  PYTHONPATH="$root/scripts" "$root/.venv/bin/python" -m gnndata.plot "$data"
  # the models on that data set: per-contact (M = 0), small and default message passing, and M = 0
  # fine-tuned with the rollout loss; their test figures; the validation of m0 inside LAMMPS
  # against pair granular on packings no training run used
  models="$root/build/models"
  mkdir -p "$models"
  phase $n "training m0, small and default, and m0 fine-tuned with the rollout loss" 900
  for m in m0 small default; do
    "$root/target/release/gnn-train" train --data "$data" --config "$root/scripts/configs/$m.toml" --out "$models/$m.gnn"
  done
  "$root/target/release/gnn-train" train --data "$data" --config "$root/scripts/configs/m0_rollout.toml" --init "$models/m0.gnn" --out "$models/m0_rollout.gnn"
  phase $n "test figures of the four models" 60
  for m in m0 small default m0_rollout; do
    "$root/target/release/gnn-train" eval --model "$models/$m.gnn" --data "$data" --split test --out "$models/$m-eval"
  done
  phase $n "validation of m0 inside LAMMPS against pair granular" 120
  PYTHONPATH="$root/scripts" "$root/.venv/bin/python" -m gnndata.validate --model "$models/m0.gnn"
  out="$root/runs/main"
  mkdir -p "$out"
  deck="$root/lammps-inputs/parity/in.dense_compression"
  phase $n "the parity deck with pair granular and pair gnn none" 60
  for style in granular "gnn none"; do
    tag="$(echo "$style" | tr -d ' ')"
    (cd "$out" && lmp -in "$deck" -var style "$style" -var nsteps 2000 -var out "$tag" -log "$tag.log" -screen none -nocite)
  done
  echo "main: pair gnn none against pair granular (same deck, same pair_coeff)"
  "$root/.venv/bin/python" "$root/scripts/compare_dumps.py" "$out/granular.dump" "$out/gnnnone.dump"
  phase $n "pair-time benchmark, pair granular against pair gnn none" 60
  bash "$root/scripts/bench_pair.sh" --runs 3 --steps 500 --model hertz_cr
  phase $n "error against run time of every model (README tables)" 600
  "$root/scripts/report" --out "$root/build/report"
  phase $n "the stability suite with the default model (README table)" 300
  "$root/scripts/stability" --model "$models/default.gnn" --readme
  phase $n "the cross-check against LIGGGHTS 3.8 (README tables)" 300
  "$root/scripts/crosscheck" --model "$models/default.gnn" --readme
  phase $n "the example decks with the default model" 60
  bash "$root/scripts/examples" --model "$models/default.gnn" --out "$root/build/main/examples"
  phase $n "done" 0
  exit 0
fi

n=8
[ "$mode" = retrain ] && n=11
out="$root/build/main"
mkdir -p "$out"
phase $n "set-up (venv with LAMMPS and torch, LIGGGHTS, builds; seconds when done before)" 420
bash "$root/scripts/setup.sh"
source "$root/scripts/env.sh"
shipped="$root/lammps-inputs/models"
phase $n "the example decks with the shipped model m0_h24_d1_long and with pair gnn none" 45
bash "$root/scripts/examples" --model "$shipped/m0_h24_d1_long.gnn" --out "$out/examples"
phase $n "a small data set (lammps-inputs/sweeps/quick.toml, resumable)" 30
"$root/scripts/generate" "$root/lammps-inputs/sweeps/quick.toml" --out "$root/build/datasets/quick"
phase $n "a brief training on it (scripts/configs/quick.toml: the pipeline, not a model to use)" 20
"$root/target/release/gnn-train" train --data "$root/build/datasets/quick" --config "$root/scripts/configs/quick.toml" --out "$out/m0_quick.gnn"
"$root/target/release/gnn-train" eval --model "$out/m0_quick.gnn" --data "$root/build/datasets/quick" --split test --out "$out/m0_quick-eval"
phase $n "error against run time with the shipped models m0 and m0_h24_d1_long (scripts/report)" 40
"$root/scripts/report" --models "$shipped/m0.gnn" "$shipped/m0_h24_d1_long.gnn" --n 1000 --strain 0.004 --repeats 3 --scale 1,4 --out "$out/report"
phase $n "the stability suite with the shipped model (scripts/stability)" 45
"$root/scripts/stability" --model "$shipped/m0.gnn" --out "$out/stability"
phase $n "the cross-check against LIGGGHTS 3.8 with the shipped model (scripts/crosscheck)" 90
"$root/scripts/crosscheck" --model "$shipped/m0.gnn" --out "$out/crosscheck"
if [ "$mode" = retrain ]; then
  data="$root/build/datasets/default"
  phase $n "the default training data set (scripts/generate, resumable)" 200
  "$root/scripts/generate" "$root/lammps-inputs/sweeps/default.toml" --out "$data"
  phase $n "the shipped models retrained, each on the data set its config names (build/models: m0 about 150 s, default about 660 s)" 840
  mkdir -p "$root/build/models"
  for card in "$shipped"/*.card.json; do
    m="$(basename "$card" .card.json)"
    cfg="$root/scripts/configs/$m.toml"
    # the config's header names its data set (--data build/datasets/NAME, made from
    # lammps-inputs/sweeps/NAME.toml); the default sweep's if it names none
    set="$(grep -o -m1 -- '--data build/datasets/[A-Za-z0-9_]*' "$cfg" | sed 's|.*/||' || true)"
    set="${set:-default}"
    if [ "$set" != default ]; then
      "$root/scripts/generate" "$root/lammps-inputs/sweeps/$set.toml" --out "$root/build/datasets/$set"
    fi
    "$root/target/release/gnn-train" train --data "$root/build/datasets/$set" --config "$cfg" --out "$root/build/models/$m.gnn"
  done
  phase $n "their figures against the shipped cards" 10
  PYTHONPATH="$root/scripts" "$root/.venv/bin/python" -m gnndata.cards --shipped "$shipped" --retrained "$root/build/models"
fi
phase $n "done: outputs in $out" 0
