"""How pair gnn scales (issue 19): cost per atom-step from 10^3 to 2.5 x 10^5 particles, peak
memory per particle, and strong scaling on 2 MPI ranks, for pair granular, pair gnn none and a
learned model, on the dense compression (lammps-inputs/parity/in.dense_compression: fcc lattice of
4 ncell^3 spheres of 0.9-1.1 mm, about half of the neighbour pairs overlapping, compressed along z).

    scripts/scale [--ncell 6 14 29 40] [--model lammps-inputs/models/m0.gnn] [--repeats 3]
                  [--strong-ncell 29] [--steps N] [--out build/scale]

Each size runs the styles interleaved, `repeats` times, one thread per rank; figures are medians.
The pair time per atom-step is LAMMPS's Pair row of the timing breakdown over steps x atoms; the
step count falls with the size (5 x 10^6 atom-steps, 20 to 2000 steps), or is `--steps` for
all: a learned model's cost follows the share of contacts its envelope admits, which grows as the
packing is compressed, so sizes are compared at the same state with `--steps`. Peak memory is the
process's maximum resident set (wait4), and per particle the growth between the two largest sizes
divided by the growth in particles (the fixed cost of the process cancels). Strong scaling: the
loop time per step on 1 and 2 ranks at one size, efficiency T1 / (2 T2). The machine's cores
bound what 2 ranks can show. Writes OUT/scale.json and OUT/scale.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

from .procs import run_lmp
from .report import timing
from .results import publish
from .cli import Parser, backstop

ROOT = Path(__file__).resolve().parents[2]
DECK = ROOT / "lammps-inputs/parity/in.dense_compression"


def run(ranks: int, cwd: Path, vars_: dict, env: dict) -> dict:
    """One run of the deck on `ranks` ranks: its timing breakdown, wall time and peak resident
    memory [MB] (`procs.run_lmp`)."""
    res = run_lmp(DECK, cwd, "log.lammps", vars_, env=env, nocite=True, ranks=ranks)
    return {**timing(cwd / "log.lammps"), **res}


def styles(model: Path) -> list[tuple[str, dict, dict]]:
    """(name, deck variables, environment) of each style: pair granular, pair gnn none and the
    model, all with the model's fallback law on both types (so that the learned model's contacts
    are inside its trained material)."""
    card_file = model.with_name(model.stem + ".card.json")
    card = json.loads(card_file.read_text()) if card_file.exists() else {}
    law = card.get("fallback_law", "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5")
    plugin = {"LAMMPS_PLUGIN_PATH": str(ROOT / "build/plugin")}
    coeffs = {"c11": law, "c22": law}
    return [("granular", {"style": "granular", **coeffs}, {}),
            ("gnn none", {"style": "gnn none", **coeffs}, plugin),
            (f"gnn {model.stem}", {"style": f"gnn {model}", **coeffs}, plugin)]


def main() -> None:
    ap = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ncell", type=int, nargs="+", default=[6, 14, 29, 40])
    ap.add_argument("--model", type=Path, default=ROOT / "lammps-inputs/models/m0.gnn")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--strong-ncell", type=int, default=29)
    ap.add_argument("--steps", type=int, default=0, help="the same step count for every size (0: 5 x 10^6 atom-steps, 20 to 2000)")
    ap.add_argument("--out", type=Path, default=ROOT / "build/scale")
    a = ap.parse_args()
    if a.repeats < 1 or any(n < 2 for n in a.ncell) or a.strong_ncell < 2 or a.steps < 0:
        ap.error("--repeats must be >= 1, every ncell >= 2 and --steps >= 0")
    if not a.model.exists():
        ap.error(f"--model {a.model}: no such file")
    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    sty = styles(a.model.resolve())

    def measure(ncell: int, ranks: int) -> dict:
        n = 4 * ncell**3
        steps = a.steps if a.steps > 0 else int(min(2000, max(20, 5e6 / n)))
        res: dict[str, list[dict]] = {name: [] for name, _, _ in sty}
        for r in range(a.repeats):
            for name, v, env in sty:
                d = out / f"n{ncell}_r{ranks}_{name.replace(' ', '_')}"
                d.mkdir(exist_ok=True)
                res[name].append(run(ranks, d, {**v, "ncell": ncell, "nsteps": steps, "dumps": "no", "out": f"t{r}"}, env))
                print(f"scale: {n} atoms, {ranks} rank(s), {name}, repeat {r + 1}: pair "
                      f"{1e6 * res[name][-1]['pair_s'] / (steps * n):.3f} us/atom-step", flush=True)
        summary = {}
        for name, runs in res.items():
            summary[name] = {
                "atoms": n, "steps": steps, "ranks": ranks,
                "pair_us_per_atom_step": statistics.median(1e6 * x["pair_s"] / (x["steps"] * x["atoms"]) for x in runs),
                "loop_us_per_atom_step": statistics.median(1e6 * x["loop_s"] / (x["steps"] * x["atoms"]) for x in runs),
                "loop_s_per_step": statistics.median(x["loop_s"] / x["steps"] for x in runs),
                "maxrss_mb": statistics.median(x["maxrss_mb"] for x in runs),
                "runs": runs,
            }
        return summary

    sizes = {nc: measure(nc, 1) for nc in a.ncell}
    strong = {1: sizes[a.strong_ncell] if a.strong_ncell in sizes else measure(a.strong_ncell, 1), 2: measure(a.strong_ncell, 2)}

    names = [name for name, _, _ in sty]
    res = {"machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)", "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "repeats": a.repeats, "sizes": {str(k): v for k, v in sizes.items()}, "strong": {str(k): v for k, v in strong.items()}}
    ncs = sorted(sizes)
    md = [f"Measured {res['date']} on {res['machine']}, one thread per rank, medians of {a.repeats} interleaved runs "
          f"(`scripts/scale`; dense compression, fallback law of {a.model.name} on both types).", "",
          "Pair time per atom-step [us] against the number of particles:", "",
          "| particles | steps | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for nc in ncs:
        s = sizes[nc]
        md.append(f"| {s[names[0]]['atoms']} | {s[names[0]]['steps']} | " + " | ".join(f"{s[k]['pair_us_per_atom_step']:.3f}" for k in names) + " |")
    md += ["", "Spread of the pair time per atom-step over the sizes (largest / smallest - 1), and peak memory:", "",
           "| style | spread | peak RSS at the largest size [MB] | bytes per particle (growth between the two largest sizes) |", "|---|---|---|---|"]
    res["spread"] = {}
    res["bytes_per_particle"] = {}
    for k in names:
        v = [sizes[nc][k]["pair_us_per_atom_step"] for nc in ncs]
        spread = max(v) / min(v) - 1.0
        bpp = None
        if len(ncs) >= 2:
            a1, a2 = sizes[ncs[-2]][k], sizes[ncs[-1]][k]
            bpp = (a2["maxrss_mb"] - a1["maxrss_mb"]) * 2**20 / (a2["atoms"] - a1["atoms"])
        res["spread"][k], res["bytes_per_particle"][k] = spread, bpp
        md.append(f"| {k} | {100 * spread:.0f}% | {sizes[ncs[-1]][k]['maxrss_mb']:.0f} | {'n/a' if bpp is None else f'{bpp:.0f}'} |")
    md += ["", f"Strong scaling at {strong[1][names[0]]['atoms']} particles (loop time per step, 1 and 2 ranks):", "",
           "| style | 1 rank [s/step] | 2 ranks [s/step] | speed-up | efficiency |", "|---|---|---|---|---|"]
    res["efficiency"] = {}
    for k in names:
        t1, t2 = strong[1][k]["loop_s_per_step"], strong[2][k]["loop_s_per_step"]
        res["efficiency"][k] = t1 / (2 * t2)
        md.append(f"| {k} | {t1:.4f} | {t2:.4f} | {t1 / t2:.2f} | {100 * t1 / (2 * t2):.0f}% |")
    publish(out, "scale", res, "\n".join(md) + "\n")


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/scale", main))
