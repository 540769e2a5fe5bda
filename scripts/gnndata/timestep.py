"""Error against run time across time steps: one unseen packing compressed to the same strain at
the same strain rate by pair granular at a ladder of time steps (fractions of the Rayleigh time
T_R of the smallest particle, continued by doubling up to the first unstable one) and by every
coarse-step model at its own time step, and by pair gnn with the implicit step (`implicit yes`,
src/pair/implicit.rs) at time steps far above the explicit limit, with the analytic law (gnn
none) and with each learned model of --implicit-models, timed in one invocation.

    scripts/timestep_report [--models coarse.gnn ...] [--ladder 0.05,0.1,0.2,0.3,0.5,1] [--n 1000]
                            [--implicit 3,5,10,20] [--implicit-models m.gnn ...] [--implicit-tol 0.1]
                            [--implicit-damping 1] [--implicit-filter 0,10,20] [--implicit-friction 0.03]
                            [--rmin 0.4e-3] [--rmax 0.6e-3] [--seed 41] [--strain 0.02]
                            [--repeats 3] [--out build/timestep_report]

The reference is pair granular at the smallest time step of the ladder. Per style:
  - wall time of the LAMMPS process and loop time of the compression (medians of the repeats;
    the repeats are interleaved: repeat 1 of every style, then repeat 2, ...), and their ratios
    to pair granular at 0.1 T_R;
  - axial stress-strain deviation against the reference (max and mean relative, over the
    reference states whose stress exceeds 10% of its final stress, the style's curve interpolated
    at the reference strains), coordination deviation (max absolute);
  - at the end: mean and maximum particle position error in mean diameters, NPMNCF Pearson
    (per particle its largest normal contact force over the mean normal contact force) against
    the reference;
  - stable: the run finished with every atom and finite values.
The inertial number I = rate d sqrt(rho / p) of the reference at its final stress is reported.
Every gnn style is judged against issue 17's bars (`BARS`: stable, stress within 5%, mean
position error below 0.1 diameter, 10 times pair granular at 0.1 T_R and 3 times its largest
step within 5% in wall time); the report names the bars each misses and the styles meeting all.
Writes OUT/report.json, OUT/report.md and OUT/pareto.png (stress deviation against wall time).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .cli import ArgError, Once, Parser, backstop, input_file, number, output_folder, path, whole
from .procs import run_lmp
from .report import last_positions
from .sweep import rayleigh_time
from .validate import series

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "uniaxial"
GNN_TRAIN = ROOT / "target" / "release" / "gnn-train"
MATERIAL = {"model": "hertz_cr", "E": 1e7, "nu": 0.3, "e": 0.5, "mu": 0.5, "density": 2500}
RATE = 1.0


def fractions(text: str) -> list[float]:
    """A comma-separated list of time steps in T_R (empty: none)."""
    return ladder(text) if text.strip() else []


def numbers(text: str) -> list[float]:
    """The distinct numbers of a comma-separated list, sorted."""
    try:
        return sorted({float(x) for x in text.split(",")})
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None


def filters(text: str) -> list[float]:
    """A comma-separated list of implicit_filter values W >= 0."""
    v = numbers(text)
    if not all(x >= 0 and math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"{text!r}: every implicit_filter value must be finite and >= 0")
    return v


def ladder(text: str) -> list[float]:
    v = numbers(text)
    if not v or not all(0 < x < 100 and math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"{text!r}: every fraction of T_R must be in (0, 100)")
    return v


def describe(model: Path) -> dict:
    r = subprocess.run([str(GNN_TRAIN), "describe", "--model", str(model)], capture_output=True, text=True)
    if r.returncode != 0:
        raise ArgError(f"--models {model}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def curve_errors(ref: np.ndarray, test: np.ndarray) -> dict:
    """Columns: step time strain s_axial s_lateral coordination ke."""
    final = ref[-1, 3]
    keep = ref[:, 3] > 0.1 * final
    eps = ref[keep, 2]
    inside = eps <= test[-1, 2] * (1 + 1e-9)
    if not np.all(np.isfinite(test)) or not inside.any():
        return {"stress_max_rel": math.inf, "stress_mean_rel": math.inf, "coordination_max_abs": math.inf}
    s = np.interp(eps[inside], test[:, 2], test[:, 3])
    rel = np.abs(s - ref[keep, 3][inside]) / np.abs(ref[keep, 3][inside])
    z = np.interp(ref[:, 2], test[:, 2], test[:, 5])
    return {"stress_max_rel": float(rel.max()), "stress_mean_rel": float(rel.mean()),
            "coordination_max_abs": float(np.max(np.abs(z - ref[:, 5]))),
            "strain_reached": float(test[-1, 2])}


def end_state(d: Path, tag: str) -> tuple[np.ndarray, np.ndarray, float, dict]:
    """Unwrapped positions [N,3] (sorted by id), per-particle NPMNCF [N] (NaN without contacts),
    mean diameter, and the last snapshot's contacts."""
    from .dumps import read_atoms, read_columns_file, read_local

    cols = read_columns_file(d / f"{tag}.columns")
    fr = read_atoms(d / f"{tag}.atoms.dump", cols["atoms"])
    pos, diam = last_positions(fr)
    loc = read_local(d / f"{tag}.contacts.dump", len(cols["contacts"]))
    rows = loc.rows[loc.offsets[-2]:loc.offsets[-1]]
    names = cols["contacts"]
    fn = np.abs(rows[:, names.index("fn")])
    ids = fr.ids
    ii = np.searchsorted(ids, rows[:, 0].astype(np.int64))
    jj = np.searchsorted(ids, rows[:, 1].astype(np.int64))
    pmax = np.full(len(ids), -np.inf)
    np.maximum.at(pmax, ii, fn)
    np.maximum.at(pmax, jj, fn)
    pmax[np.isinf(pmax)] = np.nan
    npm = pmax / fn.mean() if len(fn) else pmax
    return pos, npm, diam, {"contacts": int(len(fn))}


