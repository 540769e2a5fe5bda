"""Cross-check against LIGGGHTS 3.8 (Debian's `liggghts`): binary impacts run by LIGGGHTS
(`pair_style gran model hertz tangential history`) and by LAMMPS (pair granular, pair gnn none,
and pair gnn with a model) from the twin decks lammps-inputs/liggghts/impact.{liggghts,lammps}.

    scripts/crosscheck [--model build/models/default.gnn|none] [--out build/crosscheck]
                       [--n 1000] [--strain 0.01] [--impacts-only] [--readme]

Parameter mapping (both codes' sources; the formulas sheet in the repository's notes):
  LIGGGHTS youngsModulus E, poissonsRatio nu  ->  hertz/material E ... nu: both use
      E* = E/(2(1 - nu^2)) and F_ne = 4/3 E* sqrt(R* delta) delta;
  coefficientRestitution e  ->  damping coeff_restitution with the same e: LIGGGHTS
      gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R* delta),
      beta = ln e / sqrt(ln^2 e + pi^2); LAMMPS eta_n = d sqrt(m* F_ne/delta) with
      d = -sqrt(3/2) 2 sqrt(5/6) ln e / sqrt(pi^2 + ln^2 e): the same number;
  tangential history (k_t = S_t = 8 G* sqrt(R* delta), G* = E/(4 (2 - nu)(1 + nu)))  ->
      tangential mindlin NULL (k_t = 8 G* a, the same); LIGGGHTS damps the tangential motion with
      gamma_t = gamma_n sqrt(S_t/S_n) = gamma_n sqrt(2(1 - nu)/(2 - nu)), LAMMPS with
      x_gamma_t eta_n: x_gamma_t = sqrt(2(1 - nu)/(2 - nu));
  coefficientFriction mu  ->  mu. Differences left, none of which a pair granular parameter
      removes: (1) LAMMPS caps the trial force, spring plus damping, at mu |F_n|; LIGGGHTS caps
      the spring alone and damps only a sticking contact (its |F_t| exceeds mu |F_n| by the
      damping then); (2) LAMMPS's relative velocity at the contact takes the spins with the
      full radii as levers, LIGGGHTS's with R - delta/2; (3) LAMMPS turns the old displacement
      into the tangent plane and rescales it before adding v_t dt, LIGGGHTS adds first and drops
      the normal part. Head-on impacts see none of them; oblique ones see (1) and (2) in the
      spin. Pair gnn's `tangential mindlin/liggghts` is LIGGGHTS's law (all three), so the
      script also runs pair gnn none with it (key "gnn none mindlin/liggghts").
Measured per impact: the restitution coefficient (normal relative velocity after over before,
along the line of centres at first contact) and the contact duration (first to last time the
centre distance is below the sum of the radii, the crossings interpolated linearly between
steps); oblique impacts: the spin of sphere 1 after.
Compression (compress.liggghts and its twin compress.lammps): an unseen packing made by LAMMPS
(report.make_packings: uniaxial/pack.in, seed 43) compressed along z in its periodic box by
each code; compared with LIGGGHTS: the axial stress-strain curve (max and mean relative deviation where the stress exceeds
10% of its final value), the coordination number against strain (max absolute deviation), the
distribution of normal contact force over its mean at the end (quantiles), NPMNCF per particle
(each particle's largest normal contact force over the mean, Pearson between the codes at every
snapshot), and the trajectories of 5 tracked particles (read with MDAnalysis; distance to
LIGGGHTS's in mean diameters).
Writes OUT/crosscheck.json, OUT/crosscheck.md and OUT/compression.png (stress-strain,
coordination, force distribution); with --readme the tables into README.md.
"""

from __future__ import annotations

import argparse
import math
import platform
import shutil
import re
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .dumps import read_atoms, read_local
from .procs import run_lmp
from .report import make_packings
from .results import publish
from .validate import stress_deviation
from .cli import Parser, backstop

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "liggghts"
R, RHO, NU = 0.5e-3, 2500.0, 0.3
LIGGGHTS_LAW = "gnn none mindlin/liggghts"  # pair gnn none with LIGGGHTS's tangential law
PACKING_SEED = 43  # the compressed packing: a seed no training run and no report used

HEAD_ON = [dict(v=v, e=e, E=E) for E in (7e10, 1e7) for v in (0.01, 0.1, 1.0)
           for e in (0.3, 0.5, 0.7, 0.9, 0.95)]
