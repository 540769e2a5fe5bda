"""A sweep of uniaxial-compression runs, described in one TOML file and checked before any LAMMPS
process starts.

File layout (see lammps-inputs/sweeps/default.toml):

    name = "default"            # data set name
    extends = "coverage.toml"   # optional: another sweep (path relative to this file) whose runs
                                # come first, unchanged (names and indices), and whose [defaults]
                                # this file's [defaults] update
    [defaults]                  # parameters of every run (any key of PARAMS)
    n = 1000
    [grid]                      # optional: lists whose cartesian product makes runs
    seed = [1, 2, 3]
    [[runs]]                    # optional: explicit runs, overriding the defaults
    seed = 7
    dim = 2

Each run is the defaults, updated by one point of the grid (if any), or by one `[[runs]]` entry.
Every error names the file, the entry (`defaults`, `grid.mu[2]`, `runs[3]`) and the parameter.
A sweep that extends another one lists the other's runs first, so that a data set made from the
other one is a finished part of it (its runs keep their folder names).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path


class SweepError(ValueError):
    """A sweep file that cannot be run; the message names the entry and the parameter."""


@dataclass(frozen=True)
class Param:
    kind: type
    default: object
    doc: str


# Parameters of one run: name -> (type, default, meaning [units]).
PARAMS: dict[str, Param] = {
    "dim": Param(int, 3, "2 (disks) or 3 (spheres)"),
    "n": Param(int, 1000, "number of particles"),
    "rmin": Param(float, 0.4e-3, "smallest radius [m]"),
    "rmax": Param(float, 0.6e-3, "largest radius [m] (radii uniform in [rmin, rmax])"),
    "dist": Param(str, "uniform", "size distribution: uniform in [rmin, rmax], or bimodal (rmin or rmax, 1/2 each)"),
    "density": Param(float, 2500.0, "particle density [kg/m^3] (2D: per unit area times 1 m)"),
    "model": Param(str, "hertz_cr", "contact model of lammps-inputs/uniaxial/models.in"),
    "E": Param(float, 1e7, "Young's modulus [Pa]"),
    "nu": Param(float, 0.3, "Poisson ratio"),
    "e": Param(float, 0.5, "coefficient of restitution"),
    "mu": Param(float, 0.5, "friction coefficient (0: frictionless, no tangential history)"),
    "seed": Param(int, 1, "random seed of the packing"),
    "kefrac": Param(float, 1e-6, "packing relaxed when ke per particle < kefrac * pressure * mean volume"),
    "pE": Param(float, 1e-4, "packing pressure as a fraction of E (2D: times the mean diameter)"),
    "phi0": Param(float, None, "solid fraction of n spheres of radius rmax at insertion (3D 0.15, 2D 0.3)"),
    "phistart": Param(float, None, "solid fraction after the fast compression (3D 0.5, 2D 0.75)"),
    "phimax": Param(float, None, "largest solid fraction allowed while packing (3D 0.74, 2D 0.9)"),
    "rate": Param(float, 1.0, "axial strain rate [1/s]"),
    "strain": Param(float, 0.02, "final axial (engineering) strain"),
    "K": Param(int, 500, "steps between snapshots"),
    "K0": Param(int, 20, "steps between the snapshots of the start-up transient"),
    "n0": Param(int, 10, "snapshots of the start-up transient (0: none)"),
    "nseries": Param(int, 100, "rows of the stress-strain time series"),
    "wlen": Param(int, 10, "steps of the dense window (0: none)"),
    "wpos": Param(float, 0.5, "position of the dense window as a fraction of the run"),
    "tstride": Param(int, 10, "steps between the frames of the strided trajectories (the finest coarse stride)"),
    "tlen": Param(int, 0, "steps of each of the three strided trajectories (start, middle, end; 0: none)"),
}

MODELS = ("hertz_cr", "hooke_lh")
DISTS = ("uniform", "bimodal")
# keys added after the first data sets (see run_name)
LATER_KEYS = ("dist",)

# defaults that depend on the dimension: name -> (3D, 2D)
DIM_DEFAULTS = {"phi0": (0.15, 0.3), "phistart": (0.5, 0.75), "phimax": (0.74, 0.9)}


def rayleigh_time(p: dict) -> float:
    """The Rayleigh time T_R of the smallest particle, as compress.in computes it [s]."""
    g = p["E"] / (2 * (1 + p["nu"]))
    return math.pi * p["rmin"] * math.sqrt(p["density"] / g) / (0.1631 * p["nu"] + 0.8766)


def rayleigh_timestep(p: dict) -> float:
    """The decks' default timestep (dtfrac 0.1): 0.1 T_R of the smallest particle [s]."""
    return 0.1 * rayleigh_time(p)


