"""Batch generation of a training data set from a sweep file (see sweep.py).

    scripts/generate [SWEEP.toml] [--out DIR] [--jobs N] [--verify] [--drop-raw]

- The sweep is validated completely before any LAMMPS process starts.
- Runs execute as parallel processes (`--jobs`, default: the number of cores), with a progress
  display.
- Resumable: a run is finished when DIR/runs/<name>/ exists (it is renamed there from a
  `.partial` folder only after the run, its conversion and its checks succeeded). A rerun skips
  finished runs and redoes interrupted ones, and says when there is nothing to do.
- DIR/manifest.json (rewritten atomically after every finished run) records the sweep, the
  LAMMPS version, the hashes of the decks and of the plugin library, the code version, and per
  run its parameters, figures and the sha256 of every file. `--verify` rehashes every file
  against it.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from .convert import sha256
from .procs import dies_with_this_process, program_env
from .sweep import SweepError, compression_steps, load

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "uniaxial"
MANIFEST_VERSION = 1


def say(msg: str) -> None:
    print(f"generate: {msg}", flush=True)


def lammps_version() -> str:
    binary, env = program_env("lmp")
    r = subprocess.run([binary, "-h"], capture_output=True, text=True, env=env, preexec_fn=dies_with_this_process())
    for line in r.stdout.splitlines():
        if "Large-scale Atomic/Molecular Massively Parallel Simulator" in line:
            return line.split(" - ", 1)[1].strip()
    raise RuntimeError("could not read the LAMMPS version from `lmp -h` (is scripts/env.sh sourced?)")


def code_version() -> str:
    r = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True)
    return r.stdout.strip() or "unknown"


def plugin_hash() -> str:
    for d in os.environ.get("LAMMPS_PLUGIN_PATH", "").split(":"):
        lib = Path(d) / "liblammps_gnn.so"
        if lib.exists():
            return sha256(lib)
    raise RuntimeError("liblammps_gnn.so not found on LAMMPS_PLUGIN_PATH (run scripts/setup.sh)")


def file_table(run_dir: Path, base: Path) -> dict:
    return {
        str(p.relative_to(base)): {"sha256": sha256(p), "bytes": p.stat().st_size}
        for p in sorted(run_dir.rglob("*"))
        if p.is_file()
    }


def write_json_atomic(path: Path, obj) -> None:
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


class Progress:
    """One status line: finished/total, what each running job is doing, elapsed and ETA."""

    def __init__(self, total: int, done: int):
        self.total, self.done, self.t0 = total, done, time.time()
        self.first_done = done
        self.tty = sys.stdout.isatty()
        self.last_line, self.last_print = "", 0.0

    def show(self, running: dict) -> None:
        parts = []
        for name, (d, p) in sorted(running.items()):
            series = d / "run.series"
            if series.exists():
                rows = [l for l in series.read_text().splitlines() if l and not l.startswith("#")]
                strain = float(rows[-1].split()[2]) if rows else 0.0
                parts.append(f"{name[:6]} compress {100 * strain / p['strain']:3.0f}%")
            else:
                parts.append(f"{name[:6]} packing")
        el = time.time() - self.t0
        new = self.done - self.first_done
        eta = f", eta {el / new * (self.total - self.done):.0f} s" if new else ""
        line = f"[{self.done}/{self.total} done | {', '.join(parts) or 'idle'} | {el:.0f} s{eta}]"
        now = time.time()
        if self.tty:
            print("\r" + line.ljust(len(self.last_line)), end="", flush=True)
        elif now - self.last_print > 10 or line.split("|")[0] != self.last_line.split("|")[0]:
            print(line, flush=True)
            self.last_print = now
        self.last_line = line

    def newline(self) -> None:
        if self.tty:
            print()


def verify(out: Path) -> int:
    man = json.loads((out / "manifest.json").read_text())
    bad = 0
    n = 0
    for name, run in man["runs"].items():
        for rel, info in run["files"].items():
            n += 1
            p = out / rel
            if not p.exists():
                say(f"MISSING {rel}")
                bad += 1
            elif p.stat().st_size != info["bytes"] or sha256(p) != info["sha256"]:
                say(f"CHECKSUM MISMATCH {rel}")
                bad += 1
    missing = [r for r in man["planned"] if r not in man["runs"]]
    for r in missing:
        say(f"run {r} not finished")
    say(f"verified {n} files of {len(man['runs'])} runs: {'OK' if not bad and not missing else 'FAILED'}")
    return 0 if not bad and not missing else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/generate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", nargs="?", default=str(ROOT / "lammps-inputs/sweeps/default.toml"))
    ap.add_argument("--out", type=Path, help="data set folder (default build/datasets/<sweep name>)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--verify", action="store_true", help="check every file against the manifest and exit")
    ap.add_argument("--drop-raw", action="store_true", help="delete the LAMMPS dumps once converted and checked")
    a = ap.parse_args(argv)

    try:
        sweep = load(a.sweep)
    except (SweepError, OSError) as e:
        say(f"ERROR: bad sweep file: {e}")
        return 2
    out = (a.out or ROOT / "build" / "datasets" / sweep.name).resolve()
    if a.verify:
        return verify(out)
    runs = sweep.named_runs()
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)

    lock = open(out / ".lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        say(f"ERROR: another generate is writing {out}")
        return 3

    man_path = out / "manifest.json"
    manifest = json.loads(man_path.read_text()) if man_path.exists() else {"runs": {}}
    manifest.update(
        {
            "manifest_version": MANIFEST_VERSION,
            "sweep": {"name": sweep.name, "file": str(Path(a.sweep).resolve()), "sha256": sweep.sha256, "text": Path(a.sweep).read_text()},
            "lammps_version": lammps_version(),
            "decks_sha256": {p.name: sha256(p) for p in sorted(DECKS.glob("*.in"))},
            "plugin_sha256": plugin_hash(),
            "code_version": code_version(),
            "planned": [n for n, _ in runs],
        }
    )
    # finished runs of this sweep are in runs/<name>; anything else in runs/ is an interrupted or
    # foreign run
    finished = {n for n, _ in runs if (out / "runs" / n / "result.json").exists()}
    # a run made with other decks is stale: kept aside (never deleted) and made again
    for n in sorted(finished):
        made_with = manifest["runs"].get(n, {}).get("decks_sha256")
        if made_with is not None and made_with != manifest["decks_sha256"]:
            aside = out / "runs" / f"{n}.stale-{time.strftime('%Y%m%dT%H%M%S')}"
            say(f"run {n} was made with other decks: moved to {aside.name}, making it again")
            (out / "runs" / n).replace(aside)
            finished.discard(n)
    for n in list(manifest["runs"]):
        if n not in finished:
            del manifest["runs"][n]
    for p in (out / "runs").iterdir():
        if p.name.endswith(".partial"):
            say(f"removing interrupted run {p.name[:-8]}")
            shutil.rmtree(p)
    for n, p in runs:
        if n in finished and n not in manifest["runs"]:  # finished but not recorded (killed in between)
            manifest["runs"][n] = record(out, n, manifest["decks_sha256"])
    write_json_atomic(man_path, manifest)

    todo = [(n, p) for n, p in runs if n not in finished]
    if not todo:
        say(f"nothing to do: all {len(runs)} runs of sweep '{sweep.name}' are finished in {out}")
        return 0
    say(f"{len(todo)} of {len(runs)} runs to do ({len(finished)} finished), {a.jobs} at a time, into {out}")
    steps = sum(compression_steps(p) * p["n"] for _, p in todo)
    say(f"about {steps:.3g} atom-steps of compression")

    progress = Progress(len(runs), len(finished))
    running: dict[str, tuple] = {}
    failed = []
    queue = list(todo)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "scripts"))
    try:
        while queue or running:
            while queue and len(running) < a.jobs:
                n, p = queue.pop(0)
                d = out / "runs" / f"{n}.partial"
                d.mkdir()
                err = open(d / "one_run.stderr", "w")
                proc = subprocess.Popen(
                    [sys.executable, "-m", "gnndata.one_run", "--dir", str(d), "--params", json.dumps(p), "--decks", str(DECKS)],
                    env=env, stdout=err, stderr=subprocess.STDOUT, preexec_fn=dies_with_this_process(),
                )
                running[n] = (d, p, proc, err)
            time.sleep(0.5)
            for n in list(running):
                d, p, proc, err = running[n]
                if proc.poll() is None:
                    continue
                err.close()
                del running[n]
                if proc.returncode != 0:
                    msg = (d / "one_run.stderr").read_text().strip().splitlines()
                    progress.newline()
                    say(f"run {n} FAILED: {msg[-1] if msg else proc.returncode} (kept in {d})")
                    failed.append(n)
                    continue
                if a.drop_raw:
                    for f in d.glob("*.dump"):
                        f.unlink()
                final = out / "runs" / n
                d.replace(final)  # atomic: the run appears complete or not at all
                manifest["runs"][n] = record(out, n, manifest["decks_sha256"])
                write_json_atomic(man_path, manifest)
                progress.done += 1
                progress.newline()
                r = manifest["runs"][n]
                say(f"run {n} done: {r['summary']['snapshots']} snapshots, {r['summary']['contacts']} contacts, "
                    f"force sum {r['summary']['checks']['force_sum_max_rel']:.1e}, "
                    f"{sum(r['times'].values()):.0f} s")
            progress.show({k: (v[0], v[1]) for k, v in running.items()})
    except KeyboardInterrupt:
        progress.newline()
        say("interrupted; finished runs are kept, a rerun continues")
        return 130
    progress.newline()
    if failed:
        say(f"ERROR: {len(failed)} runs failed: {', '.join(failed)}")
        return 1
    say(f"all {len(runs)} runs finished; manifest {man_path}")
    return 0


def record(out: Path, name: str, decks: dict) -> dict:
    d = out / "runs" / name
    res = json.loads((d / "result.json").read_text())
    return {**res, "files": file_table(d, out), "decks_sha256": decks}


if __name__ == "__main__":
    sys.exit(main())
