"""Batch generation of a training data set from a sweep file (see sweep.py).

    scripts/generate [SWEEP.toml] [--out DIR] [--jobs N] [--verify] [--drop-raw]

- The sweep is validated completely before any LAMMPS process starts.
- Runs execute as parallel processes (`--jobs`, default: the number of cores), with a progress
  display.
- Resumable: a run is finished when DIR/runs/<name>/ exists (it is renamed there from a
  `.partial` folder only after the run, its conversion and its checks succeeded). A rerun skips
  finished runs and redoes interrupted ones, and says when there is nothing to do.
- A rerun also rehashes the files of its finished runs against the manifest: a run with a file
  changed after it was made is moved aside (`runs/<name>.modified-<time>`, never deleted) and
  made again.
- DIR/manifest.json (rewritten atomically after every finished run) records the sweeps made into
  DIR, the LAMMPS version, the hashes of the decks and of the plugin library, the code version,
  and per run its parameters, figures, provenance and the sha256 of every file. A second sweep
  into the same DIR adds its runs: the manifest is merged, never overwritten. `--verify` rehashes
  every file against it.
- Every argument is checked before any work starts; errors name the argument, never a traceback.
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

from .cli import ArgError, Once, Parser, backstop, input_folder, output_folder, path, whole
from .convert import sha256
from .procs import dies_with_this_process, program_env
from .sweep import SweepError, compression_steps, load

ROOT = Path(__file__).resolve().parents[2]
DECKS = ROOT / "lammps-inputs" / "uniaxial"
# 2: `sweeps` (every sweep made into the folder) and per-run provenance; version 1 manifests are
# read and merged into it
MANIFEST_VERSION = 2


class ManifestError(ValueError):
    """A manifest.json that cannot be read or does not have the manifest's layout."""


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
    """Writes `obj` to `path.partial`, syncs it and renames it over `path` (then syncs the
    folder): a reader sees the old file or the new one, never a part."""
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_manifest(path: Path) -> dict | None:
    """The manifest at `path` (None when there is none); ManifestError when it is truncated,
    corrupt or not laid out as a manifest."""
    if not path.exists():
        return None
    try:
        man = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ManifestError(f"{path}: not a readable manifest (truncated or corrupt: {e})") from None
    if not isinstance(man, dict) or not isinstance(man.get("runs"), dict):
        raise ManifestError(f"{path}: not a manifest (no table of runs)")
    for name, run in man["runs"].items():
        files = run.get("files") if isinstance(run, dict) else None
        if not isinstance(files, dict) or not all(isinstance(f, dict) and isinstance(f.get("sha256"), str)
                                                  and isinstance(f.get("bytes"), int) for f in files.values()):
            raise ManifestError(f"{path}: run {name} has no table of files with sha256 and bytes")
    if not isinstance(man.get("planned", []), list) or not isinstance(man.get("sweeps", []), list):
        raise ManifestError(f"{path}: 'planned' and 'sweeps' must be lists")
    return man


def changed_files(out: Path, run: dict) -> list[str]:
    """The files of a recorded run that are missing or differ from the manifest (size, sha256)."""
    bad = []
    for rel, info in run["files"].items():
        p = out / rel
        if not p.is_file() or p.stat().st_size != info["bytes"] or sha256(p) != info["sha256"]:
            bad.append(rel)
    return bad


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
    man = read_manifest(out / "manifest.json")
    if man is None:
        raise ArgError(f"--verify: no manifest.json in {out}: nothing was generated there (run scripts/generate without --verify)")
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
    missing = [r for r in man.get("planned", []) if r not in man["runs"]]
    for r in missing:
        say(f"run {r} not finished")
    say(f"verified {n} files of {len(man['runs'])} runs: {'OK' if not bad and not missing else 'FAILED'}")
    return 0 if not bad and not missing else 1