def compression_steps(p: dict) -> int:
    """Timesteps of the compression, as compress.in computes them."""
    return round(p["strain"] / (p["rate"] * rayleigh_timestep(p)))


def _typed(where: str, key: str, value):
    if key not in PARAMS:
        known = ", ".join(sorted(PARAMS))
        raise SweepError(f"{where}: unknown key '{key}' (known: {known})")
    kind = PARAMS[key].kind
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise SweepError(f"{where}: {key} = {value!r} must be of type {kind.__name__}")
    return value


def _check(where: str, p: dict) -> None:
    """Physical and practical validity of one run; raises SweepError naming the entry."""

    def bad(key, why):
        raise SweepError(f"{where}: {key} = {p[key]!r} {why}")

    if p["dim"] not in (2, 3):
        bad("dim", "must be 2 or 3")
    if p["n"] < 2:
        bad("n", "must be at least 2")
    for k in ("rmin", "rmax", "density", "E", "rate"):
        if not (p[k] > 0 and math.isfinite(p[k])):
            bad(k, "must be positive and finite")
    if p["rmax"] < p["rmin"]:
        bad("rmax", f"must be at least rmin = {p['rmin']!r}")
    if p["rmax"] > 10 * p["rmin"]:
        bad("rmax", f"gives a size ratio {p['rmax'] / p['rmin']:.3g} above 10")
    if p["dist"] not in DISTS:
        bad("dist", f"is not one of {', '.join(DISTS)}")
    if p["model"] not in MODELS:
        bad("model", f"is not one of {', '.join(MODELS)}")
    if not (-1 < p["nu"] <= 0.5):
        bad("nu", "must be in (-1, 0.5]")
    if not (0 < p["e"] <= 1):
        bad("e", "must be in (0, 1]")
    if not (p["mu"] >= 0 and math.isfinite(p["mu"])):
        bad("mu", "must be 0 or positive")
    if not (0 < p["phi0"] < p["phistart"] < p["phimax"]):
        bad("phi0", f"phi0 < phistart = {p['phistart']!r} < phimax = {p['phimax']!r} must be increasing from 0")
    if not (p["phimax"] <= (0.75 if p["dim"] == 3 else 0.91)):
        bad("phimax", "is above the densest packing")
    if not (0 < p["kefrac"] < 1):
        bad("kefrac", "must be in (0, 1): the packing is relaxed when its kinetic energy per particle falls below "
                      "kefrac times the pressure times the mean particle volume")
    if not (0 < p["pE"] < 0.01):
        bad("pE", "must be in (0, 0.01): larger pressures give overlaps of several percent")
    if not (p["strain"] > 0):
        bad("strain", "must be positive")
    if p["strain"] >= 1:
        raise SweepError(
            f"{where}: strain rate {p['rate']!r} /s to strain {p['strain']!r} would invert the box "
            f"(the axial length reaches {1 - p['strain']:.3g} of its initial value)"
        )
    if not (0 <= p["wpos"] <= 1):
        bad("wpos", "must be in [0, 1]")
    for k in ("K", "nseries"):
        if p[k] < 1:
            bad(k, "must be at least 1")
    if p["K0"] < 1 or p["n0"] < 0:
        bad("K0", "K0 must be >= 1 and n0 >= 0")
    if p["wlen"] < 0:
        bad("wlen", "must be 0 or positive")
    if p["tstride"] < 1:
        bad("tstride", "must be at least 1")
    if p["tlen"] < 0 or p["tlen"] % p["tstride"]:
        bad("tlen", f"must be 0 or a positive multiple of tstride = {p['tstride']}")
    if p["seed"] < 1:
        bad("seed", "must be a positive integer (LAMMPS random seeds)")
    nsteps = compression_steps(p)
    traj = 3 * (p["tlen"] + p["tstride"]) if p["tlen"] else 0
    if nsteps - p["wlen"] - p["n0"] * p["K0"] - traj < p["K"]:
        bad("K", f"leaves no snapshot: the compression has {nsteps} steps ({p['wlen']} of them in the window, "
                 f"up to {traj} in the trajectories)")


def run_name(index: int, p: dict) -> str:
    """Stable directory name of a run: its index and a hash of its parameters."""
    # a key added after data sets were made hashes only when it differs from its default, so
    # that those data sets keep their run names
    p = {k: v for k, v in p.items() if not (k in LATER_KEYS and v == PARAMS[k].default)}
    digest = hashlib.sha256(json.dumps(p, sort_keys=True).encode()).hexdigest()[:10]
    return f"run{index:03d}-{digest}"


