"""Parity plot of predicted against recorded contact forces (from gnn-train eval's parity.csv).

    python scripts/plot_parity.py parity.csv parity.png
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

d = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1, ndmin=2)
fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
for ax, (t, p, name) in zip(axes, [(d[:, 0], d[:, 1], "normal force F_n [N]"), (d[:, 2], d[:, 3], "|tangential force| [N]")]):
    if not np.any(t):
        ax.set_visible(False)
        continue
    ax.scatter(t, p, s=1, alpha=0.3)
    lim = [min(t.min(), p.min()), max(t.max(), p.max())]
    ax.plot(lim, lim, "k--", lw=0.8)
    ax.set(xlabel=f"recorded {name}", ylabel=f"predicted {name}")
    ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=120)
print(f"plot: {sys.argv[2]}")
