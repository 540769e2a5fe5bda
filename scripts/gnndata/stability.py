"""The stability suite: small LAMMPS decks (lammps-inputs/stability/) of stiff, soft, fast,
overlapping, polydisperse, degenerate, periodic and long scenes, each run with pair granular,
pair gnn none and pair gnn with a learned model, and judged on what a contact model must never
do: produce a non-finite value, lose atoms, change the total momentum where no external force
acts, or create energy (every contact is dissipative).

    scripts/stability [--model build/models/default.gnn] [--model-args "KEYWORDS"] [--out build/stability] [--jobs 2]
                      [--cases NAME ...] [--implicit F] [--readme]

Per run (deck `measure.in` prints the thermo every few steps):
  - finite: every thermo value (energies, momentum, largest force, a probe summing all positions,
    velocities, forces and angular velocities) and every RESULT line is finite;
  - atoms: none lost (`thermo_modify lost warn`);
  - momentum: max_t |P(t) - P(0)| / sqrt(2 M E_ref) <= 1e-9 where no external force acts;
  - energy: max_t E(t) <= E_0 (1 + 1e-6), E = kinetic + rotational + m g z, E_0 its start plus the
    initial elastic energy where the deck starts with overlaps (RESULT initial_elastic_energy);
    the elastic energy of contacts is not counted in E(t), so E(t) can only fall short of E_0;
  - long run: the kinetic energy decays (its end below 1e-3 of its maximum, its mean over the last
    quarter below that over the third);
  - a contact crossing a periodic boundary ends in the same relative state as the same contact
    away from it (relative 1e-9: the history follows the atoms);
  - timestep warning: whether pair gnn warned that the timestep is above its stable limit;
  - the largest per-atom force, E_end / E_0, the fallback fraction of a learned model, and each
    learned run's kinetic energy at the end over pair granular's (explicit and implicit styles).
The outcome class is the first failed property (`error`, `non-finite`, `lost atoms`,
`momentum drift`, `energy created`, `kinetic energy grows`, `history lost`) or `stable`; every
style must have the outcome class of pair granular, and pair gnn none must print the same
thermo as pair granular, digit for digit.

With --implicit F every case also runs with the implicit step (`implicit yes`), with the analytic
law (gnn none) and with the model, at F times the case's timestep (the decks' dtfac): these
styles have no explicit limit, so they are judged on the same properties but not against pair
granular's class (which they run far above), and must print no timestep warning.

Runs are cached: a run whose deck files, variables, model file and plugin are unchanged is not
repeated (its run.json is written atomically when it ends). Writes OUT/stability.json and
OUT/stability.md; with --readme also the table into README.md between the stability markers.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import platform
import re
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from pathlib import Path

from .procs import run_lmp
from .results import fmt, publish
from .cli import Parser, backstop

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "stability"
PLUGIN = ROOT / "build" / "plugin"

MOMENTUM_TOL = 1e-9
ENERGY_TOL = 1e-6
HISTORY_TOL = 1e-9

# name, deck, variables, description, flags: free (no external force: momentum conserved),
# dt_warn (the timestep is above the stable limit: pair gnn must warn), long (kinetic energy
# must decay), periodic (compare with the reference contact away from the boundary)
CASES = [
    *[dict(name=f"stiff_dt{f}", deck="impact.in", vars={"E": 7e10, "v": 1.0, "dtfac": f}, free=True, dt_warn=f > 1,
           what=f"glass-like beads (E 70 GPa, r 0.5 mm), head-on at 1 m/s, dt = {f} T_R")
      for f in (0.2, 0.5, 0.9, 2, 4)],
    dict(name="stiff_oblique", deck="impact.in", vars={"E": 7e10, "v": 1.0, "b": 0.3, "dtfac": 0.2}, free=True,
         what="glass-like beads, oblique (impact parameter 0.3 d) at 1 m/s, dt = 0.2 T_R"),
    dict(name="soft_impact", deck="impact.in", vars={"E": 1e6, "v": 3.0, "dtfac": 0.2}, free=True,
         what="soft (E 1 MPa) head-on at 3 m/s: peak overlap about 40% of r"),
    dict(name="soft_gas", deck="gas.in", vars={"E": 1e6, "v": 2.0, "s": 1.1}, free=True,
         what="soft (E 1 MPa) periodic gas of 125 spheres, 2 m/s: large overlaps"),
    *[dict(name=f"impact{v}_packing", deck="projectile.in", vars={"target": "packing", "v": v}, free=True,
           what=f"glass-like sphere at {v} m/s on a free 5x5x3 block of touching spheres")
      for v in (10, 50)],
    *[dict(name=f"impact{v}_wall", deck="projectile.in", vars={"target": "wall", "v": v},
           what=f"column of 3 glass-like spheres at {v} m/s on a granular wall")
      for v in (10, 50)],
    dict(name="overlap30", deck="overlap.in", vars={"frac": 0.3}, free=True,
         what="two spheres (r, r/2) released from an overlap of 30% of the smaller radius"),
    dict(name="size_ratio10", deck="size_ratio.in", vars={}, free=True,
         what="sphere of radius 10 r at 1 m/s into a free 8x8x3 block of spheres of radius r"),
    dict(name="single", deck="gas.in", vars={"n": 1, "v": 1.0}, free=True,
         what="a single particle in a periodic box (no contact ever)"),
    dict(name="cluster_fixed", deck="gas.in", vars={"s": 1.0, "boxfac": 4, "bound": "f", "v": 0.01}, free=True,
         what="one cluster of 125 touching spheres in a corner of a fixed box, the rest empty"),
    dict(name="gas_2d", deck="gas.in", vars={"dim": 2, "n": 10, "v": 0.5}, free=True,
         what="2D periodic gas of 100 disks, 0.5 m/s"),
    dict(name="gas_3d", deck="gas.in", vars={"n": 5, "v": 0.5}, free=True,
         what="3D periodic gas of 125 spheres, 0.5 m/s"),
    dict(name="periodic_contact", deck="periodic_contact.in", vars={}, free=True, periodic=True,
         what="a loaded frictional contact crossing a periodic boundary at 10 m/s"),
    dict(name="pile_long", deck="pile.in", vars={"steps": 100000}, long=True,
         what="200 spheres settling under gravity on a granular floor, 1e5 steps"),
]
REFERENCE = {"L": 0.1, "x0": 0.01}  # periodic_contact away from the boundary


def file_sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.exists() else "missing"


def model_dim(model: Path) -> int:
    """The dimension a model file was trained in (its safetensors metadata)."""
    with open(model, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        meta = json.loads(f.read(n))["__metadata__"]
    return int(json.loads(meta["meta"])["dim"])


def styles(model: Path | None, model_args: str = "", implicit: float | None = None) -> list[dict]:
    """The styles of every case; with `implicit` F also gnn none and the model with implicit yes
    at F times the case's timestep (key "... implicit xF", `dtscale` F)."""
    s = [dict(key="granular", pstyle="granular", gmodel="none", learned=0),
         dict(key="gnn none", pstyle="gnn", gmodel="none", learned=0)]
    if model is not None:
        s.append(dict(key=f"gnn {model.stem}", pstyle="gnn", gmodel=f"{model} {model_args}".strip(), learned=1, dim=model_dim(model)))
    if implicit is not None:
        for base in list(s[1:]):
            s.append({**base, "key": f"{base['key']} implicit x{implicit:g}", "gmodel": f"{base['gmodel']} implicit yes",
                      "dtscale": implicit})
    return s