def run_style(d: Path, log: str, vars_: dict) -> dict:
    try:
        m = run_lmp(DECKS / "compress.in", d, log, vars_, env={"RAYON_NUM_THREADS": "1"}, nocite=True)
        return {**m, "ok": True}
    except RuntimeError as e:
        return {"ok": False, "error": str(e)[-300:]}


def loop_seconds(log: Path) -> float:
    import re

    loops = re.findall(r"^Loop time of ([0-9.eE+-]+)", log.read_text(errors="replace"), re.M)
    return float(sum(float(x) for x in loops))


def main(argv=None) -> int:
    ap = Parser(prog="scripts/timestep_report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", type=path, nargs="*", action=Once, default=[])
    ap.add_argument("--ladder", type=ladder, default="0.05,0.1,0.2,0.3,0.5,1", action=Once)
    ap.add_argument("--implicit", type=fractions, default="3,5,10,20", action=Once,
                    help="time steps [T_R] of the implicit runs (empty: none)")
    ap.add_argument("--implicit-models", type=path, nargs="*", action=Once, default=[],
                    help="learned models run with implicit yes at each --implicit step, beside gnn none")
    ap.add_argument("--implicit-tol", type=number(0), default=0.1, action=Once)
    ap.add_argument("--implicit-damping", type=number(0, 1, open_low=False, open_high=False), default=1.0, action=Once,
                    help="implicit_damping gamma of the implicit runs (1: backward Euler)")
    ap.add_argument("--implicit-filter", type=filters, default="0,10,20", action=Once,
                    help="implicit_filter W of the implicit runs, a comma-separated list (each W a run of every "
                         "implicit style; 0: the damping acts on every mode)")
    ap.add_argument("--implicit-friction", type=number(0, open_low=False), default=0.03, action=Once,
                    help="implicit_friction c of the implicit runs (0: a sliding contact's friction stays explicit)")
    ap.add_argument("--n", type=whole(2), default=1000, action=Once)
    ap.add_argument("--rmin", type=number(0), default=0.4e-3, action=Once)
    ap.add_argument("--rmax", type=number(0), default=0.6e-3, action=Once)
    ap.add_argument("--seed", type=whole(1), default=41, action=Once)
    ap.add_argument("--strain", type=number(0, 0.5), default=0.02, action=Once)
    ap.add_argument("--repeats", type=whole(1), default=3, action=Once)
    ap.add_argument("--out", type=path, default=ROOT / "build" / "timestep_report", action=Once)
    a = ap.parse_args(argv)
    if a.rmax < a.rmin:
        raise ArgError(f"--rmax {a.rmax} is below --rmin {a.rmin}")
    models = [input_file("--models", m).resolve() for m in a.models]
    implicit_models = [input_file("--implicit-models", m).resolve() for m in a.implicit_models]
    if models and not GNN_TRAIN.exists():
        raise ArgError(f"{GNN_TRAIN} missing (it describes the models): run scripts/setup.sh")
    out = output_folder("--out", a.out.resolve())
    t_start = time.perf_counter()
    tr = rayleigh_time({**MATERIAL, "rmin": a.rmin})
    styles = []  # (name, dtfrac, extra vars, model)
    for f in a.ladder:
        styles.append((f"granular {f:g} T_R", f, {"pstyle": "granular"}, None))
    if 0.1 not in a.ladder:
        styles.append(("granular 0.1 T_R", 0.1, {"pstyle": "granular"}, None))
    for m in models:
        info = describe(m)
        if not info["coarse"]:
            raise ArgError(f"--models {m}: not a coarse-step model (stride {info['stride']})")
        lo, hi = info["timestep"]["min"], info["timestep"]["max"]
        # the stride times the 0.1 T_R of this packing's smallest particle, within the trained range
        dt = min(max(info["stride"] * 0.1 * tr, lo), hi)
        styles.append((f"gnn {m.stem}", dt / tr, {"pstyle": "gnn", "gnnmodel": m, "gnnstats": 1}, m))
    for w in a.implicit_filter:
        args = (f"implicit yes implicit_tol {a.implicit_tol!r} implicit_damping {a.implicit_damping!r} implicit_filter {w!r} "
                f"implicit_friction {a.implicit_friction!r}")
        for f in a.implicit:
            for m in [None, *implicit_models]:
                name = f"gnn {m.stem if m else 'none'} implicit {f:g} T_R" + (f" filter {w:g}" if w > 0 else "")
                styles.append((name, f, {"pstyle": "gnn", "gnnmodel": m or "none", "gnnargs": args, "gnnstats": 1}, m))

    pack = out / "packing"
    pack.mkdir(parents=True, exist_ok=True)
    if not (pack / "packing.data").exists():
        run_lmp(DECKS / "pack.in", pack, "pack.log", {**MATERIAL, "dim": 3, "n": a.n, "seed": a.seed, "rmin": a.rmin,
                                                      "rmax": a.rmax, "out": "packing", "decks": DECKS})
    base = {**MATERIAL, "dim": 3, "packing": pack / "packing.data", "rate": RATE, "strain": a.strain, "n0": 0, "wlen": 0,
            "rmin": a.rmin, "rmax": a.rmax, "decks": DECKS}
    res = {"machine": {"host": platform.node(), "cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
           "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "n": a.n, "rmin": a.rmin, "rmax": a.rmax,
           "seed": a.seed, "strain": a.strain, "rate": RATE, "rayleigh_time": tr, "repeats": a.repeats, "styles": {}}

    def rec_run(name, frac, extra):
        d = out / "runs" / name.replace(" ", "_")
        d.mkdir(parents=True, exist_ok=True)
        nsteps = round(a.strain / (RATE * frac * tr))
        r = run_style(d, "rec.log", {**base, **extra, "dtfrac": repr(frac), "K": max(1, nsteps), "out": "rec"})
        return d, r

    # the recorded runs (series, end snapshot); the ladder continues by doubling to the first unstable step
    recs = {}
    for name, frac, extra, _ in styles:
        recs[name] = rec_run(name, frac, extra)
    frac = max(a.ladder)
    at = len(a.ladder)  # after the ladder's rows, in increasing order
    while recs[f"granular {frac:g} T_R"][1]["ok"] and frac < 64:
        frac *= 2
        name = f"granular {frac:g} T_R"
        styles.insert(at, (name, frac, {"pstyle": "granular"}, None))
        at += 1
        recs[name] = rec_run(name, frac, {"pstyle": "granular"})
    print(f"timestep_report: recorded runs done ({time.perf_counter() - t_start:.0f} s)", flush=True)

    # timed runs, interleaved
    times = {name: [] for name, *_ in styles}
    for r in range(a.repeats):
        for name, frac, extra, _ in styles:
            if not recs[name][1]["ok"]:
                continue
            d = recs[name][0]
            m = run_style(d, f"time{r}.log", {**base, **extra, "dtfrac": repr(frac), "K": 10**9, "out": f"time{r}"})
            if m["ok"]:
                times[name].append({"wall": m["wall"], "loop": loop_seconds(d / f"time{r}.log")})
        print(f"timestep_report: timing repeat {r + 1} of {a.repeats} done ({time.perf_counter() - t_start:.0f} s)", flush=True)

    ref_name = f"granular {min(a.ladder):g} T_R"
    d_ref = recs[ref_name][0]
    ref = series(d_ref / "rec.series")
    pos_ref, npm_ref, diam, _ = end_state(d_ref, "rec")
    p_end = ref[-1, 3]
    res["reference"] = ref_name
    res["inertial_number"] = RATE * diam * math.sqrt(MATERIAL["density"] / p_end) if p_end > 0 else None
    for name, frac, extra, model in styles:
        d, rr = recs[name]
        s = {"dt_over_rayleigh": frac, "dt": frac * tr, "model": str(model) if model else None,
             "pair_style_args": extra.get("gnnargs", ""), "stable": rr["ok"]}
        if not rr["ok"]:
            s["error"] = rr["error"]
            res["styles"][name] = s
            continue
        t = times[name]
        s["wall_s"] = float(np.median([x["wall"] for x in t])) if t else None
        s["loop_s"] = float(np.median([x["loop"] for x in t])) if t else None
        s.update(curve_errors(ref, series(d / "rec.series")))
        pos, npm, _, cinfo = end_state(d, "rec")
        err = np.linalg.norm(pos - pos_ref, axis=1) / diam
        s["position_mean_diam"], s["position_max_diam"] = float(err.mean()), float(err.max())
        both = np.isfinite(npm) & np.isfinite(npm_ref)
        s["npmncf_pearson"] = float(np.corrcoef(npm[both], npm_ref[both])[0, 1]) if both.sum() > 2 else None
        s["stable"] = bool(np.all(np.isfinite(pos)))
        if extra.get("pstyle") == "gnn":
            g = series(d / "rec.gnnstats")
            if model is not None:
                s["fallback_fraction_end"] = float(g[-1, 3])
                s["fallback_fraction_cumulative"] = float(g[-1, 4])
            if "gnnargs" in extra:
                s["implicit_iterations_mean"] = float(g[:, 6].mean())
                s["implicit_residual_max"] = float(g[:, 7].max())
        res["styles"][name] = s
    base_t = res["styles"].get("granular 0.1 T_R", {})
    good = [s for n, s in res["styles"].items() if n.startswith("granular") and s.get("stable") and s.get("stress_max_rel", math.inf) <= 0.05]
    best_granular = max(good, key=lambda s: s["dt_over_rayleigh"]) if good else None
    res["largest_granular_within_5pct"] = best_granular["dt_over_rayleigh"] if best_granular else None
    for s in res["styles"].values():
        if s.get("wall_s") and base_t.get("wall_s"):
            s["speedup_vs_granular_0.1"] = base_t["wall_s"] / s["wall_s"]
            s["loop_speedup_vs_granular_0.1"] = base_t["loop_s"] / s["loop_s"]
        if s.get("wall_s") and best_granular and best_granular.get("wall_s"):
            s["speedup_vs_largest_granular_within_5pct"] = best_granular["wall_s"] / s["wall_s"]
    for name, s in res["styles"].items():
        if name.startswith("gnn"):
            s["bars"] = bars(s)
    meets = [n for n, s in res["styles"].items() if s.get("bars", {}).get("all")]
    res["meeting_every_bar"] = meets
    res["seconds"] = time.perf_counter() - t_start
    (out / "report.json").write_text(json.dumps(res, indent=1))
    (out / "report.md").write_text(markdown(res))
    plot(res, out / "pareto.png")
    print((out / "report.md").read_text())
    print(f"timestep_report: {out / 'report.json'}, {out / 'report.md'}, {out / 'pareto.png'} in {res['seconds']:.0f} s")
    return 0


# issue 17's bars for a style that replaces pair granular at a large time step: (key, what)
BARS = [("stable", "no NaN and no lost atom"),
        ("stress", "stress-strain within 5% (max deviation over stresses above 10% of the final one)"),
        ("positions", "mean position error at the end below 0.1 mean diameter"),
        ("speedup_0.1", "wall time at least 10 times less than pair granular at 0.1 T_R"),
        ("speedup_largest", "wall time at least 3 times less than pair granular at its largest step within 5%")]


def bars(s: dict) -> dict:
    """Which of `BARS` style `s` meets (a bar whose figure is missing is not met), and "all"."""
    known = lambda key: s.get(key) is not None and math.isfinite(s[key])
    at_least = lambda key, bound: known(key) and s[key] >= bound
    at_most = lambda key, bound: known(key) and s[key] <= bound
    below = lambda key, bound: known(key) and s[key] < bound
    b = {"stable": bool(s.get("stable")), "stress": at_most("stress_max_rel", 0.05),
         "positions": below("position_mean_diam", 0.1), "speedup_0.1": at_least("speedup_vs_granular_0.1", 10.0),
         "speedup_largest": at_least("speedup_vs_largest_granular_within_5pct", 3.0)}
    b["all"] = all(b[k] for k, _ in BARS)
    return b


def f(v, spec):
    return "-" if v is None else (f"{v:{spec}}" if math.isfinite(v) else "inf")


def markdown(res: dict) -> str:
    m = res["machine"]
    lines = [f"Measured {res['date']} on {m['host']} ({m['cpu']}, {m['cores']} cores), one rank, one thread: uniaxial compression "
             f"of {res['n']} spheres (seed {res['seed']}, R {res['rmin'] * 1e3:g}-{res['rmax'] * 1e3:g} mm, Hertz-Mindlin, mu 0.5) "
             f"at {res['rate']:g} /s to strain {res['strain']:g} (inertial number {f(res['inertial_number'], '.1e')} at the end); "
             f"T_R = {res['rayleigh_time']:.3e} s; errors against {res['reference']}; times are medians of {res['repeats']} "
             f"interleaved runs. Largest pair granular step within 5% stress deviation: "
             f"{f(res['largest_granular_within_5pct'], 'g')} T_R.", "",
             "| style | dt / T_R | stable | wall s | loop s | speed-up vs granular 0.1 T_R | vs largest granular within 5% "
             "| stress dev. max / mean | coordination dev. | position error mean / max [diam] | NPMNCF Pearson | fallback (end) "
             "| CG iterations (mean) | bars missed |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    def missed(s: dict) -> str:
        if "bars" not in s:
            return ""
        return ", ".join(k for k, _ in BARS if not s["bars"][k]) or "none"

    for name, s in res["styles"].items():
        if not s["stable"] or "stress_max_rel" not in s:
            lines.append(f"| {name} | {s['dt_over_rayleigh']:g} | no | | | | | | | | | | | {missed(s)} |")
            continue
        lines.append(f"| {name} | {s['dt_over_rayleigh']:g} | yes | {f(s.get('wall_s'), '.2f')} | {f(s.get('loop_s'), '.2f')} | "
                     f"{f(s.get('speedup_vs_granular_0.1'), '.2f')} | {f(s.get('speedup_vs_largest_granular_within_5pct'), '.2f')} | "
                     f"{f(s['stress_max_rel'], '.2%')} / {f(s['stress_mean_rel'], '.2%')} | {f(s['coordination_max_abs'], '.3f')} | "
                     f"{f(s['position_mean_diam'], '.2e')} / {f(s['position_max_diam'], '.2e')} | {f(s.get('npmncf_pearson'), '.4f')} | "
                     f"{f(s.get('fallback_fraction_end'), '.1%')} | {f(s.get('implicit_iterations_mean'), '.1f')} | {missed(s)} |")
    meets = res.get("meeting_every_bar", [])
    lines += ["", "Bars (issue 17), judged for every gnn style: " + "; ".join(f"{k}: {what}" for k, what in BARS) + ".",
              ("Styles meeting every bar: " + ", ".join(meets) + ".") if meets else "No style meets every bar."]
    return "\n".join(lines) + "\n"


def plot(res: dict, p: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, s in res["styles"].items():
        if not s.get("stable") or not s.get("wall_s") or not math.isfinite(s.get("stress_max_rel", math.inf)):
            continue
        y = max(s["stress_max_rel"], 1e-7)
        mk = "o" if name.startswith("gnn") else "*"
        ax.scatter(s["wall_s"], y, marker=mk, s=70, zorder=3)
        ax.annotate(name, (s["wall_s"], y), textcoords="offset points", xytext=(5, 3), fontsize=7)
    ax.axhline(0.05, color="grey", ls="--", lw=0.8)
    ax.set(xscale="log", yscale="log", xlabel="wall time to the final strain [s]", ylabel="max rel. axial stress deviation (floor 1e-7)",
           title="error against wall time across time steps")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(p, dpi=120)


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/timestep_report", main))
