"""Contact forces from kinematics alone (issue 23): the kinematic models (trained with
[select.kinematic], `crate::snapshot`) on held-out compression runs at every recorded strain level,
and on one packing compressed by LIGGGHTS 3.8.

For every model (default build/models/kinematic/*.gnn):
  - `gnn-train eval` on the test split of the data set, at the model's position noise: NPMNCF Pearson
    and R^2, contact-force relative error and force-chain overlap per snapshot (and the same after
    balancing the predicted forces by static equilibrium);
  - `gnn-train predict` on every frame of a LIGGGHTS compression of an unseen packing (the previous
    frame as the previous snapshot, the mean stress from LIGGGHTS's series), its positions perturbed
    with the model's noise, scored against LIGGGHTS's own normal contact forces.
Writes OUT/kinematic.json, OUT/kinematic.md (tables), OUT/kinematic.png (figures against strain).

  scripts/kinematic_report [--models M ...] [--data DIR] [--out DIR] [--n 1500] [--strain 0.02]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from .crosscheck import DECKS as LIGGGHTS_DECKS, PACKING_SEED, npmncf_of, run_liggghts
from .dumps import read_local
from .report import make_packings
from .results import fmt, publish
from .cli import Parser, backstop

ROOT = Path(__file__).resolve().parents[2]
GNN_TRAIN = ROOT / "target" / "release" / "gnn-train"
NSNAP = 8


def gnn_train(args: list[str]) -> str:
    r = subprocess.run([str(GNN_TRAIN), *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"gnn-train {' '.join(args[:1])} failed: {r.stderr.strip()[-2000:]}")
    return r.stdout


def describe(model: Path) -> dict:
    return json.loads(gnn_train(["describe", "--model", str(model)]))


def read_csv_rows(path: Path) -> list[dict]:
    lines = [l for l in path.read_text().splitlines() if l and not l.startswith("#")]
    head = lines[0].split(",")
    return [dict(zip(head, l.split(","))) for l in lines[1:]]


def agreement(ids, rec_pairs, rec_f, pred_pairs, pred_f) -> dict:
    t, has = npmncf_of(rec_pairs, rec_f, ids)
    p, _ = npmncf_of(pred_pairs, pred_f, ids)
    t, p = t[has], p[has]
    chains = t > 1
    return {"pearson": float(np.corrcoef(t, p)[0, 1]), "r2": float(1 - ((t - p) ** 2).sum() / ((t - t.mean()) ** 2).sum()),
            "chain_overlap": float((p[chains] > 1).mean()), "contacts_recorded": int(len(rec_f)), "contacts_predicted": int(len(pred_f))}


def perturbed_dump(src: Path, dst: Path, sigma: float, seed: int) -> None:
    """A copy of a per-atom text dump whose x y z get N(0, (sigma radius)^2)."""
    rng = np.random.default_rng(seed)
    out, cols, n = [], None, 0
    lines = src.read_text().splitlines()
    k = 0
    while k < len(lines):
        l = lines[k]
        out.append(l)
        if l.startswith("ITEM: NUMBER OF ATOMS"):
            n = int(lines[k + 1])
        if l.startswith("ITEM: ATOMS"):
            cols = l.split()[2:]
            ix, iy, iz, ir = (cols.index(c) for c in ("x", "y", "z", "radius"))
            for r in lines[k + 1:k + 1 + n]:
                w = r.split()
                rad = float(w[ir])
                for c in (ix, iy, iz):
                    w[c] = repr(float(w[c]) + sigma * rad * rng.standard_normal())
                out.append(" ".join(w))
            k += n
        k += 1
    dst.write_text("\n".join(out) + "\n")


def liggghts_packing(out: Path, n: int, strain: float) -> dict:
    """A LIGGGHTS compression of an unseen packing (made once): dumps, series, contact forces."""
    d = out / "liggghts"
    d.mkdir(parents=True, exist_ok=True)
    if not (d / "run.contacts.dump").exists():
        data = make_packings(out, n, [1], seed=PACKING_SEED)[1]
        vars_ = {"packing": data, "strain": strain, "E": 1e7, "nu": 0.3, "e": 0.5, "mu": 0.5, "rmin": 0.4e-3, "density": 2500, "nsnap": NSNAP, "out": "run"}
        run_liggghts(LIGGGHTS_DECKS / "compress.liggghts", d, vars_)
    contacts = read_local(d / "run.contacts.dump", 6)
    series = np.loadtxt(d / "run.series", ndmin=2)
    return {"dir": d, "contacts": contacts, "series": series}


def score_liggghts(model: Path, noise: float, lig: dict, work: Path) -> list[dict]:
    d, c, ser = lig["dir"], lig["contacts"], lig["series"]
    work.mkdir(parents=True, exist_ok=True)
    atoms = d / "run.atoms.dump"
    if noise > 0:
        noisy = work / "atoms.noisy.dump"
        perturbed_dump(atoms, noisy, noise, seed=23)
        atoms = noisy
    rows = []
    steps = list(c.steps)
    for k in range(1, len(steps)):
        st = int(steps[k])
        rec = c.rows[c.offsets[k]:c.offsets[k + 1]]
        rec_pairs, rec_f = rec[:, :2].astype(np.int64), np.linalg.norm(rec[:, 3:6], axis=1)
        # mean stress from the series: s_axial and s_lateral (LIGGGHTS pressure, compression > 0)
        srow = ser[np.argmin(np.abs(ser[:, 0] - st))]
        p = (srow[3] + 2 * srow[4]) / 3
        o = work / f"step{st}"
        gnn_train(["predict", "--model", str(model), "--atoms", str(atoms), "--step", str(st), "--previous-step", str(int(steps[k - 1])),
                   "--pressure", repr(float(p)), "--out", str(o)])
        pr = read_csv_rows(o / "contacts.csv")
        pred_pairs = np.array([[int(r["id1"]), int(r["id2"])] for r in pr])
        pred_f = np.array([float(r["fn"]) for r in pr])
        ids = np.unique(np.concatenate([rec_pairs.ravel(), pred_pairs.ravel()]))
        a = agreement(ids, rec_pairs, rec_f, pred_pairs, pred_f)
        a["strain"] = float(np.interp(st, ser[:, 0], ser[:, 2]))
        a["step"] = st
        rows.append(a)
    return rows


def tiled_dump(src: Path, dst: Path, tiles: tuple[int, int, int]) -> int:
    """The last two frames of a per-atom dump, tiled tiles[0] x tiles[1] x tiles[2] times in its
    periodic box (ids renumbered): a large snapshot pair for timing `predict`."""
    text = src.read_text().split("ITEM: TIMESTEP\n")[1:]
    out = []
    n_total = 0
    for fr in text[-2:]:
        lines = fr.splitlines()
        step, n = lines[0], int(lines[2])
        lo_hi = [tuple(map(float, lines[4 + d].split()[:2])) for d in range(3)]
        L = [hi - lo for lo, hi in lo_hi]
        cols = lines[7].split()[2:]
        ix, iy, iz, iid = (cols.index(c) for c in ("x", "y", "z", "id"))
        rows = [l.split() for l in lines[8:8 + n]]
        body = []
        k = 0
        for a in range(tiles[0]):
            for b in range(tiles[1]):
                for c in range(tiles[2]):
                    for w in rows:
                        w2 = list(w)
                        k += 1
                        w2[iid] = str(k)
                        w2[ix] = repr(float(w[ix]) + a * L[0])
                        w2[iy] = repr(float(w[iy]) + b * L[1])
                        w2[iz] = repr(float(w[iz]) + c * L[2])
                        body.append(" ".join(w2))
        n_total = k
        bounds = "\n".join(f"{lo!r} {lo + t * (hi - lo)!r}" for (lo, hi), t in zip(lo_hi, tiles))
        out.append(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{k}\nITEM: BOX BOUNDS pp pp pp\n{bounds}\n{lines[7]}\n" + "\n".join(body) + "\n")
    dst.write_text("".join(out))
    return n_total


def timing(model: Path, lig: dict, work: Path) -> dict:
    """Wall time of `predict` on a snapshot of >= 10^5 particles (the LIGGGHTS packing tiled)."""
    import time
    work.mkdir(parents=True, exist_ok=True)
    big = work / "tiled.dump"
    n = tiled_dump(lig["dir"] / "run.atoms.dump", big, (4, 4, 5))
    t0 = time.perf_counter()
    r = subprocess.run([str(GNN_TRAIN), "predict", "--model", str(model), "--atoms", str(big), "--out", str(work / "out")], capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"predict on the tiled snapshot failed: {r.stderr[-2000:]}")
    return {"model": model.stem, "particles": n, "seconds": seconds, "progress": [l for l in r.stderr.splitlines() if l.startswith("predict:")]}


def markdown(res: dict) -> str:
    md = ["| model | noise | gap feature | held-out snapshots | NPMNCF Pearson min / mean | R^2 min | force rel. error mean | chain overlap min | balanced Pearson min / mean | LIGGGHTS Pearson min / mean | LIGGGHTS chain overlap min |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in res["models"].items():
        m, lg = r["metrics"], r.get("liggghts", [])
        lp = [x["pearson"] for x in lg]
        lc = [x["chain_overlap"] for x in lg]
        md.append(f"| {name} | {r['noise']:g} | {'yes' if r['gap_feature'] else 'no'} | {int(m['snapshots'])} | {fmt(m['npmncf_pearson_min'])} / {fmt(m['npmncf_pearson_mean'])} | "
                  f"{fmt(m['npmncf_r2_min'])} | {fmt(m['force_rel_error_mean'])} | {fmt(m['chain_overlap_min'])} | {fmt(m['balanced_npmncf_pearson_min'])} / {fmt(m['balanced_npmncf_pearson_mean'])} | "
                  f"{fmt(min(lp) if lp else None)} / {fmt(np.mean(lp) if lp else None)} | {fmt(min(lc) if lc else None)} |")
    t = res.get("timing")
    if t:
        md.append(f"\n`gnn-train predict` ({t['model']}) on a snapshot of {t['particles']} particles (the LIGGGHTS packing tiled): {t['seconds']:.1f} s wall, including reading both dumps and writing the outputs.")
    return "\n".join(md) + "\n"


def plot(res: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for k, (name, r) in enumerate(res["models"].items()):
        col = f"C{k}"
        rows = r["snapshots"]
        for run in sorted({x["run"] for x in rows}):
            sel = [x for x in rows if x["run"] == run]
            s = [100 * float(x["axial_strain"]) for x in sel]
            lab = name if run == rows[0]["run"] else None
            ax[0].plot(s, [float(x["npmncf_pearson"]) for x in sel], "-", color=col, label=lab)
            ax[1].plot(s, [float(x["chain_overlap"]) for x in sel], "-", color=col)
            ax[2].plot(s, [float(x["force_rel_error"]) for x in sel], "-", color=col)
        lg = r.get("liggghts", [])
        if lg:
            s = [100 * x["strain"] for x in lg]
            ax[0].plot(s, [x["pearson"] for x in lg], "s", color=col, mfc="none", label=f"{name}, LIGGGHTS packing" if k == 0 else None)
            ax[1].plot(s, [x["chain_overlap"] for x in lg], "s", color=col, mfc="none")
    ax[0].axhline(0.95, color="k", ls=":", lw=0.8)
    ax[0].axhline(0.90, color="k", ls="--", lw=0.8)
    ax[1].axhline(0.85, color="k", ls="--", lw=0.8)
    for a, t in zip(ax, ["NPMNCF Pearson", "force-chain overlap", "contact-force relative error"]):
        a.set_xlabel("axial strain [%]")
        a.set_title(t)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", type=Path, nargs="+", help="kinematic models (default build/models/kinematic/*.gnn)")
    ap.add_argument("--data", type=Path, default=ROOT / "build" / "datasets" / "default", help="data set with the models' test runs")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "kinematic")
    ap.add_argument("--n", type=int, default=1500, help="spheres of the LIGGGHTS packing")
    ap.add_argument("--strain", type=float, default=0.02, help="axial strain of the LIGGGHTS compression")
    ap.add_argument("--no-liggghts", action="store_true", help="leave out the LIGGGHTS packing")
    a = ap.parse_args(argv)
    models = a.models or sorted((ROOT / "build" / "models" / "kinematic").glob("*.gnn"))
    if not models:
        print("kinematic_report: no kinematic models (train them: README, 'Contact forces from kinematics')", file=sys.stderr)
        return 2
    for m in models:
        if not m.is_file():
            print(f"kinematic_report: --models {m}: no such file", file=sys.stderr)
            return 2
    if not (a.data / "manifest.json").is_file():
        print(f"kinematic_report: --data {a.data}: not a data set (no manifest.json)", file=sys.stderr)
        return 2
    a.out = a.out.resolve()
    a.out.mkdir(parents=True, exist_ok=True)
    lig = None if a.no_liggghts else liggghts_packing(a.out, a.n, a.strain)
    res = {"data": str(a.data), "models": {}}
    for m in models:
        d = describe(m)
        name = m.stem
        o = a.out / name
        gnn_train(["eval", "--model", str(m), "--data", str(a.data), "--out", str(o)])
        metrics = json.loads((o / "metrics.json").read_text())
        noise = float(metrics["noise"])
        r = {"model": str(m), "noise": noise, "gap_feature": "gap_over_r" in d["edge_features"], "metrics": metrics, "snapshots": read_csv_rows(o / "kinematic.csv")}
        if lig is not None:
            r["liggghts"] = score_liggghts(m, noise, lig, o / "liggghts")
        res["models"][name] = r
        print(f"kinematic_report: {name}: Pearson min {metrics['npmncf_pearson_min']:.3f}", file=sys.stderr)
    if lig is not None:
        res["timing"] = timing(models[0], lig, a.out / "timing")
    plot(res, a.out / "kinematic.png")
    publish(a.out, "kinematic", res, markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/kinematic_report", main))
