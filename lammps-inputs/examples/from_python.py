"""Example: pair_style gnn from LAMMPS's Python module (the pip wheel's `lammps`).

Loads the plugin, runs pour_compress.in (settle, then compress) with a shipped learned model or
`none`, and reads pair gnn's counts (`compute pair gnn`) and the forces as numpy arrays.

    source scripts/env.sh
    python lammps-inputs/examples/from_python.py [--model FILE|none] [--settle STEPS] [--compress STEPS]
"""

import argparse
import ctypes
import os
import sys
from importlib import metadata
from pathlib import Path

# The wheel's liblammps links the mpich wheel's libmpi.so.12, which its `lmp` launcher puts on
# LD_LIBRARY_PATH; a Python process loads it first itself.
for p in metadata.files("mpich") or []:
    if p.name == "libmpi.so.12":
        ctypes.CDLL(str(p.locate()), mode=ctypes.RTLD_GLOBAL)

from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, lammps  # noqa: E402

root = Path(__file__).resolve().parents[2]
ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--model", default=str(root / "lammps-inputs/models/m0_h24_d1_long.gnn"))
ap.add_argument("--settle", type=int, default=40000)
ap.add_argument("--compress", type=int, default=20000)
ap.add_argument("--strain", type=float, default=0.2, help="the lid's travel over the packing's height")
ap.add_argument("--plugin", default=str(root / "build/plugin/gnnplugin.so"))
a = ap.parse_args()
for what, path in (("plugin", a.plugin), ("model", a.model)):
    if path != "none" and not Path(path).is_file():
        sys.exit(f"from_python: {what} {path} not found (run scripts/setup.sh, or pass --{what})")

# the deck reads GNN_ROOT (scripts/env.sh sets it); the plugin is loaded explicitly here
os.environ.setdefault("GNN_ROOT", str(root))
lmp = lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite",
                      "-var", "model", a.model, "-var", "settle", str(a.settle), "-var", "compress", str(a.compress),
                      "-var", "strain", str(a.strain)])
try:
    lmp.command(f"plugin load {a.plugin}")
    lmp.file(str(root / "lammps-inputs/examples/pour_compress.in"))
    # compute pair gnn (the deck's compute "gnn"): contacts, fallback contacts, fallback fraction
    # of the last step, cumulative fallback fraction, inference time of the last step [s], ...
    gnn = lmp.numpy.extract_compute("gnn", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    f = lmp.numpy.extract_atom("f")[: lmp.extract_setting("nlocal")]
    szz = lmp.extract_variable("szz")
    print(f"atoms {lmp.get_natoms()}, contacts {gnn[0]:.0f}, fallback {gnn[1]:.0f} "
          f"(step fraction {gnn[2]:.4f}, cumulative {gnn[3]:.4f}), inference {gnn[4]:.3e} s")
    print(f"stress zz {szz:.6g} Pa; largest force on a sphere {(f * f).sum(axis=1).max() ** 0.5:.3e} N")
finally:
    lmp.close()
