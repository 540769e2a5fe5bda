"""The learned model on unseen packings at three confining pressures a decade apart (issue 18).

    PYTHONPATH=scripts .venv/bin/python -m gnndata.pressures --model M [--n 1530] [--strain 0.02]
                                                              [--pressures 1e-5,1e-4,1e-3] [--out DIR]
                                                              [--E 1e7] [--rate 1] [--e 0.5] [--mu 0.5] [--nu 0.3] [--seed 81]
                                                              [--spread K] [--jitter 1e-9]

For each pressure (pE, a fraction of E) one bimodal packing (radii 0.4 and 0.6 mm, seed 81 + k, no
training run's; --seed S gives seeds S + k instead) is made and relaxed by the project's pack.in, then:
  - compressed along z at 1 /s to --strain with pair granular and with pair gnn M (compress.in):
    axial stress deviation (max and mean, where the reference exceeds 10% of its final stress),
    the ratio of the kinetic energies (gnn over granular) at every series row, its maximum, and the
    cumulative fallback fraction;
  - started at rest (lammps-inputs/validate/relaxed_start.in: 30000 steps of pair gnn none, then
    1000 of the model): the largest kinetic energy over those 1000 steps relative to the relaxed
    packing's, and the work relative to the analytic law in the blend bands and on the learned
    contacts (compute pair gnn).
--E sets Young's modulus of the scene (the pressures stay fractions of it) and --rate the strain
rate [1/s]: with the rate scaled as sqrt(E / 1e7) the scene keeps the inertial number of the
default one, so it is the default scene in the features' dimensionless numbers (a test of the
features' scaling of E; for E = 7e10, glass, --rate 83.67).
--spread K also runs pair granular K more times from the same packing, each with every atom displaced
by a random vector of at most --jitter (a fraction of the smaller radius, 1e-9 by default: round-off
of the positions), and reports how far those runs drift from the unperturbed one by the same
measures (stress deviation, KE ratio): how close two runs of the same physics stay on that scene,
the floor below which a learned run's deviation says nothing about its forces.
--e sets the restitution coefficient of the scene, --mu its friction coefficient and --nu its Poisson
ratio (a model with e, mu or nu as an input, or the range warning and fallback of one without).
Writes DIR/pressures.json (default build/pressures/<model>) and prints one line per pressure.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from .procs import run_lmp
from .validate import DECKS, ROOT, series, stress_deviation
from .cli import Parser, backstop

RELAXED_DT = 3.46159330208942e-6  # relaxed_start.in's default timestep (E = 1e7)
COMMON = {"decks": DECKS, "model": "hertz_cr", "E": 1e7, "nu": 0.3, "e": 0.5, "mu": 0.5, "density": 2500}


def thermo_rows(log: Path) -> list[list[float]]:
    """The numeric rows of every thermo block of a LAMMPS log."""
    rows, inside = [], False
    for line in log.read_text(errors="replace").splitlines():
        w = line.split()
        if w[:1] == ["Step"]:
            inside = True
            continue
        if line.startswith("Loop time"):
            inside = False
        if inside and w and w[0].isdigit():
            try:
                rows.append([float(v) for v in w])
            except ValueError:
                pass
    return rows


def ke_ratio(ref: np.ndarray, test: np.ndarray) -> np.ndarray:
    """The kinetic energy of `test` over that of `ref` (series column 6) on their common steps."""
    steps = np.intersect1d(ref[:, 0], test[:, 0])
    return test[np.isin(test[:, 0], steps), 6] / np.maximum(ref[np.isin(ref[:, 0], steps), 6], 1e-300)


def main(argv=None) -> int:
    ap = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--n", type=int, default=1530)
    ap.add_argument("--strain", type=float, default=0.02)
    ap.add_argument("--pressures", default="1e-5,1e-4,1e-3")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--E", type=float, default=COMMON["E"], help="Young's modulus of the scene [Pa]")
    ap.add_argument("--rate", type=float, default=1.0, help="strain rate of the compression [1/s]")
    ap.add_argument("--seed", type=int, default=81, help="seed of the first pressure's packing (the k-th has seed + k)")
    ap.add_argument("--e", type=float, default=COMMON["e"], help="restitution coefficient of the scene, in (0, 1]")
    ap.add_argument("--mu", type=float, default=COMMON["mu"], help="friction coefficient of the scene, > 0")
    ap.add_argument("--nu", type=float, default=COMMON["nu"], help="Poisson ratio of the scene, in (-1, 0.5)")
    ap.add_argument("--spread", type=int, default=0, help="pair granular runs from the jittered packing")
    ap.add_argument("--jitter", type=float, default=1e-9, help="their displacement bound, over the smaller radius")
    a = ap.parse_args(argv)
    if a.spread < 0 or not (a.jitter > 0 and np.isfinite(a.jitter)):
        ap.error(f"--spread {a.spread} --jitter {a.jitter}: the count must be >= 0 and the jitter finite and positive")
    if not (a.mu > 0 and np.isfinite(a.mu)):
        ap.error(f"--mu {a.mu}: the friction coefficient must be finite and positive")
    if not (-1 < a.nu < 0.5):
        ap.error(f"--nu {a.nu}: Poisson's ratio must lie in (-1, 0.5)")
    if not (0 < a.e <= 1):
        ap.error(f"--e {a.e}: the restitution coefficient must lie in (0, 1]")
    if not (a.E > 0 and np.isfinite(a.E)) or not (a.rate > 0 and np.isfinite(a.rate)):
        ap.error(f"--E {a.E} and --rate {a.rate} must be finite and positive")
    if not a.model.is_file():
        ap.error(f"--model {a.model}: no such file")
    pressures = [float(p) for p in a.pressures.split(",")]
    model = a.model.resolve()
    # a scene of another E, e, mu, nu, rate or seed writes its results to its own folder by default
    tag = (f"_E{a.E:g}" if a.E != COMMON["E"] else "") + (f"_e{a.e:g}" if a.e != COMMON["e"] else "") + (f"_mu{a.mu:g}" if a.mu != COMMON["mu"] else "") + (f"_nu{a.nu:g}" if a.nu != COMMON["nu"] else "") + (f"_rate{a.rate:g}" if a.rate != 1.0 else "") + (f"_seed{a.seed}" if a.seed != 81 else "")
    out = (a.out or ROOT / "build" / "pressures" / (a.model.stem + tag)).resolve()
    out.mkdir(parents=True, exist_ok=True)
    results = {"model": str(model), "n": a.n, "strain": a.strain, "E": a.E, "rate": a.rate, "e": a.e, "mu": a.mu, "nu": a.nu, "cases": []}
    for k, pE in enumerate(pressures):
        d = out / f"pE{pE:g}"
        d.mkdir(exist_ok=True)
        cv = {**COMMON, "E": a.E, "e": a.e, "mu": a.mu, "nu": a.nu, "rmin": 0.4e-3, "rmax": 0.6e-3}
        # the packing is made again when the folder's was made with other parameters
        pack = {**cv, "dim": 3, "n": a.n, "seed": a.seed + k, "pE": pE, "dist": "bimodal", "out": "packing"}
        stamp, want = d / "packing.json", json.dumps(pack, default=str, sort_keys=True)
        if not (d / "packing.data").is_file() or not stamp.is_file() or stamp.read_text() != want:
            run_lmp(DECKS / "pack.in", d, "pack.log", pack)
            stamp.write_text(want)
        run = {**cv, "dim": 3, "packing": "packing.data", "rate": a.rate, "strain": a.strain, "K": 100000, "n0": 0, "wlen": 0, "gnnstats": 1}
        tg = run_lmp(DECKS / "compress.in", d, "granular.log", {**run, "pstyle": "granular", "out": "granular"})["wall"]
        tn = run_lmp(DECKS / "compress.in", d, "gnn.log", {**run, "pstyle": "gnn", "gnnmodel": model, "out": "gnn"})["wall"]
        g, n = series(d / "granular.series"), series(d / "gnn.series")
        dev = stress_deviation(g, n)
        ke = ke_ratio(g, n)
        fb = series(d / "gnn.gnnstats")
        spread = []
        for s in range(1, a.spread + 1):
            name = f"granular_jitter{s}"
            run_lmp(DECKS / "compress.in", d, name + ".log",
                    {**run, "pstyle": "granular", "out": name, "jitter": a.jitter * cv["rmin"], "jseed": 1000 + s})
            j = series(d / (name + ".series"))
            kr = ke_ratio(g, j)
            spread.append({**stress_deviation(g, j), "ke_ratio_max": float(kr.max()), "ke_ratio_min": float(kr.min())})
        run_lmp(ROOT / "lammps-inputs" / "validate" / "relaxed_start.in", d, "relaxed_start.log",
                {"packing": "packing.data", "model": model, "nrelax": 30000, "n": 1000, "every": 50,
                 # the deck's timestep is 0.1 T_R at E = 1e7; T_R scales as 1/sqrt(E)
                 "dt": RELAXED_DT * (COMMON["E"] / a.E) ** 0.5,
                 "law": f"hertz/material {a.E:g} {a.e:g} {a.nu:g} damping coeff_restitution tangential mindlin NULL 1.0 {a.mu:g}"})
        rows = thermo_rows(d / "relaxed_start.log")
        # the first block: steps 0 and nrelax (2 columns); the second starts at nrelax
        learned = [r for r in rows if len(r) > 3]
        ke0 = learned[0][1]
        res = {
            "pE": pE, "seed": a.seed + k, **dev,
            "ke_ratio_max": float(ke.max()), "ke_ratio_end": float(ke[-1]),
            "fallback_fraction_cumulative": float(fb[-1, 4]),
            "wall_granular_s": tg, "wall_gnn_s": tn,
            "relaxed_ke": ke0, "relaxed_start_ke_ratio_max": max(r[1] for r in learned) / ke0,
            "relaxed_start_fallback_end": learned[-1][5],
            "relaxed_start_blend_work": learned[-1][7], "relaxed_start_learned_work": learned[-1][8],
        }
        if spread:
            res["granular_spread"] = {"jitter_over_rmin": a.jitter, "runs": spread}
        results["cases"].append(res)
        print(f"pressures: pE {pE:g}: stress max deviation {dev['max_rel']:.4f} (mean {dev['mean_rel']:.4f}), "
              f"KE gnn/granular max {res['ke_ratio_max']:.3g}, fallback {res['fallback_fraction_cumulative']:.3f}; "
              f"from rest: KE max {res['relaxed_start_ke_ratio_max']:.3g} x relaxed, work in bands "
              f"{res['relaxed_start_blend_work']:.2e} J, learned {res['relaxed_start_learned_work']:.2e} J; "
              f"wall {tg:.1f} / {tn:.1f} s", flush=True)
        if spread:
            devs = ", ".join(f"{r['max_rel']:.4f}" for r in spread)
            means = ", ".join(f"{r['mean_rel']:.4f}" for r in spread)
            kes = ", ".join(f"{r['ke_ratio_min']:.3g}-{r['ke_ratio_max']:.3g}" for r in spread)
            print(f"pressures: pE {pE:g}: pair granular from the packing jittered by {a.jitter:g} rmin, {len(spread)} runs: "
                  f"stress max deviation {devs} (mean {means}), KE ratio {kes}", flush=True)
    (out / "pressures.json").write_text(json.dumps(results, indent=1))
    print(f"pressures: {out / 'pressures.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("gnndata.pressures", main))
