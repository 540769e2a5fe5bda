"""Readers of the LAMMPS records written by lammps-inputs/uniaxial/compress.in.

Per-atom dumps are read with MDAnalysis (its LAMMPSDUMP reader, every column requested as an
"additional column", which MDAnalysis keeps in float64; its own positions, velocities and box
are float32, too coarse for second differences). The box bounds, which MDAnalysis also keeps only
in float32, are taken from the dump headers. Local (per-contact) dumps are not a format
MDAnalysis reads; they are parsed here.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class AtomFrames:
    """Frames of a per-atom dump, atoms sorted by id (the dumps use `dump_modify sort id`)."""

    steps: np.ndarray  # [S] int64
    box_lo: np.ndarray  # [S, 3] float64
    box_hi: np.ndarray  # [S, 3] float64
    ids: np.ndarray  # [N] int64 (the same in every frame)
    types: np.ndarray  # [N] int32
    columns: dict[str, np.ndarray]  # name -> [S, N] float64


@dataclass
class LocalFrames:
    """Frames of a local dump: one row per entry (here, per contact)."""

    steps: np.ndarray  # [S] int64
    offsets: np.ndarray  # [S + 1] int64: rows of frame s are offsets[s]:offsets[s+1]
    rows: np.ndarray  # [E, C] float64


def read_columns_file(path: Path) -> dict[str, list[str]]:
    """The `.columns` file of a run: {"atoms": [...], "contacts": [...], "window": [...]}."""
    out = {}
    for line in path.read_text().splitlines():
        if ":" in line:
            key, cols = line.split(":", 1)
            out[key.strip()] = cols.split()
    return out


def read_box_bounds(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Timesteps and box bounds (float64) of every frame of a LAMMPS dump."""
    steps, lo, hi = [], [], []
    with open(path) as f:
        it = iter(f)
        for line in it:
            if line.startswith("ITEM: TIMESTEP"):
                steps.append(int(next(it)))
            elif line.startswith("ITEM: BOX BOUNDS"):
                b = [next(it).split() for _ in range(3)]
                lo.append([float(r[0]) for r in b])
                hi.append([float(r[1]) for r in b])
    return np.array(steps, dtype=np.int64), np.array(lo), np.array(hi)


def read_atoms(path: Path, columns: list[str]) -> AtomFrames:
    """Reads a per-atom dump with MDAnalysis; `columns` are the dump's columns after id, type."""
    import MDAnalysis as mda

    if columns[:2] != ["id", "type"]:
        raise ValueError(f"{path}: per-atom dumps must start with id type, not {columns[:2]}")
    extra = columns[2:]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # MDAnalysis warns about missing masses/elements
        u = mda.Universe(
            str(path),
            topology_format="LAMMPSDUMP",
            format="LAMMPSDUMP",
            additional_columns=extra,
            unwrap_images=False,
            dt=1.0,
        )
        steps_b, lo, hi = read_box_bounds(path)
        ids = np.asarray(u.atoms.ids, dtype=np.int64)
        types = np.asarray(u.atoms.types).astype(np.int32)
        cols = {c: [] for c in extra}
        steps = []
        for ts in u.trajectory:
            steps.append(int(ts.data["step"]))
            for c in extra:
                cols[c].append(np.asarray(ts.data[c], dtype=np.float64))
    steps = np.array(steps, dtype=np.int64)
    if not np.array_equal(steps, steps_b):
        raise ValueError(f"{path}: MDAnalysis frames {steps[:5]}... differ from the dump headers {steps_b[:5]}...")
    if np.any(np.diff(ids) <= 0):
        raise ValueError(f"{path}: atoms are not sorted by id")
    return AtomFrames(steps, lo, hi, ids, types, {c: np.stack(v) for c, v in cols.items()})


def read_local(path: Path, ncols: int) -> LocalFrames:
    """Reads a LAMMPS local dump (`dump local`) of `ncols` columns."""
    steps, counts, chunks = [], [], []
    with open(path) as f:
        it = iter(f)
        for line in it:
            if line.startswith("ITEM: TIMESTEP"):
                steps.append(int(next(it)))
            elif line.startswith("ITEM: NUMBER OF ENTRIES"):
                counts.append(int(next(it)))
            elif line.startswith("ITEM: ENTRIES"):
                names = line.split()[2:]
                if len(names) != ncols:
                    raise ValueError(f"{path}: {len(names)} columns, expected {ncols}")
                n = counts[-1]
                block = np.loadtxt([next(it) for _ in range(n)], ndmin=2) if n else np.zeros((0, ncols))
                if block.shape != (n, ncols):
                    raise ValueError(f"{path}: step {steps[-1]}: block of shape {block.shape}, expected {(n, ncols)}")
                chunks.append(block)
    if len(steps) != len(chunks):
        raise ValueError(f"{path}: truncated (last frame has no entries)")
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    rows = np.concatenate(chunks) if chunks else np.zeros((0, ncols))
    return LocalFrames(np.array(steps, dtype=np.int64), offsets, rows)
