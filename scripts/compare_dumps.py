"""Compare two LAMMPS custom dumps (sorted by id) frame by frame: the largest per-atom
relative difference of forces and torques, and position differences in diameters."""
import sys
import numpy as np


def read(path):
    frames = {}
    with open(path) as f:
        lines = f.read().split("\n")
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step, n = int(lines[i + 1]), int(lines[i + 3])
            cols = lines[i + 8].split()[2:]
            data = np.array([[float(x) for x in l.split()] for l in lines[i + 9:i + 9 + n]])
            frames[step] = dict(zip(cols, data.T))
            i += 9 + n
        else:
            i += 1
    return frames


def rel(a, b, keys):
    va = np.stack([a[k] for k in keys], axis=1)
    vb = np.stack([b[k] for k in keys], axis=1)
    mag = np.linalg.norm(va, axis=1)
    floor = max(1e-12 * mag.max(), np.finfo(float).tiny)
    return float((np.linalg.norm(va - vb, axis=1) / np.maximum(mag, floor)).max())


def main(pa, pb):
    a, b = read(pa), read(pb)
    for step in sorted(a):
        fa, fb = a[step], b[step]
        d = 2 * fa["radius"].min()
        dx = max(float(np.abs(fa[c] - fb[c]).max()) for c in ("x", "y", "z")) / d
        print(f"step {step:6d}: force {rel(fa, fb, ('fx', 'fy', 'fz')):.2e}  torque "
              f"{rel(fa, fb, ('tqx', 'tqy', 'tqz')):.2e}  position {dx:.2e} diameters")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
