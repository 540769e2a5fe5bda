"""Error against run time: the same uniaxial compression with pair granular (the reference),
pair gnn none and pair gnn with each model, timed several times in one invocation, and the
errors of each against the reference; then the cost at three particle counts.

    scripts/report [--models m0.gnn small.gnn ...] [--n 1000] [--strain 0.004] [--repeats 3]
                   [--scale 1,4,20] [--scale-steps 150] [--out build/report]

Per style: wall time and pair time per atom-step (LAMMPS's timing breakdown, medians over the
repeats, which run interleaved: every style once per repeat) and their ratios to pair granular;
peak resident memory of the LAMMPS process; and from one recorded run each (snapshots at a quarter, half, three quarters and the end):
  - per-contact force error on the reference's contacts: the model evaluated (`gnn-train eval
    --run`) on the snapshots of the pair gnn none run, which follows pair granular bit for bit;
  - axial stress-strain deviation (max and mean relative, where the reference stress exceeds 10%
    of its final value), coordination number deviation (max absolute);
  - particle position error at the end of the run, in mean diameters (max and RMS);
  - the fallback fraction (compute pair gnn).
Scaling: the packing replicated (LAMMPS `replicate`) to each factor of --scale, every style run
for --scale-steps steps, pair time per atom-step.
Writes OUT/report.json (every figure), OUT/report.md (the tables) and OUT/error_vs_time.png;
with the default OUT it also puts the tables into README.md, between the report markers.
Every argument is checked before the first LAMMPS run: a missing model file, a bad number or an
OUT that cannot be a folder is refused with a message naming it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .cli import ArgError, Once, Parser, backstop, input_file, number, output_folder, path, whole
from .procs import run_lmp
from .results import fmt, update_readme
from .validate import stress_deviation

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "uniaxial"
GNN_TRAIN = ROOT / "target" / "release" / "gnn-train"
# --scale factors and how the packing is replicated along x, y, z for each
REPLICAS = {1: (1, 1, 1), 2: (2, 1, 1), 4: (2, 2, 1), 8: (2, 2, 2), 10: (5, 2, 1), 20: (5, 2, 2), 27: (3, 3, 3)}
COMMON = {"decks": DECKS, "model": "hertz_cr", "E": 1e7, "nu": 0.3, "e": 0.5, "mu": 0.5, "density": 2500,
          "rmin": 0.4e-3, "rmax": 0.6e-3}
SEED = 41  # a packing that no training run used


def lmp(deck: Path, cwd: Path, log: str, vars_: dict) -> dict:
    """Runs LAMMPS with one thread for the model too; returns wall time and peak memory."""
    return run_lmp(deck, cwd, log, vars_, env={"RAYON_NUM_THREADS": "1"}, nocite=True)


def timing(log: Path) -> dict:
    """Loop time, steps, atoms and the Pair row's average time of the last run's breakdown."""
    text = log.read_text(errors="replace")
    loops = re.findall(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text, re.M)
    pairs = re.findall(r"^Pair\s*\|\s*([0-9.eE+-]+)\s*\|\s*([0-9.eE+-]+)", text, re.M)
    if not loops or not pairs:
        raise RuntimeError(f"{log}: no timing breakdown (run ... post yes)")
    loop, _, steps, atoms = loops[-1]
    return {"loop_s": float(loop), "steps": int(steps), "atoms": int(atoms), "pair_s": float(pairs[-1][1])}


def series(path: Path) -> np.ndarray:
    return np.loadtxt(path, comments="#", ndmin=2)


def curve_deviation(ref: np.ndarray, test: np.ndarray) -> dict:
    """The axial stress deviation of validate.stress_deviation and the coordination deviation
    (max absolute, rows matched by step)."""
    s = stress_deviation(ref, test)
    steps = np.intersect1d(ref[:, 0], test[:, 0])
    r, t = ref[np.isin(ref[:, 0], steps)], test[np.isin(test[:, 0], steps)]
    return {"stress_max_rel": s["max_rel"], "stress_mean_rel": s["mean_rel"],
            "coordination_max_abs": float(np.max(np.abs(t[:, 5] - r[:, 5]))), "finite": s["finite"],
            # kinetic energy at the end against the reference's (column 6 of compress.in's series)
            "ke_end_ratio": float(t[-1, 6] / r[-1, 6]) if r[-1, 6] > 0 else float("nan")}


def last_positions(fr) -> tuple[np.ndarray, float]:
    """Unwrapped positions of the last frame of per-atom dump frames `fr` (rows sorted by id),
    and the mean diameter."""
    c = fr.columns
    L = fr.box_hi[-1] - fr.box_lo[-1]
    pos = np.stack([c[k][-1] + c[i][-1] * L[n] for n, (k, i) in enumerate([("x", "ix"), ("y", "iy"), ("z", "iz")])], axis=-1)
    return pos, float(2 * c["radius"][-1].mean())


def final_positions(d: Path, tag: str) -> tuple[np.ndarray, float]:
    """Unwrapped positions of the last snapshot of a recorded run (rows sorted by id), and the
    mean diameter."""
    from .dumps import read_atoms, read_columns_file

    return last_positions(read_atoms(d / f"{tag}.atoms.dump", read_columns_file(d / f"{tag}.columns")["atoms"]))


def make_packings(out: Path, n: int, factors: list[int], seed: int = SEED) -> dict[int, Path]:
    """The base packing (pack.in, in OUT/packing, made once) and its replicas."""
    base = out / "packing"
    base.mkdir(parents=True, exist_ok=True)
    data = base / "packing.data"
    if not data.exists():
        lmp(DECKS / "pack.in", base, "pack.log", {**COMMON, "dim": 3, "n": n, "seed": seed, "out": "packing"})
    files = {}
    for f in factors:
        if f == 1:
            files[f] = data
            continue
        reps = REPLICAS[f]  # checked by scale_factors
        p = base / f"packing_x{f}.data"
        if not p.exists():
            deck = base / f"replicate_x{f}.in"
            deck.write_text("units si\natom_style sphere\ndimension 3\nboundary p p p\n"
                            f"read_data {data}\nreplicate {reps[0]} {reps[1]} {reps[2]}\nwrite_data {p.name}\n")
            lmp(deck, base, f"replicate_x{f}.log", {})
        files[f] = p
    return files


def convert(d: Path, tag: str, style: str) -> Path:
    from .convert import convert_run

    out = d / f"{tag}.safetensors"
    if not out.exists():
        params = {**{k: v for k, v in COMMON.items() if k != "decks"}, "dim": 3, "seed": SEED, "pstyle": style}
        params = {k: (str(v) if isinstance(v, Path) else v) for k, v in params.items()}
        convert_run(d, tag, params, out)
    return out


def scale_factors(text: str) -> list[int]:
    """argparse type of --scale: a comma-separated list of replication factors."""
    try:
        factors = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of whole numbers") from None
    bad = [f for f in factors if f not in REPLICAS]
    if bad:
        raise argparse.ArgumentTypeError(f"factor {bad[0]} is not one of {' '.join(map(str, REPLICAS))}")
    return factors


def model_files(given: list[Path] | None) -> list[Path]:
    """The model files to report: every one given with --models must exist (a typo is an error,
    not a model left out); without --models, those of build/models/ that exist."""
    if given is None:
        found = [p for m in ("m0", "small", "default", "m0_rollout") if (p := ROOT / "build" / "models" / f"{m}.gnn").exists()]
        if not found:
            raise ArgError("no model file in build/models/ (train them first: scripts/run_main.sh, or give --models)")
        return [m.resolve() for m in found]
    if not given:
        raise ArgError("--models: no model file given")
    for m in given:
        input_file("--models", m)
    names = [m.stem for m in given]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ArgError(f"--models: two model files named {sorted(dup)[0]}.gnn (styles are named by the file name)")
    return [m.resolve() for m in given]


def main(argv=None) -> int:
    ap = Parser(prog="scripts/report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", type=path, nargs="*", action=Once)
    ap.add_argument("--n", type=whole(2), default=1000, action=Once)
    ap.add_argument("--strain", type=number(0, 1), default=0.004, action=Once)
    ap.add_argument("--repeats", type=whole(1), default=3, action=Once)
    ap.add_argument("--scale", type=scale_factors, default="1,4,20", action=Once)
    ap.add_argument("--scale-steps", type=whole(1), default=150, action=Once)
    ap.add_argument("--scale-repeats", type=whole(1), default=2, action=Once)
    ap.add_argument("--out", type=path, default=ROOT / "build" / "report", action=Once)
    a = ap.parse_args(argv)
    t_start = time.perf_counter()
    # the arguments given first, then what is looked for without them (build/models/)
    models = model_files(a.models) if a.models is not None else None
    out = output_folder("--out", a.out.resolve())
    models = models or model_files(None)
    if not GNN_TRAIN.exists():
        raise ArgError(f"{GNN_TRAIN} missing (it scores the models' forces): run scripts/setup.sh")
    shutil.rmtree(out / "runs", ignore_errors=True)
    factors = a.scale
    packs = make_packings(out, a.n, sorted(set(factors) | {1}))

    styles = [("granular", "granular", None), ("gnn none", "gnn", None)] + [(f"gnn {m.stem}", "gnn", m) for m in models]
    run_vars = {**COMMON, "dim": 3, "packing": packs[1], "rate": 1.0, "strain": a.strain, "n0": 0, "wlen": 0}
    res: dict = {"machine": {"host": platform.node(), "cpu": platform.processor() or platform.machine(),
                             "cores": os.cpu_count(), "python": platform.python_version()},
                 "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                 "n": a.n, "strain": a.strain, "repeats": a.repeats, "styles": {}}
    runs = out / "runs"
    dirs, extras = {}, {}
    for name, pstyle, model in styles:
        dirs[name] = runs / name.replace(" ", "_")
        dirs[name].mkdir(parents=True, exist_ok=True)
        extras[name] = {"pstyle": pstyle, **({"gnnmodel": model} if model is not None else {})}
    # timed runs, interleaved (repeat after repeat, every style in each), so that every style
    # sees the same spells of a shared machine: no snapshots, the timing breakdown of the one
    # run segment
    times: dict = {name: [] for name, _, _ in styles}
    for r in range(a.repeats):
        for name, _, _ in styles:
            d = dirs[name]
            m = lmp(DECKS / "compress.in", d, f"time{r}.log", {**run_vars, **extras[name], "K": 10**9, "runpost": "yes", "out": f"time{r}"})
            times[name].append({**m, **timing(d / f"time{r}.log")})
    for name, _, model in styles:
        d, ts = dirs[name], times[name]
        # the recorded run: four snapshots, the fallback statistics
        rec = {**run_vars, **extras[name], "out": "rec", "gnnstats": 1 if model is not None else 0}
        nsteps = ts[0]["steps"]
        rec["K"] = max(1, nsteps // 4)
        lmp(DECKS / "compress.in", d, "rec.log", rec)
        atom_steps = ts[0]["atoms"] * ts[0]["steps"]
        res["styles"][name] = {
            "model": str(model) if model else None,
            "wall_s": [t["wall"] for t in ts], "pair_s": [t["pair_s"] for t in ts],
            "loop_s": [t["loop_s"] for t in ts],
            "wall_us_per_atom_step": float(np.median([t["wall"] for t in ts]) / atom_steps * 1e6),
            "pair_us_per_atom_step": float(np.median([t["pair_s"] for t in ts]) / atom_steps * 1e6),
            "maxrss_mb": float(max(t["maxrss_mb"] for t in ts)),
            "atoms": ts[0]["atoms"], "steps": nsteps,
        }
        print(f"report: {name}: pair {res['styles'][name]['pair_us_per_atom_step']:.3f} us/atom-step, "
              f"wall {np.median([t['wall'] for t in ts]):.1f} s (median of {a.repeats} interleaved)", flush=True)

    ref = res["styles"]["granular"]
    gref = series(runs / "granular" / "rec.series")
    pos_ref, diam = final_positions(runs / "granular", "rec")
    none_file = convert(runs / "gnn_none", "rec", "gnn")
    for name, pstyle, model in styles:
        s = res["styles"][name]
        d = runs / name.replace(" ", "_")
        s["wall_ratio"] = s["wall_us_per_atom_step"] / ref["wall_us_per_atom_step"]
        s["pair_ratio"] = s["pair_us_per_atom_step"] / ref["pair_us_per_atom_step"]
        s.update(curve_deviation(gref, series(d / "rec.series")))
        pos, _ = final_positions(d, "rec")
        err = np.linalg.norm(pos - pos_ref, axis=1) / diam
        s["position_max_diam"], s["position_rms_diam"] = float(err.max()), float(np.sqrt(np.mean(err**2)))
        if model is not None:
            fb = series(d / "rec.gnnstats")
            s["fallback_fraction"] = float(fb[-1, 4])
            r = subprocess.run([str(GNN_TRAIN), "eval", "--model", str(model), "--run", str(none_file)],
                               capture_output=True, text=True, check=True)
            m = json.loads(r.stdout[r.stdout.index("{"):])
            s["force_normal_rel_rmse"] = m["normal_rel_rmse"]
            s["force_tangential_rel_rmse"] = m["tangential_rel_rmse"]
            s["npmncf_pearson"] = m["npmncf_pearson"]
            s["contacts_scored"] = m["contacts"]
        else:
            s["fallback_fraction"] = None

    # scaling: every style on each replica for a fixed number of steps
    res["scaling"] = {}
    for f in sorted(set(factors)):
        # the strain that gives --scale-steps steps at this timestep
        strain = a.strain * a.scale_steps / ref["steps"]
        ts: dict = {name: [] for name, _, _ in styles}
        sdirs = {name: runs / "scaling" / f"x{f}_{name.replace(' ', '_')}" for name, _, _ in styles}
        for d in sdirs.values():
            d.mkdir(parents=True, exist_ok=True)
        for r in range(a.scale_repeats):
            # interleaved, as the timed runs above
            for name, _, _ in styles:
                d = sdirs[name]
                lmp(DECKS / "compress.in", d, f"t{r}.log", {**run_vars, **extras[name], "packing": packs[f], "strain": strain,
                                                            "K": 10**9, "runpost": "yes", "out": f"t{r}"})
                ts[name].append(timing(d / f"t{r}.log"))
        for name, _, _ in styles:
            t0 = ts[name][0]
            atom_steps = t0["atoms"] * t0["steps"]
            res["scaling"].setdefault(name, []).append({
                "atoms": t0["atoms"], "steps": t0["steps"],
                "pair_us_per_atom_step": float(np.median([t["pair_s"] for t in ts[name]]) / atom_steps * 1e6),
                "loop_us_per_atom_step": float(np.median([t["loop_s"] for t in ts[name]]) / atom_steps * 1e6)})
        print(f"report: scaling x{f} ({res['scaling']['granular'][-1]['atoms']} atoms) done", flush=True)
    res["seconds"] = time.perf_counter() - t_start
    (out / "report.json").write_text(json.dumps(res, indent=1))
    (out / "report.md").write_text(markdown(res))
    plot(res, out / "error_vs_time.png")
    print((out / "report.md").read_text())
    if out == (ROOT / "build" / "report").resolve():
        update_readme(ROOT / "README.md", markdown(res), "report")
    print(f"report: {out / 'report.json'}, {out / 'report.md'}, {out / 'error_vs_time.png'} in {res['seconds']:.0f} s")
    return 0


def markdown(res: dict) -> str:
    m = res["machine"]
    lines = [f"Measured {res['date']} on {m['host']} ({m['cpu']}, {m['cores']} cores), one MPI rank, one thread: "
             f"uniaxial compression of {res['n']} spheres (seed {SEED}, R 0.4-0.6 mm, Hertz-Mindlin, mu 0.5) "
             f"to strain {res['strain']}, medians of {res['repeats']} runs; errors against pair granular.", "",
             "| style | pair us/atom-step | pair ratio | wall ratio | peak RSS MB | normal F rel. RMSE | tangential F rel. RMSE "
             "| stress dev. max / mean | coordination dev. | position error max / RMS [diam] | KE end / granular's | fallback |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in res["styles"].items():
        lines.append(f"| {name} | {s['pair_us_per_atom_step']:.3f} | {s['pair_ratio']:.2f} | {s['wall_ratio']:.2f} | "
                     f"{s['maxrss_mb']:.0f} | {fmt(s.get('force_normal_rel_rmse'), '.2%')} | "
                     f"{fmt(s.get('force_tangential_rel_rmse'), '.2%')} | {s['stress_max_rel']:.2%} / {s['stress_mean_rel']:.2%} | "
                     f"{s['coordination_max_abs']:.3f} | {s['position_max_diam']:.2e} / {s['position_rms_diam']:.2e} | "
                     f"{s['ke_end_ratio']:.2f} | {fmt(s['fallback_fraction'], '.2%')} |")
    lines += ["", "Scaling (pair time per atom-step [us], packing replicated):", ""]
    sizes = [p["atoms"] for p in res["scaling"]["granular"]]
    lines.append("| style | " + " | ".join(f"{n} atoms" for n in sizes) + " |")
    lines.append("|---|" + "---|" * len(sizes))
    for name, pts in res["scaling"].items():
        lines.append(f"| {name} | " + " | ".join(f"{p['pair_us_per_atom_step']:.3f}" for p in pts) + " |")
    return "\n".join(lines) + "\n"


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, s in res["styles"].items():
        # exact styles have zero error: shown at a floor so that they appear on log axes
        y = max(s["stress_max_rel"], 1e-7)
        mk = "*" if name == "granular" else ("s" if name == "gnn none" else "o")
        ax.scatter(s["pair_ratio"], y, marker=mk, s=120 if mk == "*" else 60, label=name, zorder=3)
        ax.annotate(name, (s["pair_ratio"], y), textcoords="offset points", xytext=(6, 4), fontsize=8)
    ax.set(xscale="log", yscale="log", xlabel="pair time / pair granular (same invocation)",
           ylabel="max rel. axial stress deviation (floor 1e-7)", title="error against run time")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/report", main))