def deck_dtfac(deck: str) -> float:
    """The default timestep (in Rayleigh times) of a stability deck: its `variable dtfac index`."""
    m = re.search(r"^variable\s+dtfac\s+index\s+(\S+)", (DECKS / deck).read_text(), re.M)
    if not m:
        raise ValueError(f"{deck}: no 'variable dtfac index' line")
    return float(m.group(1))


def parse_log(text: str) -> dict:
    """Thermo rows (of the last run), RESULT values and pair gnn warnings of a log."""
    rows, cols, block = [], [], False
    for line in text.splitlines():
        if re.match(r"^\s*Step\s+Atoms", line):
            cols, rows, block = line.split(), [], True
            continue
        if block:
            if line.startswith("Loop time"):
                block = False
                continue
            parts = line.split()
            if len(parts) == len(cols):
                try:
                    rows.append([float(x) for x in parts])
                except ValueError:
                    pass
    results = {}
    for k, v in re.findall(r"^RESULT (\S+) (\S+)$", text, re.M):
        try:
            results[k] = float(v)
        except ValueError:
            results[k] = float("nan")
    return {"cols": cols, "rows": rows, "results": results,
            "dt_warnings": len(re.findall(r"^WARNING: Pair gnn: timestep", text, re.M)),
            "warnings": re.findall(r"^WARNING: .*$", text, re.M)}


