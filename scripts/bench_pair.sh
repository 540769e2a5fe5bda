#!/usr/bin/env bash
# Benchmark: the same deck with pair granular and with pair gnn none, in one invocation,
# interleaved, several runs each. Prints the pair time per atom-step of each (median) and
# their ratio. Timings are only compared within one invocation (same machine, same load).
# With --baseline DIR, pair gnn none also runs with the plugin in DIR (for example a copy of
# build/plugin of another commit), interleaved with the others; the ratios are then also given
# as the median of the per-run ratios (the arms of one run ran back to back).
#
#   scripts/bench_pair.sh [--runs N] [--steps N] [--model hertz_cr|hertz_tsuji|hooke_mv|hertz_roll|all]
#                         [--dim 3|2] [--ncell N] [--threads N] [--baseline PLUGIN_DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/env.sh"
runs=3; steps=1000; model=all; dim=3; ncell=10; threads=1; baseline=""
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    --model) model="$2"; shift 2 ;;
    --dim) dim="$2"; shift 2 ;;
    --ncell) ncell="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --baseline) baseline="$(cd "$2" && pwd)"; [ -f "$baseline/gnnplugin.so" ] || { echo "bench_pair: no gnnplugin.so in $2" >&2; exit 2; }; shift 2 ;;
    *) echo "bench_pair: unknown option $1" >&2; exit 2 ;;
  esac
done
export OMP_NUM_THREADS="$threads"
deck="$root/lammps-inputs/parity/in.dense_compression"
work="$(mktemp -d "${TMPDIR:-/tmp}/bench_pair.XXXXXX")"
trap 'rm -rf "$work"' EXIT

declare -A C11 C22
C11[hertz_cr]="hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5"
C22[hertz_cr]="hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4"
C11[hertz_tsuji]="hertz/material 1e7 0.5 0.3 damping tsuji tangential mindlin NULL 1.0 0.5"
C22[hertz_tsuji]="hertz/material 2e7 0.6 0.25 damping tsuji tangential mindlin NULL 1.0 0.4"
# hertz_cr with rolling resistance and twisting (rolling sds k_roll gamma_roll mu_roll; twisting
# marshall takes the tangential model's coefficients)
C11[hertz_roll]="${C11[hertz_cr]} rolling sds 1e3 50 0.1 twisting marshall"
C22[hertz_roll]="${C22[hertz_cr]} rolling sds 2e3 60 0.15 twisting marshall"
C11[hooke_mv]="hooke 300 1e4 damping mass_velocity tangential linear_history 85 0.5 0.5"
C22[hooke_mv]="hooke 400 1.2e4 damping mass_velocity tangential linear_history 110 0.5 0.4"
if [ "$model" = all ]; then models="hertz_cr hertz_tsuji hooke_mv hertz_roll"; else models="$model"; fi

for m in $models; do
  [ -n "${C11[$m]:-}" ] || { echo "bench_pair: unknown model $m" >&2; exit 2; }
  for r in $(seq 1 "$runs"); do
    arms="granular gnnnone"; [ -n "$baseline" ] && arms="$arms baseline"
    for arm in $arms; do
      tag="${m}_${arm}_$r"; style="gnn none"; plugins="$LAMMPS_PLUGIN_PATH"
      [ "$arm" = granular ] && style=granular
      [ "$arm" = baseline ] && plugins="$baseline"
      (cd "$work" && LAMMPS_PLUGIN_PATH="$plugins" lmp -in "$deck" -var style "$style" -var c11 "${C11[$m]}" -var c22 "${C22[$m]}" \
        -var dim "$dim" -var ncell "$ncell" -var nsteps "$steps" -var out "$tag" \
        -log "$tag.log" -screen none -nocite)
    done
  done
done

"$root/.venv/bin/python" - "$work" "$models" "$runs" "$threads" "$baseline" <<'PY'
import re, statistics, sys, pathlib
work, models, runs, threads, baseline = pathlib.Path(sys.argv[1]), sys.argv[2].split(), int(sys.argv[3]), sys.argv[4], sys.argv[5]
def per_atom_step(log):
    t = log.read_text()
    m = re.search(r"Loop time of ([0-9.e+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", t)
    p = re.search(r"^Pair\s+\|\s+([0-9.e+-]+)", t, re.M)
    steps, atoms = int(m.group(2)), int(m.group(3))
    return float(p.group(1)) / (steps * atoms) * 1e6, float(m.group(1)) / (steps * atoms) * 1e6
print(f"pair time per atom-step, median of {runs} runs, {threads} thread(s)")
head = f"{'model':<12} {'granular us':>12} {'gnn none us':>12} {'ratio':>7} {'wall ratio':>11}"
if baseline:
    print(f"baseline plugin: {baseline}")
    head += f" {'per run':>8} {'baseline us':>12} {'ratio':>7} {'per run':>8}"
print(head)
for m in models:
    g = [per_atom_step(work / f"{m}_granular_{r}.log") for r in range(1, runs + 1)]
    n = [per_atom_step(work / f"{m}_gnnnone_{r}.log") for r in range(1, runs + 1)]
    gp, np_ = statistics.median(x[0] for x in g), statistics.median(x[0] for x in n)
    gw, nw = statistics.median(x[1] for x in g), statistics.median(x[1] for x in n)
    row = f"{m:<12} {gp:12.4f} {np_:12.4f} {np_/gp:7.3f} {nw/gw:11.3f}"
    if baseline:
        b = [per_atom_step(work / f"{m}_baseline_{r}.log") for r in range(1, runs + 1)]
        bp = statistics.median(x[0] for x in b)
        per_run = lambda a: statistics.median(x[0] / y[0] for x, y in zip(a, g))
        row += f" {per_run(n):8.3f} {bp:12.4f} {bp/gp:7.3f} {per_run(b):8.3f}"
    print(row)
PY
