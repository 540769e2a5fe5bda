"""Consistency checks of one converted run, computed from its tensors.

- force_sum_max_rel: per atom, |sum over its contacts of (+/-)(fn_vec + ft) - dumped force|
  divided by the sum of the magnitudes of those contact forces; maximum over atoms and snapshots.
- branch_max_rel: |branch - minimum-image (x_i - x_j)| / dist, maximum over contacts (checks that
  the ids of compute property/local and the values of compute pair/local are in the same order).
- fd_accel_rel_rms: window accelerations from second differences of positions against
  force/mass, RMS of the difference over the RMS of force/mass (reported).
- traj_virial_max_rel: at the first frame of each strided trajectory (a snapshot step), the
  recorded virial pressure tensor (sum of stress/atom) against P_ab = sum_c b_a f_b / V (LAMMPS
  order: branch x_i - x_j first, force on i second; not symmetric with friction) from the
  snapshot's contacts, the largest component difference over the largest component.
- fd_accel_max_roundoff: the largest difference in units of the round-off of a second difference,
  eps max|x| / dt^2 (eps = 2.2e-16): velocity Verlet makes the relation exact, so what is left
  must be round-off of the positions (a few units), not an O(dt) error.

LIMITS are what the records must meet; a run that misses one is not accepted into a data set.
"""

from __future__ import annotations

import numpy as np

LIMITS = {
    "force_sum_max_rel": 1e-8,
    "branch_max_rel": 1e-9,
    "fd_accel_max_roundoff": 16.0,
    "traj_virial_max_rel": 1e-9,
}

# (a, b) of the pressure components xx yy zz xy xz yz
VOIGT = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


class CheckError(ValueError):
    pass


def minimum_image(d: np.ndarray, L: np.ndarray) -> np.ndarray:
    return d - L * np.round(d / L)


def check_tensors(t: dict, dim: int, dt: float) -> dict:
    off = t["edge/offset"]
    idx = t["edge/index"]
    fc = t["edge/fn_vec"] + (t["edge/ft"] if "edge/ft" in t else 0.0)
    n = len(t["node/id"])
    worst_sum = 0.0
    worst_branch = 0.0
    for s in range(len(off) - 1):
        a, b = off[s], off[s + 1]
        i, j, f = idx[a:b, 0], idx[a:b, 1], fc[a:b]
        total = np.zeros((n, dim))
        scale = np.zeros(n)
        mag = np.linalg.norm(f, axis=1)
        for k in range(dim):
            np.add.at(total[:, k], i, f[:, k])
            np.add.at(total[:, k], j, -f[:, k])
        np.add.at(scale, i, mag)
        np.add.at(scale, j, mag)
        has = scale > 0
        err = np.linalg.norm(total - t["snap/force"][s], axis=1)
        if np.any(~has & (np.linalg.norm(t["snap/force"][s], axis=1) > 0)):
            raise CheckError(f"snapshot {s}: an atom without contacts has a non-zero force")
        if has.any():
            worst_sum = max(worst_sum, float(np.max(err[has] / scale[has])))
        L = t["snap/box_hi"][s] - t["snap/box_lo"][s]
        pos = t["snap/pos"][s]
        d = minimum_image(pos[i] - pos[j], L)
        if b > a:
            worst_branch = max(worst_branch, float(np.max(np.linalg.norm(d - t["edge/branch"][a:b], axis=1) / t["edge/dist"][a:b])))
    out = {"force_sum_max_rel": worst_sum, "branch_max_rel": worst_branch}
    if "win/accel_fd" in t and len(t["win/accel_fd"]):
        fm = t["win/force"][1:-1] / t["node/mass"][None, :, None]
        diff = t["win/accel_fd"] - fm
        rms = float(np.sqrt(np.mean(fm**2)))
        out["fd_accel_rel_rms"] = float(np.sqrt(np.mean(diff**2))) / rms
        u = t["win/pos"] + t["win/image"] * (t["win/box_hi"] - t["win/box_lo"])[:, None, :]
        roundoff = np.finfo(np.float64).eps * float(np.max(np.abs(u))) / dt**2
        out["fd_accel_max_roundoff"] = float(np.max(np.abs(diff))) / roundoff
    if "traj/step" in t:
        out["traj_virial_max_rel"] = traj_virial(t, fc, dim)
    return out


def traj_virial(t: dict, fc: np.ndarray, dim: int) -> float:
    worst = 0.0
    off = t["traj/offset"]
    snaps = t["snap/step"].tolist()
    for a in off[:-1]:
        s = snaps.index(int(t["traj/step"][a]))
        e0, e1 = t["edge/offset"][s], t["edge/offset"][s + 1]
        b, f = t["edge/branch"][e0:e1], fc[e0:e1]
        vol = float(np.prod(t["traj/box_hi"][a] - t["traj/box_lo"][a]))
        want = np.array([float(np.sum(b[:, i] * f[:, j])) / vol if i < dim and j < dim else 0.0 for i, j in VOIGT])
        got = t["traj/pressure"][a].copy()
        if dim == 2:  # stress/atom's z components are zero in 2D
            got[[2, 4, 5]] = 0.0
        scale = float(np.max(np.abs(want)))
        if scale > 0:
            worst = max(worst, float(np.max(np.abs(got - want))) / scale)
    return worst


def verify(figures: dict) -> None:
    """Raises CheckError naming every figure above its limit."""
    bad = [f"{k} = {figures[k]:.3g} > {lim:g}" for k, lim in LIMITS.items() if k in figures and not figures[k] <= lim]
    if bad:
        raise CheckError("records inconsistent: " + "; ".join(bad))