RANGE_WARNING = "outside the ranges the model was trained on"  # pair gnn's init warning (src/pair/ranges.rs)
OBLIQUE = [dict(v=1.0, e=0.7, E=7e10, b=0.1, mu=0.5, regime="sticking"),
           dict(v=1.0, e=0.7, E=7e10, b=0.3, mu=0.5, regime="sticking"),
           dict(v=1.0, e=0.7, E=7e10, b=0.6, mu=0.1, regime="sliding"),
           dict(v=1.0, e=0.7, E=7e10, b=0.9, mu=0.1, regime="sliding")]


def hertz_contact_time(v: float, E: float) -> float:
    """Hertz contact duration of two equal spheres at relative speed v [s] (Johnson 1985, 11.24)."""
    estar = E / (2 * (1 - NU * NU))
    mstar = 0.5 * RHO * 4 / 3 * math.pi * R ** 3
    return 2.87 * (mstar ** 2 / (0.5 * R * estar ** 2 * v)) ** 0.2


def run_liggghts(deck: Path, cwd: Path, vars_: dict) -> None:
    """Runs LIGGGHTS (procs.run_lmp with exe liggghts, no echo); an ERROR line in its log fails too."""
    run_lmp(deck, cwd, "log.liggghts", vars_, exe="liggghts", args=("-echo", "none"))
    err = re.findall(r"^ERROR.*$", (cwd / "log.liggghts").read_text(errors="replace"), re.M)
    if err:
        raise RuntimeError(f"liggghts {deck.name} failed: {err[-1]}")


def impact_measures(track: Path, b: float) -> dict:
    """Restitution, contact duration and final spin from a track file (one row per step)."""
    a = np.loadtxt(track, ndmin=2)
    t, x1, y1, x2, y2, vx1, vy1, vx2, vy2, wz1, wz2 = a.T
    d = np.hypot(x2 - x1, y2 - y1) - 2 * R  # gap: < 0 in contact
    inside = np.nonzero(d < 0)[0]
    if len(inside) == 0:
        raise RuntimeError(f"{track}: the spheres never touched")
    i0, i1 = inside[0], inside[-1]
    if i1 + 1 >= len(t):
        raise RuntimeError(f"{track}: the contact had not ended when the run stopped")
    cross = lambda k: t[k] + (t[k + 1] - t[k]) * d[k] / (d[k] - d[k + 1])
    t_on, t_off = cross(i0 - 1), cross(i1)
    n = np.array([math.sqrt(1 - b * b), b])  # line of centres at first contact (from 1 to 2)
    vn_before = (vx2[0] - vx1[0]) * n[0] + (vy2[0] - vy1[0]) * n[1]
    vn_after = (vx2[-1] - vx1[-1]) * n[0] + (vy2[-1] - vy1[-1]) * n[1]
    return {"restitution": -vn_after / vn_before, "contact_time": t_off - t_on, "spin1": wz1[-1], "spin2": wz2[-1]}


def impact(case: dict, codes: list[dict], out: Path, damped: bool = True) -> dict:
    tc = hertz_contact_time(case["v"], case["E"])
    dt = tc / 400
    nsteps = int(20 + 1.6 * tc / dt)
    vars_ = {"E": case["E"], "nu": NU, "e": case["e"], "mu": case.get("mu", 0.5), "rho": RHO, "R": R, "v": case["v"],
             "b": case.get("b", 0.0), "dt": dt, "nsteps": nsteps}
    name = "_".join(f"{k}{case[k]:g}" for k in ("E", "v", "e", "b", "mu") if k in case) + ("" if damped else "_undamped")
    res = {"case": case, "dt": dt, "steps": nsteps, "hertz_contact_time": tc, "codes": {}}
    for c in codes:
        d = run_dir(out / name, c["key"])
        d.mkdir(parents=True, exist_ok=True)
        if c["key"] == "liggghts":
            run_liggghts(DECKS / "impact.liggghts", d, {**vars_, "out": "run", **({} if damped else {"tdamp": "off"})})
        else:
            run_lmp(DECKS / "impact.lammps", d, "log.lammps", {**vars_, "pstyle": c["pstyle"], "gmodel": c["gmodel"], "tmodel": c["tmodel"], "out": "run",
                                                             **({} if damped else {"xgt": 0})},
                    env={"RAYON_NUM_THREADS": "1"}, nocite=True)
        res["codes"][c["key"]] = impact_measures(d / "run.track", case.get("b", 0.0))
        if c.get("gmodel", "none") != "none":  # a learned model: did pair gnn warn that the pair falls back?
            res["codes"][c["key"]]["range_warning"] = RANGE_WARNING in (d / "log.lammps").read_text(errors="replace")
    ref = res["codes"]["liggghts"]
    for k, m in res["codes"].items():
        m["restitution_rel_diff"] = abs(m["restitution"] - ref["restitution"]) / abs(ref["restitution"])
        m["contact_time_rel_diff"] = abs(m["contact_time"] - ref["contact_time"]) / ref["contact_time"]
        m["spin_rel_diff"] = abs(m["spin1"] - ref["spin1"]) / abs(ref["spin1"]) if ref["spin1"] != 0 else abs(m["spin1"])
    gran = res["codes"]["granular"]["restitution"]
    for m in res["codes"].values():
        m["restitution_rel_diff_granular"] = abs(m["restitution"] - gran) / abs(gran)
    return res


