"""Checks one converted run against its raw LAMMPS dumps: the per-atom dumps read here with
MDAnalysis, the contact dump with numpy, each value compared with the safetensors file.

    python tests/python/check_converter.py RUN_DIR
"""

import sys
import warnings
from pathlib import Path

import MDAnalysis as mda
import numpy as np
from safetensors import safe_open

run = Path(sys.argv[1])
with safe_open(str(run / "run.safetensors"), "np") as f:
    t = {k: f.get_tensor(k) for k in f.keys()}
    meta = f.metadata()
dim = int(meta["dim"])
cols = {l.split(":")[0]: l.split(":")[1].split() for l in (run / "run.columns").read_text().splitlines()}
xyz = "xyz"[:dim]


def check(name, a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{name}: shape {a.shape} vs {b.shape}"
    assert np.array_equal(a, b), f"{name}: max difference {np.max(np.abs(a - b))}"


for dump, key in (("run.atoms.dump", "snap"), ("run.window.dump", "win")):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = mda.Universe(str(run / dump), topology_format="LAMMPSDUMP", format="LAMMPSDUMP",
                         additional_columns=cols["atoms"][2:], dt=1.0)
    assert u.trajectory.n_frames == len(t[f"{key}/step"]), f"{dump}: {u.trajectory.n_frames} frames"
    check(f"{dump} ids", u.atoms.ids, t["node/id"])
    for s, ts in enumerate(u.trajectory):
        assert ts.data["step"] == t[f"{key}/step"][s]
        check(f"{dump}[{s}] pos", np.stack([ts.data[c] for c in xyz], -1), t[f"{key}/pos"][s])
        check(f"{dump}[{s}] vel", np.stack([ts.data["v" + c] for c in xyz], -1), t[f"{key}/vel"][s])
        check(f"{dump}[{s}] force", np.stack([ts.data["f" + c] for c in xyz], -1), t[f"{key}/force"][s])
        check(f"{dump}[{s}] radius", ts.data["radius"], t["node/radius"])
        check(f"{dump}[{s}] mass", ts.data["mass"], t["node/mass"])
        # MDAnalysis' own float32 positions (shifted to a box starting at 0) agree to float32
        rel = t[f"{key}/pos"][s] - t[f"{key}/box_lo"][s]
        assert np.allclose(ts.positions[:, :dim], rel, rtol=1e-6, atol=1e-9), "MDAnalysis positions"
        if meta["friction"] == "yes":
            rot = "xyz" if dim == 3 else "z"
            check(f"{dump}[{s}] omega", np.stack([ts.data["omega" + c] for c in rot], -1), t[f"{key}/omega"][s])

# contacts: parsed independently of gnndata.dumps
lines = (run / "run.contacts.dump").read_text().splitlines()
blocks, i = [], 0
while i < len(lines):
    if lines[i].startswith("ITEM: NUMBER OF ENTRIES"):
        n = int(lines[i + 1])
        blocks.append(np.array([[float(x) for x in l.split()] for l in lines[i + 7:i + 7 + n]]).reshape(n, -1))
        i += 7 + n
    else:
        i += 1
names = cols["contacts"]
rows = np.concatenate(blocks)
c = {nm: rows[:, k] for k, nm in enumerate(names)}
check("edge count per snapshot", np.diff(t["edge/offset"]), [len(b) for b in blocks])
check("edge ids", t["node/id"][t["edge/index"]], np.stack([c["id1"], c["id2"]], -1).astype(np.int64))
check("edge fn", t["edge/fn"], c["fn"])
check("edge dist", t["edge/dist"], c["dist"])
check("edge fn_vec", t["edge/fn_vec"], np.stack([c["fn" + a] for a in xyz], -1))
check("edge branch", t["edge/branch"], np.stack([c["b" + a] for a in xyz], -1))
# a frictional run dumps and converts the tangential forces, a frictionless one neither
assert ("ftx" in c) == (meta["friction"] == "yes") == ("edge/ft" in t), f"tangential forces: dump {'ftx' in c}, friction {meta['friction']}"
if "ftx" in c:
    check("edge ft", t["edge/ft"], np.stack([c["ft" + a] for a in xyz], -1))
if "hx" in c:
    check("edge history", t["edge/history"], np.stack([c["h" + a] for a in xyz], -1))
r = t["node/radius"]
assert np.allclose(t["edge/overlap"], r[t["edge/index"][:, 0]] + r[t["edge/index"][:, 1]] - c["dist"], rtol=0, atol=1e-15)
print(f"{run.name}: converter matches the raw dumps ({len(t['snap/step'])} snapshots, {len(rows)} contacts, "
      f"{len(t.get('win/step', []))} window frames)")