def main(argv=None) -> int:
    ap = Parser(prog="scripts/generate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", nargs="?", default=str(ROOT / "lammps-inputs/sweeps/default.toml"))
    ap.add_argument("--out", type=path, help="data set folder (default build/datasets/<sweep name>)", action=Once)
    ap.add_argument("--jobs", type=whole(1), default=os.cpu_count() or 1, help="runs at a time (at least 1; default: the cores)", action=Once)
    ap.add_argument("--verify", action="store_true", help="check every file against the manifest and exit")
    ap.add_argument("--drop-raw", action="store_true", help="delete the LAMMPS dumps once converted and checked")
    a = ap.parse_args(argv)

    if not a.sweep:
        say("ERROR: bad sweep file '': not a file name")
        return 2
    try:
        sweep = load(a.sweep)
    except SweepError as e:
        say(f"ERROR: bad sweep file: {e}")
        return 2
    except OSError as e:
        say(f"ERROR: bad sweep file {a.sweep!r}: cannot read it: {e.strerror or e}")
        return 2
    out = (a.out or ROOT / "build" / "datasets" / sweep.name).resolve()
    try:
        if a.verify:
            return verify(input_folder("--out", out))
        output_folder("--out", out)
    except ManifestError as e:
        say(f"ERROR: {e}")
        return 1
    except ArgError as e:
        say(f"ERROR: {e}")
        return 2
    runs = sweep.named_runs()
    (out / "runs").mkdir(exist_ok=True)

    lock = open(out / ".lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        say(f"ERROR: another generate is writing {out}")
        return 3

    man_path = out / "manifest.json"
    try:
        manifest = read_manifest(man_path) or {"runs": {}}
    except ManifestError as e:
        say(f"ERROR: {e}; move it aside to record the finished runs again from their folders")
        return 1
    planned = [n for n, _ in runs]
    this = {"name": sweep.name, "file": str(Path(a.sweep).resolve()), "sha256": sweep.sha256, "text": sweep.texts[0],
            "planned": planned}
    if len(sweep.sources) > 1:
        # the sweeps it extends, so that the record alone says what was run
        this["extends"] = [{"file": str(p.resolve()), "text": t} for p, t in zip(sweep.sources[1:], sweep.texts[1:])]
    # every sweep made into this folder (a version 1 manifest had one, with its plan at the top)
    sweeps = manifest.get("sweeps") or ([{**manifest["sweep"], "planned": manifest.get("planned", [])}] if "sweep" in manifest else [])
    sweeps = [s for s in sweeps if s.get("sha256") != sweep.sha256] + [this]
    manifest.update(
        {
            "manifest_version": MANIFEST_VERSION,
            "sweep": {k: v for k, v in this.items() if k != "planned"},
            "sweeps": sweeps,
            "lammps_version": lammps_version(),
            "decks_sha256": {p.name: sha256(p) for p in sorted(DECKS.glob("*.in"))},
            "plugin_sha256": plugin_hash(),
            "code_version": code_version(),
            "planned": list(dict.fromkeys(n for s in sweeps for n in s.get("planned", []))),
        }
    )
    # finished runs of this sweep are in runs/<name>; anything else in runs/ is an interrupted run
    # or a run of another sweep (whose record this sweep leaves alone)
    finished = {n for n in planned if (out / "runs" / n / "result.json").exists()}
    stamp = time.strftime("%Y%m%dT%H%M%S")
    for n in sorted(finished):
        rec = manifest["runs"].get(n)
        if rec is None:
            continue
        # a run made with other decks is stale: kept aside (never deleted) and made again
        made_with = rec.get("decks_sha256")
        if made_with is not None and made_with != manifest["decks_sha256"]:
            aside = out / "runs" / f"{n}.stale-{stamp}"
            say(f"run {n} was made with other decks: moved to {aside.name}, making it again")
        else:
            # a run with a file changed since it was made: kept aside and made again
            bad = changed_files(out, rec)
            if not bad:
                continue
            aside = out / "runs" / f"{n}.modified-{stamp}"
            say(f"run {n}: {', '.join(bad)} changed after it was made (size or sha256 differs from the manifest): "
                f"moved to {aside.name}, making it again")
        (out / "runs" / n).replace(aside)
        finished.discard(n)
    for n in planned:
        if n not in finished:
            manifest["runs"].pop(n, None)
    for p in (out / "runs").iterdir():
        if p.name.endswith(".partial"):
            say(f"removing interrupted run {p.name[:-8]}")
            shutil.rmtree(p)
    for n in planned:
        if n in finished and n not in manifest["runs"]:  # finished but not recorded (killed in between)
            manifest["runs"][n] = record(out, n, manifest)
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
                manifest["runs"][n] = record(out, n, manifest)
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


def record(out: Path, name: str, manifest: dict) -> dict:
    """A finished run's manifest entry: its result, the sha256 of every file, and what made it
    (decks, LAMMPS, plugin, code), so that a merged manifest keeps each run's provenance."""
    d = out / "runs" / name
    res = json.loads((d / "result.json").read_text())
    made_by = {k: manifest[k] for k in ("decks_sha256", "lammps_version", "plugin_sha256", "code_version")}
    return {**res, "files": file_table(d, out), **made_by}


if __name__ == "__main__":
    sys.exit(backstop("scripts/generate", main))
