"""Converts the LAMMPS records of one run into one safetensors file: the graph of every snapshot
(nodes, contact edges with their geometry and forces) and the dense window with finite-difference
accelerations.

Tensors (float64 unless noted; d = dimension, r = 3 rotational components in 3D, 1 in 2D;
S snapshots, N atoms, E contacts over all snapshots, W window frames):

    node/id [N] int64, node/type [N] int32, node/radius [N] (m), node/mass [N] (kg)
    snap/step [S] int64, snap/box_lo [S,d], snap/box_hi [S,d] (m)
    snap/pos [S,N,d] (m, wrapped), snap/image [S,N,d] int32, snap/vel [S,N,d] (m/s),
    snap/force [S,N,d] (N); with friction snap/omega, snap/torque [S,N,r] (1/s, N m)
    edge/offset [S+1] int64 (edges of snapshot s: offset[s]..offset[s+1])
    edge/index [E,2] int64 (node rows of i and j), edge/branch [E,d] (x_i - x_j, minimum image),
    edge/dist [E], edge/overlap [E] (R_i + R_j - dist), edge/fn [E] (F_ntot, > 0 repulsive),
    edge/fn_vec [E,d] (normal force on i); with friction edge/ft [E,d] (tangential force on i)
    and, when the run used pair gnn, edge/history [E,d] (tangential spring displacement, m)
    win/step [W], win/box_lo, win/box_hi, win/pos, win/image, win/vel, win/force (+ omega, torque)
    win/accel_fd [W-2,N,d]: second differences of positions of frames 1..W-2 (m/s^2)
    series/data [R,7]: step time strain s_axial s_lateral coordination ke
    traj/offset [T+1] int64 (frames of trajectory t: offset[t]..offset[t+1]), traj/stride (int64,
    steps between frames), traj/step [F], traj/box_lo, traj/box_hi, traj/pos, traj/image,
    traj/vel, traj/force (+ omega, torque) as the window, and traj/pressure [F,6] (Pa: the
    virial pressure tensor xx yy zz xy xz yz, positive in compression, -sum of stress/atom / V;
    V is the area in 2D). The text dump of the trajectories is removed once converted (the
    tensors hold its values exactly; its sha256 stays in the metadata).

Forces on i from contact e: fn_vec + ft; on j the opposite. Snapshot forces belong to the same
state as the contacts (compress.in recomputes them with `run 0`); window forces are the ones the
integrator used. The metadata (`__metadata__`) holds the format, the run parameters, dt, units,
the pair_coeff line, the LAMMPS version and the checksums of the raw records.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np

from .dumps import read_atoms, read_columns_file, read_local

FORMAT = "lammps-gnn-dataset"
FORMAT_VERSION = "1"


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def vec_names(base: str, dim: int) -> list[str]:
    return [base + c for c in "xyz"[:dim]]


def rot_names(base: str, dim: int) -> list[str]:
    return [base + c for c in ("xyz" if dim == 3 else "z")]


def unremap(pos_unwrapped: np.ndarray, lo_prev, hi_prev, lo, hi) -> np.ndarray:
    """Position before fix deform's remap of this step: remap x maps the box of the previous step
    affinely onto the new one (x' = lo + (x - lo_prev) L/L_prev); this is its inverse."""
    return lo_prev + (pos_unwrapped - lo) * ((hi_prev - lo_prev) / (hi - lo))


def fd_accelerations(pos, image, lo, hi, dt: float) -> np.ndarray:
    """Accelerations of the interior frames 1..W-2 from consecutive positions [W,N,d].

    Velocity Verlet gives x_int(n) = x(n-1) + dt v(n-1/2) and v(n+1/2) - v(n-1/2) = dt f(n)/m,
    where x_int(n) is the position before the remap of step n. So
    a(n) = (x_int(n+1) - x(n) - x_int(n) + x(n-1)) / dt^2 equals f(n)/m up to round-off."""
    L = (hi - lo)[:, None, :]
    u = pos + image * L  # unwrapped
    lo_, hi_ = lo[:, None, :], hi[:, None, :]
    before = [None] + [unremap(u[n], lo_[n - 1], hi_[n - 1], lo_[n], hi_[n]) for n in range(1, len(u))]
    acc = [(before[n + 1] - u[n] - before[n] + u[n - 1]) / dt**2 for n in range(1, len(u) - 1)]
    return np.stack(acc) if acc else np.zeros((0,) + pos.shape[1:])


def minimum_image(d: np.ndarray, L: np.ndarray) -> np.ndarray:
    return d - L * np.round(d / L)


def traj_tensors(t: dict, fr, stride: int, tlen: int, dim: int, frames_tensors) -> None:
    """The trajectory tensors (module doc) of the frames `fr` of the .traj.dump; checks that each
    trajectory has tlen/stride + 1 frames, stride steps apart, and starts at a snapshot."""
    steps = fr.steps
    cuts = [0] + [k + 1 for k in np.nonzero(np.diff(steps) != stride)[0]] + [len(steps)]
    want = tlen // stride + 1
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a != want:
            raise ValueError(f"trajectory from step {steps[a]}: {b - a} frames, {want} expected (tlen {tlen}, tstride {stride})")
        if steps[a] not in set(t["snap/step"].tolist()):
            raise ValueError(f"trajectory from step {steps[a]}: no snapshot at its first frame")
    frames_tensors(fr, "traj")
    t["traj/offset"] = np.array(cuts, dtype=np.int64)
    t["traj/stride"] = np.array(stride, dtype=np.int64)
    L = fr.box_hi[:, :dim] - fr.box_lo[:, :dim]
    vol = np.prod(L, axis=1)
    s = np.stack([fr.columns[n].sum(axis=1) for n in ("sxx", "syy", "szz", "sxy", "sxz", "syz")], axis=-1)
    t["traj/pressure"] = -s / vol[:, None]


def log_facts(log: Path) -> dict:
    text = log.read_text(errors="replace")
    facts = {}
    m = re.search(r"^LAMMPS \((.+)\)", text, re.M)
    facts["lammps_version"] = m.group(1) if m else "unknown"
    pcs = re.findall(r"^pair_coeff .*$", text, re.M)
    facts["pair_coeff"] = pcs[-1] if pcs else ""
    m = re.search(r"^timestep\s+([0-9.eE+-]+)\s*$", text, re.M)
    facts["dt"] = float(m.group(1)) if m else None
    return facts


def convert_run(run_dir: Path, prefix: str, params: dict, out: Path) -> dict:
    """Converts `run_dir/prefix.*` into `out` (written via a temporary name, then renamed).
    Returns a summary (counts, figures of the consistency checks)."""
    from safetensors.numpy import save_file

    from . import checks

    dim = int(params["dim"])
    fric = float(params["mu"]) != 0.0
    cols = read_columns_file(run_dir / f"{prefix}.columns")
    facts = log_facts(run_dir / f"{prefix}.log")
    if facts["dt"] is None:
        raise ValueError(f"{run_dir}: no timestep in the log")
    dt = facts["dt"]
    t: dict[str, np.ndarray] = {}

    def frames_tensors(fr, key):
        c = fr.columns
        t[f"{key}/step"] = fr.steps
        t[f"{key}/box_lo"] = fr.box_lo[:, :dim].copy()
        t[f"{key}/box_hi"] = fr.box_hi[:, :dim].copy()
        t[f"{key}/pos"] = np.stack([c[n] for n in vec_names("", dim)], axis=-1)
        t[f"{key}/image"] = np.stack([c[n] for n in ["ix", "iy", "iz"][:dim]], axis=-1).astype(np.int32)
        t[f"{key}/vel"] = np.stack([c[n] for n in vec_names("v", dim)], axis=-1)
        t[f"{key}/force"] = np.stack([c[n] for n in vec_names("f", dim)], axis=-1)
        if fric:
            t[f"{key}/omega"] = np.stack([c[n] for n in rot_names("omega", dim)], axis=-1)
            t[f"{key}/torque"] = np.stack([c[n] for n in rot_names("tq", dim)], axis=-1)

    snap = read_atoms(run_dir / f"{prefix}.atoms.dump", cols["atoms"])
    for k in ("radius", "mass"):
        if not np.all(snap.columns[k] == snap.columns[k][0]):
            raise ValueError(f"{run_dir}: {k} changes between snapshots")
    t["node/id"] = snap.ids
    t["node/type"] = snap.types
    t["node/radius"] = snap.columns["radius"][0].copy()
    t["node/mass"] = snap.columns["mass"][0].copy()
    frames_tensors(snap, "snap")

    ccols = cols["contacts"]
    loc = read_local(run_dir / f"{prefix}.contacts.dump", len(ccols))
    if not np.array_equal(loc.steps, snap.steps):
        raise ValueError(f"{run_dir}: contact frames {loc.steps} differ from atom frames {snap.steps}")
    c = {name: loc.rows[:, k] for k, name in enumerate(ccols)}
    ids = snap.ids
    ii = np.searchsorted(ids, c["id1"].astype(np.int64))
    jj = np.searchsorted(ids, c["id2"].astype(np.int64))
    if np.any(ids[np.minimum(ii, len(ids) - 1)] != c["id1"]) or np.any(ids[np.minimum(jj, len(ids) - 1)] != c["id2"]):
        raise ValueError(f"{run_dir}: contacts name atoms that are not in the dump")
    t["edge/offset"] = loc.offsets
    t["edge/index"] = np.stack([ii, jj], axis=-1).astype(np.int64)
    t["edge/branch"] = np.stack([c[n] for n in vec_names("b", dim)], axis=-1)
    t["edge/dist"] = c["dist"]
    rad = t["node/radius"]
    t["edge/overlap"] = rad[ii] + rad[jj] - c["dist"]
    t["edge/fn"] = c["fn"]
    t["edge/fn_vec"] = np.stack([c[n] for n in vec_names("fn", dim)], axis=-1)
    if fric:
        t["edge/ft"] = np.stack([c[n] for n in vec_names("ft", dim)], axis=-1)
        if "hx" in c:
            t["edge/history"] = np.stack([c[n] for n in vec_names("h", dim)], axis=-1)

    wpath = run_dir / f"{prefix}.window.dump"
    if wpath.exists():
        win = read_atoms(wpath, cols["window"])
        frames_tensors(win, "win")
        if np.any(np.diff(win.steps) != 1):
            raise ValueError(f"{run_dir}: window frames are not consecutive steps: {win.steps}")
        t["win/accel_fd"] = fd_accelerations(t["win/pos"], t["win/image"], t["win/box_lo"], t["win/box_hi"], dt)
    tpath = run_dir / f"{prefix}.traj.dump"
    if tpath.exists():
        traj_tensors(t, read_atoms(tpath, cols["traj"]), int(params["tstride"]), int(params["tlen"]), dim, frames_tensors)
    series = np.loadtxt(run_dir / f"{prefix}.series", comments="#", ndmin=2)
    t["series/data"] = series

    figures = checks.check_tensors(t, dim, dt)
    raw = {p.name: sha256(p) for p in sorted(run_dir.glob(f"{prefix}.*")) if not p.name.endswith(".safetensors")}
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "dim": str(dim),
        "units": "si",
        "dt": repr(dt),
        "friction": "yes" if fric else "no",
        "history": "yes" if "edge/history" in t else "no",
        "axial_axis": "z" if dim == 3 else "y",
        "params": json.dumps(params, sort_keys=True),
        "pair_coeff": facts["pair_coeff"],
        "lammps_version": facts["lammps_version"],
        "series_columns": "step time strain s_axial s_lateral coordination ke",
        "raw_sha256": json.dumps(raw, sort_keys=True),
        "checks": json.dumps(figures, sort_keys=True),
    }
    tensors = {k: np.ascontiguousarray(v) for k, v in t.items()}
    tmp = out.with_name(out.name + ".partial")
    save_file(tensors, str(tmp), metadata=meta)
    os.chmod(tmp, 0o644)
    tmp.replace(out)
    return {
        "snapshots": int(len(snap.steps)),
        "atoms": int(len(ids)),
        "contacts": int(loc.offsets[-1]),
        "window_frames": int(len(t.get("win/step", []))),
        "trajectory_frames": int(len(t.get("traj/step", []))),
        "checks": figures,
    }