def judge(case: dict, log: dict, ref: dict | None) -> dict:
    """The properties of one run and its outcome class."""
    cols, rows = log["cols"], log["rows"]
    if not rows:
        return {"outcome": "error", "detail": "no thermo output"}
    c = {name: k for k, name in enumerate(cols)}
    col = lambda name: [r[c[name]] for r in rows]
    finite = all(math.isfinite(x) for r in rows for x in r) and all(math.isfinite(v) for v in log["results"].values())
    atoms = col("Atoms")
    e = col("v_etot")
    ke = col("c_sums[1]")
    e0 = e[0] + log["results"].get("initial_elastic_energy", 0.0)
    px, py, pz = col("c_sums[2]"), col("c_sums[3]"), col("c_sums[4]")
    mtot = rows[0][c["v_mtot"]]
    pscale = math.sqrt(2.0 * mtot * max(e0, max(ke), 1e-300))
    drift = max(math.dist((a, b, d), (px[0], py[0], pz[0])) for a, b, d in zip(px, py, pz)) / pscale
    gain = (max(e) - e0) / e0 if e0 > 0 else 0.0
    out = {
        "finite": finite,
        "atoms_start": int(atoms[0]),
        "atoms_end": int(atoms[-1]),
        "momentum_drift": drift if case.get("free") else None,
        "energy_gain": gain,
        "energy_balance": e[-1] / e0 if e0 > 0 else None,
        "max_force": max(col("c_fmax")),
        "ke_end": ke[-1],
        "fallback": rows[-1][c["v_fb"]],
        "dt_warnings": log["dt_warnings"],
        "results": log["results"],
        "steps": int(rows[-1][c["Step"]]),
    }
    if case.get("long"):
        n = len(ke)
        q3, q4 = ke[n // 2: 3 * n // 4], ke[3 * n // 4:]
        out["ke_end_over_max"] = ke[-1] / max(ke)
        out["ke_last_quarter_over_third"] = (sum(q4) / len(q4)) / (sum(q3) / len(q3))
        out["ke_decays"] = out["ke_end_over_max"] < 1e-3 and out["ke_last_quarter_over_third"] <= 1.0
    if case.get("periodic") and ref is not None:
        keys = ["dvx", "dvy", "dvz", "spin1", "spin2"]
        scale = max(abs(ref["results"].get(k, 0.0)) for k in keys) or 1.0
        out["history_deviation"] = max(abs(log["results"].get(k, math.nan) - ref["results"].get(k, math.nan)) for k in keys) / scale
    if not finite:
        outcome = "non-finite"
    elif out["atoms_end"] < out["atoms_start"]:
        outcome = "lost atoms"
    elif case.get("free") and not drift <= MOMENTUM_TOL:
        outcome = "momentum drift"
    elif not gain <= ENERGY_TOL:
        outcome = "energy created"
    elif case.get("long") and not out["ke_decays"]:
        outcome = "kinetic energy grows"
    elif case.get("periodic") and not out.get("history_deviation", math.inf) <= HISTORY_TOL:
        outcome = "history lost"
    else:
        outcome = "stable"
    out["outcome"] = outcome
    return out


def _thermo_sha256(text: str) -> str | None:
    """The sha256 of a log's thermo lines (step and one more number at least), None if it has
    none."""
    lines = [l for l in text.splitlines() if re.match(r"^\s+\d+\s+\d+\s", l)]
    return hashlib.sha256("\n".join(lines).encode()).hexdigest() if lines else None


def run_one(case: dict, style: dict, out: Path, extra: dict | None = None, tag: str = "") -> dict:
    """Runs (or reuses) one deck with one style; returns the parsed log and the run's record."""
    d = out / case["name"] / (style["key"].replace(" ", "_") + tag)
    d.mkdir(parents=True, exist_ok=True)
    vars_ = {"decks": DECKS, **case["vars"], **(extra or {}), "pstyle": style["pstyle"], "gmodel": style["gmodel"], "learned": style["learned"]}
    key = hashlib.sha256(json.dumps({
        "vars": {k: str(v) for k, v in sorted(vars_.items())},
        "decks": {p.name: file_sha(p) for p in sorted(DECKS.glob("*.in"))},
        "model": file_sha(Path(style["gmodel"].split()[0])) if style["learned"] else None,
        "plugin": [file_sha(PLUGIN / "gnnplugin.so"), file_sha(PLUGIN / "liblammps_gnn.so")],
    }, sort_keys=True).encode()).hexdigest()
    rec_path = d / "run.json"
    if rec_path.exists():
        rec = json.loads(rec_path.read_text())
        if rec.get("key") == key:
            return rec
    t0 = time.perf_counter()
    error = None
    try:
        run_lmp(DECKS / case["deck"], d, "log.lammps", vars_, env={"RAYON_NUM_THREADS": "1"}, nocite=True)
    except RuntimeError as e:
        error = str(e)
    text = (d / "log.lammps").read_text(errors="replace") if (d / "log.lammps").exists() else ""
    rec = {"key": key, "vars": {k: str(v) for k, v in vars_.items()}, "error": error, "seconds": time.perf_counter() - t0,
           "log": parse_log(text),
           "thermo_sha256": _thermo_sha256(text)}
    tmp = rec_path.with_suffix(".json.partial")
    tmp.write_text(json.dumps(rec))
    tmp.replace(rec_path)
    return rec


def run_case(case: dict, sty: list[dict], out: Path) -> dict:
    res = {"what": case["what"], "deck": case["deck"], "vars": case["vars"],
           "flags": {k: bool(case.get(k)) for k in ("free", "long", "periodic", "dt_warn")}, "styles": {}}
    for s in sty:
        if s.get("dim") and int(case["vars"].get("dim", 3)) != s["dim"]:
            # pair gnn refuses a model of another dimension (tested in tests/lammps_learned.rs)
            res["styles"][s["key"]] = {"outcome": "n/a", "detail": f"the model is {s['dim']}D"}
            continue
        extra = {"dtfac": s["dtscale"] * float(case["vars"].get("dtfac", deck_dtfac(case["deck"])))} if "dtscale" in s else {}
        rec = run_one(case, s, out, extra)
        ref = run_one(case, s, out, {**REFERENCE, **extra}, "_reference")["log"] if case.get("periodic") else None
        if rec["error"]:
            j = {"outcome": "error", "detail": rec["error"]}
        else:
            j = judge(case, rec["log"], ref)
        j["seconds"] = rec["seconds"]
        j["thermo_sha256"] = rec["thermo_sha256"]
        res["styles"][s["key"]] = j
    g = res["styles"]["granular"]
    implicit = {s["key"] for s in sty if "dtscale" in s}
    res["same_outcome"] = all(v["outcome"] in (g["outcome"], "n/a") for k, v in res["styles"].items() if k not in implicit)
    # equal thermo lines, and some (two logs without any would hash alike)
    res["gnn_none_identical"] = g.get("thermo_sha256") is not None and res["styles"]["gnn none"].get("thermo_sha256") == g.get("thermo_sha256")
    # every learned run's kinetic energy at the end against pair granular's (issue 18)
    for k, v in res["styles"].items():
        if any(s["key"] == k and s["learned"] for s in sty) and "ke_end" in v and "ke_end" in g:
            v["ke_end_over_granular"] = v["ke_end"] / g["ke_end"] if g["ke_end"] > 0 else None
    res["dt_warning_expected"] = bool(case.get("dt_warn"))
    res["dt_warning_ok"] = all(v.get("dt_warnings") == (1 if case.get("dt_warn") and k not in implicit else 0)
                               for k, v in res["styles"].items() if k != "granular" and v["outcome"] != "n/a")
    if implicit:
        res["implicit_stable"] = all(res["styles"][k]["outcome"] in ("stable", "n/a") for k in implicit)
    return res


def markdown(res: dict) -> str:
    keys = res["styles"]
    learned = keys[2] if len(keys) > 2 and " implicit x" not in keys[2] else None
    # the learned styles (explicit and implicit) whose final kinetic energy is set against pair granular's
    ke_keys = [k for k in keys if any("ke_end_over_granular" in c["styles"].get(k, {}) for c in res["cases"].values())]
    head = ["case", "scene", *[f"{k}" for k in keys], "max force [N] granular" + (f" / {learned}" if learned else ""),
            "E_end/E_0 granular" + (f" / {learned}" if learned else ""), "fallback" + (f" ({learned})" if learned else ""),
            *[f"KE_end / granular's ({k})" for k in ke_keys], "dt warning (gnn)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, c in res["cases"].items():
        st = c["styles"]
        g = st["granular"]
        l = st.get(learned) if learned else None
        l = l if l and l["outcome"] != "n/a" else None
        pair = lambda f, s: fmt(g.get(f), s) + (f" / {fmt(l.get(f), s)}" if l else " / n/a" if learned else "")
        gnn = [v.get("dt_warnings") for k, v in st.items() if k != "granular" and " implicit x" not in k and v["outcome"] != "n/a"]
        warn = "yes" if all(w == 1 for w in gnn) else "no" if all(w == 0 for w in gnn) else "mixed"
        row = [name, c["what"], *[st[k]["outcome"] for k in keys], pair("max_force", ".3g"), pair("energy_balance", ".4f"),
               fmt(l.get("fallback") if l else None, ".1%"),
               *[fmt(st.get(k, {}).get("ke_end_over_granular"), ".3g") for k in ke_keys], warn + ("" if c["dt_warning_ok"] else " (WRONG)")]
        lines.append("| " + " | ".join(row) + " |")
    s = res["summary"]
    lines.append("")
    lines.append(f"{s['runs']} runs ({s['run_seconds']:.0f} s of LAMMPS run time, the learned model's long pile "
                 f"{res['cases'].get('pile_long', {}).get('styles', {}).get(learned or '', {}).get('seconds', 0):.0f} s of it), "
                 f"{res['date']} on {res['machine']}. Same outcome class as pair "
                 f"granular in {s['same_outcome']} of {s['cases']} cases; pair gnn none printed pair granular's thermo digit "
                 f"for digit in {s['gnn_none_identical']} of {s['cases']}; timestep warning right in {s['dt_warning_ok']} of "
                 f"{s['cases']}. Model: {res['model'] or 'none'}." +
                 (f" With the implicit step at {res['implicit']:g} times each case's timestep: stable in "
                  f"{s['implicit_stable']} of {s['cases']} cases (every implicit style), no timestep warning."
                  if res.get("implicit") is not None else ""))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=ROOT / "build" / "models" / "default.gnn",
                    help="learned model for the third style (missing file: only granular and gnn none)")
    ap.add_argument("--model-args", default="", help="pair_style gnn keywords after the model file (e.g. 'load_floor no')")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "stability")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cases", nargs="*", help="run only these cases")
    ap.add_argument("--implicit", type=float, default=None, metavar="F",
                    help="also run gnn none and the model with implicit yes at F times each case's timestep")
    ap.add_argument("--readme", action="store_true", help="write the table into README.md")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    model = a.model.resolve() if a.model and a.model.exists() else None
    if model is None:
        print(f"stability: no model {a.model}; running pair granular and pair gnn none only")
    cases = [c for c in CASES if not a.cases or c["name"] in a.cases]
    unknown = set(a.cases or []) - {c["name"] for c in CASES}
    if unknown:
        ap.error(f"unknown cases {sorted(unknown)}; known: {[c['name'] for c in CASES]}")
    if a.implicit is not None and not (math.isfinite(a.implicit) and a.implicit > 0):
        ap.error(f"--implicit {a.implicit}: the timestep factor must be finite and > 0")
    sty = styles(model, a.model_args, a.implicit)
    # the long run first, so that it overlaps the short ones
    order = sorted(cases, key=lambda c: not c.get("long"))
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        done = dict(zip([c["name"] for c in order], pool.map(lambda c: run_case(c, sty, out), order)))
    res = {
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"),
        "machine": f"{platform.node()} ({platform.machine()}, {len(__import__('os').sched_getaffinity(0))} cores)",
        "model": str(model.relative_to(ROOT)) if model and model.is_relative_to(ROOT) else (str(model) if model else None),
        "styles": [s["key"] for s in sty],
        "implicit": a.implicit,
        "cases": {c["name"]: done[c["name"]] for c in cases},
        "tolerances": {"momentum": MOMENTUM_TOL, "energy": ENERGY_TOL, "history": HISTORY_TOL},
    }
    cs = res["cases"].values()
    res["summary"] = {"cases": len(cases), "runs": sum(len(c["styles"]) for c in cs),
                      "same_outcome": sum(c["same_outcome"] for c in cs),
                      "gnn_none_identical": sum(c["gnn_none_identical"] for c in cs),
                      "dt_warning_ok": sum(c["dt_warning_ok"] for c in cs),
                      "implicit_stable": sum(c.get("implicit_stable", False) for c in cs),
                      "run_seconds": sum(v.get("seconds", 0.0) for c in cs for v in c["styles"].values())}
    res["seconds"] = time.perf_counter() - t0
    publish(out, "stability", res, markdown(res), "stability" if a.readme else None)
    print(f"stability: {out / 'stability.json'}, {out / 'stability.md'} in {res['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("scripts/stability", main))
