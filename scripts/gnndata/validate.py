"""Validation of a learned model inside LAMMPS: the same uniaxial compression of packings that no
training run used, with pair granular and with pair gnn MODEL, compared on the axial
stress-strain curve; plus a run started far outside the envelope (overlaps twice the largest
trained, velocities ten times larger) that the fallback must take over.

    python -m gnndata.validate --model build/models/m0.gnn [--n 1500] [--strain 0.02] [--out DIR]

Writes DIR/validate.json (every figure) and DIR/stress_strain_gnn.png.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .procs import run_lmp
from .cli import Parser, backstop

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "uniaxial"

# unseen packings: a seed no default run used, and a size distribution between trained ones
CASES = [
    {"name": "unseen seed 21, R 0.4-0.6 mm", "seed": 21, "rmin": 0.4e-3, "rmax": 0.6e-3},
    {"name": "unseen seed 22, unseen size ratio 1.86 (R 0.35-0.65 mm)", "seed": 22, "rmin": 0.35e-3, "rmax": 0.65e-3},
]


def lmp(deck: Path, cwd: Path, log: str, vars_: dict) -> float:
    """Runs LAMMPS (see procs.run_lmp); returns its wall time [s]."""
    return run_lmp(deck, cwd, log, vars_)["wall"]


def series(path: Path) -> np.ndarray:
    return np.loadtxt(path, comments="#", ndmin=2)


def stress_deviation(ref: np.ndarray, test: np.ndarray) -> dict:
    """Max and mean relative deviation of the axial stress where the reference exceeds 10% of
    its final value (rows matched by step)."""
    steps = np.intersect1d(ref[:, 0], test[:, 0])
    r = ref[np.isin(ref[:, 0], steps)]
    t = test[np.isin(test[:, 0], steps)]
    mask = np.abs(r[:, 3]) > 0.1 * abs(r[-1, 3])
    dev = np.abs(t[mask, 3] - r[mask, 3]) / np.abs(r[mask, 3])
    return {"max_rel": float(dev.max()), "mean_rel": float(dev.mean()), "rows": int(mask.sum()),
            "finite": bool(np.all(np.isfinite(test)))}


def gnn_diagnostics(log: Path) -> dict:
    """Last values of the compute pair gnn columns in the thermo output of compress.in."""
    text = log.read_text(errors="replace")
    warn = [l for l in text.splitlines() if l.startswith("WARNING: Pair gnn")]
    lost = "Lost atoms" in text
    return {"warning": warn[0] if warn else "", "lost_atoms": lost}


def main(argv=None) -> int:
    ap = Parser()
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--n", type=int, default=1500)
    ap.add_argument("--strain", type=float, default=0.02)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    out = (a.out or ROOT / "build" / "validate" / a.model.stem).resolve()
    out.mkdir(parents=True, exist_ok=True)
    model = a.model.resolve()
    results = {"model": str(model), "n": a.n, "strain": a.strain, "cases": []}
    common = {"decks": DECKS, "model": "hertz_cr", "E": 1e7, "nu": 0.3, "e": 0.5, "mu": 0.5, "density": 2500}
    for case in CASES:
        d = out / f"seed{case['seed']}"
        d.mkdir(exist_ok=True)
        cv = {**common, "rmin": case["rmin"], "rmax": case["rmax"]}
        lmp(DECKS / "pack.in", d, "pack.log", {**cv, "dim": 3, "n": a.n, "seed": case["seed"], "out": "packing"})
        run = {**cv, "dim": 3, "packing": "packing.data", "rate": 1.0, "strain": a.strain, "K": 100000, "n0": 0, "wlen": 0, "gnnstats": 1}
        tg = lmp(DECKS / "compress.in", d, "granular.log", {**run, "pstyle": "granular", "out": "granular"})
        tn = lmp(DECKS / "compress.in", d, "gnn.log", {**run, "pstyle": "gnn", "gnnmodel": model, "out": "gnn"})
        g, n = series(d / "granular.series"), series(d / "gnn.series")
        dev = stress_deviation(g, n)
        fb = series(d / "gnn.gnnstats")
        res = {**case, **dev, "wall_granular_s": tg, "wall_gnn_s": tn, **gnn_diagnostics(d / "gnn.log"),
               "fallback_fraction_cumulative": float(fb[-1, 4]), "fallback_fraction_max_step": float(fb[:, 3].max())}
        results["cases"].append(res)
        print(f"validate: {case['name']}: axial stress max deviation {dev['max_rel']:.4f}, mean {dev['mean_rel']:.4f}, "
              f"fallback {res['fallback_fraction_cumulative']:.4f}, wall {tg:.1f} s granular / {tn:.1f} s gnn", flush=True)

    # far outside the envelope: overlaps twice the largest trained, velocities ten times larger
    d = out / "extreme"
    d.mkdir(exist_ok=True)
    ex = {"model": model, "E": 1e7}
    for style in ("granular", "gnn"):
        lmp(ROOT / "lammps-inputs" / "validate" / "extreme.in", d, f"{style}.log", {**ex, "pstyle": style, "out": style})
    g, n = series(d / "granular.series"), series(d / "gnn.series")
    fb = series(d / "gnn.gnnstats")
    rel = float(np.max(np.abs(n[:, 1] - g[:, 1]) / np.maximum(np.abs(g[:, 1]), 1e-300)))
    results["extreme"] = {"pressure_max_rel_deviation": rel, "fallback_fraction_first_step": float(fb[0, 3]),
                          "fallback_fraction_cumulative": float(fb[-1, 4]), "finite": bool(np.all(np.isfinite(n))),
                          **gnn_diagnostics(d / "gnn.log")}
    print(f"validate: far outside the envelope: pressure deviation {rel:.2e}, fallback first step "
          f"{results['extreme']['fallback_fraction_first_step']:.3f}", flush=True)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(CASES), figsize=(6 * len(CASES), 4.5))
    for ax, case in zip(np.atleast_1d(axes), CASES):
        d = out / f"seed{case['seed']}"
        g, n = series(d / "granular.series"), series(d / "gnn.series")
        ax.plot(g[:, 2], g[:, 3] / 1e3, label="pair granular", lw=2)
        ax.plot(n[:, 2], n[:, 3] / 1e3, "--", label=f"pair gnn {model.stem}", lw=1.5)
        ax.set(xlabel="axial strain", ylabel="axial stress [kPa]", title=case["name"])
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "stress_strain_gnn.png", dpi=120)
    (out / "validate.json").write_text(json.dumps(results, indent=1))
    print(f"validate: {out / 'validate.json'}, {out / 'stress_strain_gnn.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("gnndata.validate", main))
