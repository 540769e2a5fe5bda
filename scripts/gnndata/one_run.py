"""One run of a sweep, in its own (temporary) folder: packing, compression, conversion, checks.

    python -m gnndata.one_run --dir DIR --params JSON --decks lammps-inputs/uniaxial

Writes DIR/packing.data, DIR/run.* (LAMMPS records), DIR/run.safetensors and, last of all,
DIR/result.json (figures and wall times). Exits non-zero with an `ERROR:` line on failure.
The parent (generate.py) makes the folder final only after this process succeeded.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from . import checks
from .convert import convert_run
from .procs import run_lmp
from .cli import Parser, backstop

PACK_VARS = ("dim", "n", "rmin", "rmax", "density", "model", "E", "nu", "e", "mu", "seed", "pE", "kefrac", "phi0", "phistart", "phimax", "dist")
COMPRESS_VARS = ("dim", "rate", "strain", "K", "K0", "n0", "nseries", "wpos", "wlen", "tstride", "tlen", "model", "E", "nu", "e", "mu", "rmin", "rmax", "density")


def lmp(deck: Path, cwd: Path, log: str, vars_: dict) -> None:
    run_lmp(deck, cwd, log, vars_)


def main(argv=None) -> int:
    ap = Parser()
    ap.add_argument("--dir", required=True, type=Path)
    ap.add_argument("--params", required=True)
    ap.add_argument("--decks", required=True, type=Path)
    a = ap.parse_args(argv)
    p = json.loads(a.params)
    d = a.dir
    d.mkdir(parents=True, exist_ok=True)
    decks = a.decks.resolve()
    times = {}
    try:
        t0 = time.time()
        lmp(decks / "pack.in", d, "packing.log", {**{k: p[k] for k in PACK_VARS}, "out": "packing", "decks": decks})
        times["packing_s"] = time.time() - t0
        t0 = time.time()
        # pair gnn none gives pair granular's forces bit for bit and also reports the history
        cv = {k: p[k] for k in COMPRESS_VARS}
        lmp(decks / "compress.in", d, "run.log", {**cv, "packing": "packing.data", "pstyle": "gnn", "out": "run", "decks": decks})
        times["compress_s"] = time.time() - t0
        t0 = time.time()
        summary = convert_run(d, "run", p, d / "run.safetensors")
        checks.verify(summary["checks"])
        # the converted tensors hold the trajectories exactly (hundreds of MB of text)
        (d / "run.traj.dump").unlink(missing_ok=True)
        times["convert_s"] = time.time() - t0
    except Exception as e:  # reported to the parent through stderr and the exit code
        print(f"ERROR: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    tmp = d / "result.json.partial"
    tmp.write_text(json.dumps({"params": p, "summary": summary, "times": times}, indent=1, sort_keys=True))
    tmp.replace(d / "result.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(backstop("gnndata.one_run", main))
