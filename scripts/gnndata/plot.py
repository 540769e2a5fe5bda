"""Stress-strain plot of a data set (axial and lateral stress against axial strain, one line per
run), from the time series stored in each run's safetensors file.

    python -m gnndata.plot DATASET_DIR [--out stress_strain.png]
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from .cli import Parser, backstop


def load_series(path: Path) -> tuple[dict, np.ndarray]:
    from safetensors import safe_open

    with safe_open(str(path), "np") as f:
        meta = f.metadata()
        return json.loads(meta["params"]), f.get_tensor("series/data")


def label(p: dict) -> str:
    fr = f"mu {p['mu']:g}" if p["mu"] else "frictionless"
    return f"{p['dim']}D {p['model']} {fr} R {p['rmin'] * 1e3:g}-{p['rmax'] * 1e3:g} mm seed {p['seed']}"


def plot(dataset: Path, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = sorted(dataset.glob("runs/*/run.safetensors"))
    man = json.loads((dataset / "manifest.json").read_text())
    files = [f for f in files if f.parent.name in man["runs"]]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for f in files:
        p, s = load_series(f)
        line = axes[0].plot(s[:, 2], s[:, 3] / 1e3, label=label(p), lw=1.2)[0]
        axes[1].plot(s[:, 2], s[:, 4] / 1e3, color=line.get_color(), lw=1.2)
    axes[0].set(xlabel="axial strain", ylabel="axial stress [kPa; 2D: kN/m]", title="axial stress")
    axes[1].set(xlabel="axial strain", ylabel="lateral stress [kPa; 2D: kN/m]", title="lateral stress")
    for ax in axes:
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.suptitle(f"uniaxial compression, data set '{man['sweep']['name']}' ({len(files)} runs, LAMMPS {man['lammps_version']})")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def main(argv=None) -> int:
    ap = Parser()
    ap.add_argument("dataset", type=Path)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    out = plot(a.dataset, a.out or a.dataset / "stress_strain.png")
    print(f"plot: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("gnndata.plot", main))