@dataclass
class Sweep:
    name: str
    runs: list[dict]
    # of the file's bytes, and of the sweep it extends (so that a change of either changes it)
    sha256: str
    path: Path
    # the parameters a run of this file starts from: PARAMS' defaults, the extended sweep's
    # [defaults], this file's [defaults]
    defaults: dict
    # the file and the files it extends, this file first
    sources: list[Path]
    # their texts as read and hashed (the manifest records them without reading the files again)
    texts: list[str]

    def named_runs(self) -> list[tuple[str, dict]]:
        return [(run_name(i, p), p) for i, p in enumerate(self.runs)]


def load(path: str | Path) -> Sweep:
    """Reads and validates a sweep file (and the one it extends); raises SweepError on the first
    problem."""
    return _load(Path(path), ())


def _load(path: Path, extending: tuple[Path, ...]) -> Sweep:
    """`load` of a file that the files `extending` (resolved paths) extend, one another in turn."""
    chain = extending + (path.resolve(),)
    raw = path.read_bytes()
    try:
        text = raw.decode()
        doc = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise SweepError(f"{path}: not a valid TOML file: {e}") from None
    for key in doc:
        if key not in ("name", "extends", "defaults", "grid", "runs"):
            raise SweepError(f"{path}: unknown top-level key '{key}' (known: name, extends, defaults, grid, runs)")
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\ "):
        raise SweepError(f"{path}: name = {name!r} must be a word usable as a folder name")

    parent = None
    if "extends" in doc:
        ext = doc["extends"]
        if not isinstance(ext, str) or not ext:
            raise SweepError(f"{path}: extends = {ext!r} must be the path of another sweep file")
        target = (path.parent / ext).resolve()
        if target in chain:
            raise SweepError(f"{path}: extends = {ext!r} makes a cycle of sweeps extending each other")
        if not target.is_file():
            raise SweepError(f"{path}: extends = {ext!r}: no such file {target}")
        parent = _load(target, chain)
    try:
        return _resolve(path, raw, text, doc, name, parent)
    except SweepError as e:
        # every message names the file (a sweep may extend another one)
        raise e if str(e).startswith(str(path)) else SweepError(f"{path}: {e}") from None


def _resolve(path: Path, raw: bytes, text: str, doc: dict, name: str, parent: Sweep | None) -> Sweep:
    """The runs of one sweep file, after those of the sweep it extends (`parent`)."""
    base = dict(parent.defaults) if parent else {k: v.default for k, v in PARAMS.items()}
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise SweepError(f"{path}: [defaults] must be a table")
    for k, v in defaults.items():
        base[k] = _typed("defaults", k, v)

    points: list[tuple[str, dict]] = []
    grid = doc.get("grid", {})
    if not isinstance(grid, dict):
        raise SweepError(f"{path}: [grid] must be a table of lists")
    if grid:
        keys = list(grid)
        for k in keys:
            if not isinstance(grid[k], list) or not grid[k]:
                raise SweepError(f"grid: {k} must be a non-empty list")
            grid[k] = [_typed(f"grid.{k}[{i}]", k, v) for i, v in enumerate(grid[k])]
        for combo in itertools.product(*(range(len(grid[k])) for k in keys)):
            where = "grid(" + ", ".join(f"{k}[{i}]" for k, i in zip(keys, combo)) + ")"
            points.append((where, {k: grid[k][i] for k, i in zip(keys, combo)}))
    runs = doc.get("runs", [])
    if not isinstance(runs, list):
        raise SweepError(f"{path}: runs must be an array of tables ([[runs]])")
    for i, r in enumerate(runs):
        if not isinstance(r, dict):
            raise SweepError(f"runs[{i}]: must be a table")
        points.append((f"runs[{i}]", {k: _typed(f"runs[{i}]", k, v) for k, v in r.items()}))
    if not points and parent is None:
        points.append(("defaults", {}))

    out = list(parent.runs) if parent else []
    for where, over in points:
        p = dict(base, **over)
        for k, (d3, d2) in DIM_DEFAULTS.items():
            if p[k] is None:
                p[k] = d3 if p["dim"] == 3 else d2
        _check(where, p)
        out.append(p)
    dup = {json.dumps(p, sort_keys=True) for p in out}
    if len(dup) != len(out):
        raise SweepError(f"{path}: two runs have identical parameters")
    digest = hashlib.sha256(raw)
    if parent:
        digest.update(parent.sha256.encode())
    return Sweep(name=name, runs=out, sha256=digest.hexdigest(), path=path, defaults=base,
                 sources=[path] + (parent.sources if parent else []), texts=[text] + (parent.texts if parent else []))
