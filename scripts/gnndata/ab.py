"""A/B timing of builds of the plugin: the report's compression (1000 spheres of a packing no
training run used) with pair granular and with each (plugin folder, pair style) given, the runs
interleaved, one thread; the medians of the pair time per atom-step, their ratios to pair
granular and the median of the ratios within each repeat, and whether the runs' final thermo lines are identical.

    scripts/ab --arm NAME PLUGIN_DIR STYLE [--arm ...] [--repeats 5] [--n 1000] [--strain 0.004]
               [--gnn-dtfrac X]

STYLE is `none` or a model file, optionally followed by pair style keywords in the same
argument ("none implicit yes implicit_filter 10"; "m0.gnn threads 2" runs the network on two
threads, every arm's LAMMPS on one MPI rank); PLUGIN_DIR is a folder with gnnplugin.so
(for example a copy of build/plugin of another commit). --gnn-dtfrac runs the gnn arms at X
times T_R (pair granular stays at the deck's 0.1): their ratios to pair granular are then per
atom-step, not per strain. Writes OUT/ab.json.
"""

from __future__ import annotations

import json
import os
import statistics
from pathlib import Path

from .procs import run_lmp
from .report import COMMON, DECKS, make_packings, timing
from .cli import Parser, backstop


def main() -> None:
    ap = Parser()
    ap.add_argument("--arm", nargs=3, action="append", metavar=("NAME", "PLUGIN_DIR", "STYLE"), required=True)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--strain", type=float, default=0.004)
    ap.add_argument("--out", type=Path, default=Path("build/ab"))
    ap.add_argument("--gnn-dtfrac", type=float, default=None)
    a = ap.parse_args()
    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    packs = make_packings(out, a.n, [1])
    base = {**COMMON, "dim": 3, "packing": packs[1], "rate": 1.0, "strain": a.strain, "n0": 0, "wlen": 0,
            "K": 10**9, "runpost": "yes"}
    arms = [("granular", None, None)] + [(n, Path(p).resolve(), s) for n, p, s in a.arm]
    times: dict[str, list[float]] = {n: [] for n, _, _ in arms}
    last: dict[str, set[str]] = {n: set() for n, _, _ in arms}
    for r in range(a.repeats):
        for name, plugin, style in arms:
            d = out / name
            d.mkdir(exist_ok=True)
            v = dict(base, out=f"t{r}")
            env = {"RAYON_NUM_THREADS": "1"}
            if style is None:
                v["pstyle"] = "granular"
            else:
                v["pstyle"] = "gnn"
                model, *args = style.split()
                if model != "none":
                    v["gnnmodel"] = str(Path(model).resolve())
                if args:
                    v["gnnargs"] = " ".join(args)
                if a.gnn_dtfrac is not None:
                    v["dtfrac"] = repr(a.gnn_dtfrac)
                env["LAMMPS_PLUGIN_PATH"] = str(plugin)
            run_lmp(DECKS / "compress.in", d, f"t{r}.log", v, env=env, nocite=True)
            t = timing(d / f"t{r}.log")
            times[name].append(1e6 * t["pair_s"] / (t["steps"] * t["atoms"]))
            text = (d / f"t{r}.log").read_text().splitlines()
            i = max(k for k, l in enumerate(text) if l.startswith("Loop time"))
            last[name].add(text[i - 1])
    med = {n: statistics.median(v) for n, v in times.items()}
    # the ratio within each repeat (the arms of one repeat ran back to back), then its median:
    # a slow spell of the shared machine slows the arms of a repeat alike
    paired = {n: statistics.median(t / g for t, g in zip(v, times["granular"])) for n, v in times.items()}
    res = {"repeats": a.repeats, "n": a.n, "strain": a.strain,
           "arms": {n: {"pair_us_per_atom_step": times[n], "median": med[n], "ratio_to_granular": med[n] / med["granular"], "paired_ratio_median": paired[n],
                        "final_thermo": sorted(last[n])} for n in times}}
    (out / "ab.json").write_text(json.dumps(res, indent=1))
    for n in times:
        print(f"ab: {n:>12}: pair {med[n]:.3f} us/atom-step (median of {a.repeats}: {', '.join(f'{x:.3f}' for x in times[n])}), "
              f"{med[n] / med['granular']:.2f} x granular (per repeat: median {paired[n]:.2f}); final thermo {'reproducible' if len(last[n]) == 1 else 'varies'}: {sorted(last[n])[0].split()[:4]}")


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/ab", main))