def npmncf_of(pairs: np.ndarray, f: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NPMNCF of every particle (in `ids` order) of contacts `pairs` (atom ids, [C, 2]) with normal
    forces `f`: its largest F_n over the mean F_n of all contacts (0 for a particle without
    contact), and the mask of the particles with contacts."""
    idx = {int(i): k for k, i in enumerate(ids)}
    best = np.full(len(ids), -np.inf)
    for (i, j), x in zip(pairs, f):
        for q in (idx[int(i)], idx[int(j)]):
            best[q] = max(best[q], x)
    has = np.isfinite(best)
    return np.where(has, best, 0.0) / f.mean(), has


def npmncf(frames, s: int, ids: np.ndarray) -> np.ndarray:
    """NPMNCF of every particle (in `ids` order) in local frame s (`npmncf_of` of its |F_n|)."""
    rows = frames.rows[frames.offsets[s]:frames.offsets[s + 1]]
    return npmncf_of(rows[:, :2].astype(np.int64), np.linalg.norm(rows[:, -3:], axis=1), ids)[0]


def compression(codes: list[dict], out: Path, n: int, strain: float) -> dict:
    data = make_packings(out, n, [1], seed=PACKING_SEED)[1]
    d0 = out / "compression"
    res = {"n": n, "strain": strain, "codes": {}}
    raw = {}
    for c in codes:
        d = run_dir(d0, c["key"])
        d.mkdir(parents=True, exist_ok=True)
        vars_ = {"packing": data, "strain": strain, "E": 1e7, "nu": NU, "e": 0.5, "mu": 0.5, "rmin": 0.4e-3, "density": RHO, "out": "run"}
        t0 = time.perf_counter()
        if c["key"] == "liggghts":
            run_liggghts(DECKS / "compress.liggghts", d, vars_)
            contacts = read_local(d / "run.contacts.dump", 6)
            contacts.rows = contacts.rows[:, [0, 1, 3, 4, 5]]  # drop LIGGGHTS's periodic flag
        else:
            run_lmp(DECKS / "compress.lammps", d, "log.lammps", {**vars_, "pstyle": c["pstyle"], "gmodel": c["gmodel"], "tmodel": c["tmodel"]},
                    env={"RAYON_NUM_THREADS": "1"}, nocite=True)
            contacts = read_local(d / "run.contacts.dump", 5)
        raw[c["key"]] = {"series": np.loadtxt(d / "run.series", ndmin=2),
                         "atoms": read_atoms(d / "run.atoms.dump", ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"]),
                         "contacts": contacts, "seconds": time.perf_counter() - t0}
    ref = raw["liggghts"]
    ids = ref["atoms"].ids
    diam = 2 * ref["atoms"].columns["radius"][0].mean()
    tracked = ids[np.linspace(0, len(ids) - 1, 5).astype(int)]
    for k, r in raw.items():
        m = {"seconds": r["seconds"]}
        m["stress"] = stress_deviation(ref["series"], r["series"])
        steps = np.intersect1d(ref["series"][:, 0], r["series"][:, 0])
        zr = ref["series"][np.isin(ref["series"][:, 0], steps), 5]
        zt = r["series"][np.isin(r["series"][:, 0], steps), 5]
        m["coordination_max_abs_dev"] = float(np.max(np.abs(zt - zr)))
        m["final_axial_stress"] = float(r["series"][-1, 3])
        m["final_coordination"] = float(r["series"][-1, 5])
        if not np.array_equal(r["atoms"].ids, ids) or not np.array_equal(r["atoms"].steps, ref["atoms"].steps):
            raise RuntimeError(f"crosscheck: {k}'s snapshots do not match LIGGGHTS's (ids or steps)")
        # periodic images: compare positions through the minimum image of the (shared) box
        L = ref["atoms"].box_hi - ref["atoms"].box_lo
        pos = lambda a: np.stack([a.columns[c] for c in ("x", "y", "z")], axis=-1)
        dx = pos(r["atoms"]) - pos(ref["atoms"])
        dx -= L[:, None, :] * np.round(dx / L[:, None, :])
        dist = np.linalg.norm(dx, axis=-1) / diam
        m["position_max_dev_diam"] = float(dist[-1].max())
        m["position_rms_dev_diam"] = float(np.sqrt((dist[-1] ** 2).mean()))
        sel = np.isin(ids, tracked)
        m["tracked"] = {int(i): [float(x) for x in dist[:, q]] for i, q in zip(ids[sel], np.nonzero(sel)[0])}
        nf = len(r["contacts"].steps)
        m["npmncf_pearson"] = [float(np.corrcoef(npmncf(ref["contacts"], s, ids), npmncf(r["contacts"], s, ids))[0, 1]) for s in range(nf)]
        last = r["contacts"].rows[r["contacts"].offsets[-2]:]
        f = np.linalg.norm(last[:, -3:], axis=1)
        m["contacts_end"] = int(len(f))
        m["force_over_mean_quantiles"] = {q: float(np.quantile(f / f.mean(), q)) for q in (0.1, 0.5, 0.9, 0.99)}
        res["codes"][k] = m
    res["tracked_ids"] = [int(i) for i in tracked]
    # the strain of each snapshot, from the series (step -> strain)
    ser = ref["series"]
    res["snapshot_strains"] = [float(np.interp(st, ser[:, 0], ser[:, 2])) for st in ref["atoms"].steps]
    plot_compression(raw, res, out)
    return res


def plot_compression(raw: dict, res: dict, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 4, figsize=(20, 4.2))
    for k, r in raw.items():
        s = r["series"]
        ax[0].plot(s[:, 2], s[:, 3], label=k, lw=1.2 if k == "liggghts" else 0.9, ls="-" if k == "liggghts" else "--")
        ax[1].plot(s[:, 2], s[:, 5], label=k, lw=1.2 if k == "liggghts" else 0.9, ls="-" if k == "liggghts" else "--")
        last = r["contacts"].rows[r["contacts"].offsets[-2]:]
        f = np.linalg.norm(last[:, -3:], axis=1)
        ax[2].hist(f / f.mean(), bins=60, histtype="step", density=True, label=k)
    ax[0].set(xlabel="axial strain", ylabel="axial stress [Pa]", title="stress-strain")
    ax[1].set(xlabel="axial strain", ylabel="coordination number", title="coordination")
    ax[2].set(xlabel="|F_n| / mean", ylabel="density", yscale="log", title="normal contact forces at the end")
    styles = ["-", "--", ":", "-."]
    for n, (k, m) in enumerate((k, m) for k, m in res["codes"].items() if k != "liggghts"):
        for q, (pid, d) in enumerate(m["tracked"].items()):
            ax[3].plot(res["snapshot_strains"], d, ls=styles[n % 4], color=f"C{q}", label=f"{k}, id {pid}" if n == 0 or q == 0 else None)
    ax[3].set(xlabel="axial strain", ylabel="distance to LIGGGHTS [mean diameters]", title="tracked particles")
    for a in ax:
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "compression.png", dpi=110)
    plt.close(fig)


def codes_for(model: Path | None) -> list[dict]:
    """The codes compared: LIGGGHTS, pair granular, pair gnn none with LAMMPS's friction law
    (mindlin) and with LIGGGHTS's (mindlin/liggghts, which pair granular does not have), and pair
    gnn with a learned model (mindlin fallback)."""
    c = [dict(key="liggghts"), dict(key="granular", pstyle="granular", gmodel="none", tmodel="mindlin"),
         dict(key="gnn none", pstyle="gnn", gmodel="none", tmodel="mindlin"),
         dict(key=LIGGGHTS_LAW, pstyle="gnn", gmodel="none", tmodel="mindlin/liggghts")]
    if model is not None:
        c.append(dict(key=f"gnn {model.stem}", pstyle="gnn", gmodel=str(model), tmodel="mindlin"))
    return c


def run_dir(base: Path, key: str) -> Path:
    return base / key.replace(" ", "_").replace("/", "-")


def markdown(res: dict) -> str:
    codes = [k for k in res["codes"] if k != "liggghts"]
    undamped = [k for k in res["oblique_undamped"][0]["codes"] if k != "liggghts"]
    lines = ["Head-on impacts (relative differences to LIGGGHTS: restitution / contact duration):", "",
             "| E [Pa] | v [m/s] | e | LIGGGHTS restitution | LIGGGHTS contact time [s] | " + " | ".join(codes) + " |",
             "|" + "---|" * (5 + len(codes))]
    for r in res["head_on"]:
        c, l = r["case"], r["codes"]["liggghts"]
        fb = lambda m: " (fallback)" if m.get("range_warning") else ""
        cells = [f"{r['codes'][k]['restitution_rel_diff']:.1e} / {r['codes'][k]['contact_time_rel_diff']:.1e}{fb(r['codes'][k])}" for k in codes]
        lines.append(f"| {c['E']:g} | {c['v']:g} | {c['e']:g} | {l['restitution']:.9f} | {l['contact_time']:.6e} | " + " | ".join(cells) + " |")
    learned = [k for k in codes if res["codes"][k].get("gmodel", "none") != "none"]
    es = lambda rs: ", ".join(f"{e:g}" for e in sorted({r["case"]["e"] for r in rs})) or "none"
    for k in learned:
        acted = [r for r in res["head_on"] if not r["codes"][k].get("range_warning")]
        warned = [r for r in res["head_on"] if r["codes"][k].get("range_warning")]
        worst = max(acted, key=lambda r: r["codes"][k]["restitution_rel_diff_granular"], default=None)
        lines += ["", f"{k}: no range warning in {len(acted)} head-on impacts (e = "
                  f"{es(acted)}), worst restitution against pair "
                  "granular's " + (f"{worst['codes'][k]['restitution_rel_diff_granular']:.1e} (E {worst['case']['E']:g}, v "
                                   f"{worst['case']['v']:g}, e {worst['case']['e']:g}; a difference of 0 is a contact that fell back "
                                   "through the envelope or the accuracy floor)" if worst else "-") +
                  f"; {len(warned)} impacts warned at init and fell back (e = "
                  f"{es(warned)}), worst restitution against pair granular's "
                  f"{max((r['codes'][k]['restitution_rel_diff_granular'] for r in warned), default=0.0):.1e}."]
    lines += ["", "Oblique impacts (E 70 GPa, 1 m/s, e 0.7; spin of sphere 1 after, and its relative difference to LIGGGHTS):", "",
              "| impact parameter | mu | regime | LIGGGHTS spin [rad/s] | " + " | ".join(codes) + " |", "|" + "---|" * (4 + len(codes))]
    for r in res["oblique"]:
        c, l = r["case"], r["codes"]["liggghts"]
        cells = [f"{r['codes'][k]['spin1']:.6g} ({r['codes'][k]['spin_rel_diff']:.1e})" for k in codes]
        lines.append(f"| {c['b']:g} | {c['mu']:g} | {c['regime']} | {l['spin1']:.6g} | " + " | ".join(cells) + " |")
    lines += ["", "The same oblique impacts without tangential damping (LIGGGHTS `tangential_damping off`, LAMMPS x_gamma_t 0):", "",
              "| impact parameter | mu | regime | LIGGGHTS spin [rad/s] | " + " | ".join(undamped) + " |", "|" + "---|" * (4 + len(undamped))]
    for r in res["oblique_undamped"]:
        c, l = r["case"], r["codes"]["liggghts"]
        cells = [f"{r['codes'][k]['spin1']:.6g} ({r['codes'][k]['spin_rel_diff']:.1e})" for k in undamped]
        lines.append(f"| {c['b']:g} | {c['mu']:g} | {c['regime']} | {l['spin1']:.6g} | " + " | ".join(cells) + " |")
    if "compression" in res:
        c = res["compression"]
        lines += ["", f"Compression of {c['n']} spheres to strain {c['strain']:g} (LIGGGHTS the reference; NPMNCF Pearson at the "
                  "snapshots; positions at the end in mean diameters):", "",
                  "| code | run time [s] | stress dev. max / mean | final axial stress [Pa] | coordination max dev. | final coordination | "
                  "NPMNCF Pearson (min) | F_n/mean q50 / q90 / q99 | position dev. max / RMS [diam] |", "|---|---|---|---|---|---|---|---|---|"]
        for k, m in c["codes"].items():
            q = m["force_over_mean_quantiles"]
            lines.append(f"| {k} | {m['seconds']:.1f} | {m['stress']['max_rel']:.2%} / {m['stress']['mean_rel']:.2%} | "
                         f"{m['final_axial_stress']:.6g} | {m['coordination_max_abs_dev']:.3f} | {m['final_coordination']:.3f} | "
                         f"{min(m['npmncf_pearson']):.5f} | {q[0.5]:.3f} / {q[0.9]:.3f} / {q[0.99]:.3f} | "
                         f"{m['position_max_dev_diam']:.2e} / {m['position_rms_dev_diam']:.2e} |")
    if "compression" in res:
        c = res["compression"]
        worst = ", ".join(f"{k} {max(max(d) for d in m['tracked'].values()):.2e}" for k, m in c["codes"].items() if k != "liggghts")
        lines += ["", f"Tracked particles (ids {', '.join(map(str, c['tracked_ids']))}), largest distance to their LIGGGHTS "
                  f"positions over the snapshots, in mean diameters: {worst}. Plots: compression.png."]
    s = res["summary"]
    lines += ["", f"Worst head-on difference (pair granular vs LIGGGHTS): restitution {s['head_on_restitution_max']:.1e}, "
              f"contact duration {s['head_on_contact_time_max']:.1e}; worst oblique spin difference {s['oblique_spin_max']:.1e} "
              f"({s['oblique_undamped_spin_max']:.1e} without tangential damping); with LIGGGHTS's friction law "
              f"(pair gnn none, `tangential mindlin/liggghts`) {s['oblique_spin_max_liggghts_law']:.1e} "
              f"({s['oblique_undamped_spin_max_liggghts_law']:.1e} undamped). "
              f"{res['date']}, {res['seconds']:.0f} s."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=ROOT / "build" / "models" / "default.gnn",
                    help="learned model for pair gnn (none: pair granular and pair gnn none only)")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "crosscheck")
    ap.add_argument("--n", type=int, default=1000, help="spheres in the compressed packing")
    ap.add_argument("--strain", type=float, default=0.01, help="axial strain of the compression")
    ap.add_argument("--impacts-only", action="store_true")
    ap.add_argument("--readme", action="store_true", help="write the tables into README.md")
    a = ap.parse_args(argv)
    if shutil.which("liggghts") is None:
        ap.error("liggghts not found: run scripts/setup.sh (Debian package liggghts)")
    t0 = time.perf_counter()
    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    if str(a.model) != "none" and not a.model.exists():
        ap.error(f"no model {a.model} (train one, or pass --model none)")
    model = None if str(a.model) == "none" else a.model.resolve()
    codes = codes_for(model)
    res = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%d"), "machine": platform.node(),
           "model": str(model) if model else None, "codes": {c["key"]: c for c in codes},
           "head_on": [impact(c, codes, out / "impacts") for c in HEAD_ON],
           "oblique": [impact(c, codes, out / "impacts") for c in OBLIQUE],
           # the same without tangential damping in either code: what is left of the difference
           "oblique_undamped": [impact(c, [k for k in codes if k.get("gmodel", "none") == "none"], out / "impacts", damped=False)
                                 for c in OBLIQUE]}
    if not a.impacts_only:
        res["compression"] = compression(codes, out, a.n, a.strain)
    g = lambda rs, f: max(r["codes"]["granular"][f] for r in rs)
    res["summary"] = {"head_on_restitution_max": g(res["head_on"], "restitution_rel_diff"),
                      "head_on_contact_time_max": g(res["head_on"], "contact_time_rel_diff"),
                      "oblique_spin_max": g(res["oblique"], "spin_rel_diff"),
                      "oblique_undamped_spin_max": g(res["oblique_undamped"], "spin_rel_diff"),
                      "oblique_spin_max_liggghts_law": max(r["codes"][LIGGGHTS_LAW]["spin_rel_diff"] for r in res["oblique"]),
                      "oblique_undamped_spin_max_liggghts_law":
                          max(r["codes"][LIGGGHTS_LAW]["spin_rel_diff"] for r in res["oblique_undamped"])}
    res["seconds"] = time.perf_counter() - t0
    publish(out, "crosscheck", res, markdown(res), "crosscheck" if a.readme else None)
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/crosscheck", main))
