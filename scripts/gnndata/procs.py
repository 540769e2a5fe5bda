"""Child processes that cannot outlive their parent (Linux PR_SET_PDEATHSIG), so a killed
generator leaves no LAMMPS process writing into its folders.

The death signal is set on the process that really runs: the pip wheel's `lmp` on PATH is a
Python wrapper (`lammps.executable`) that starts the real binary as its own child, without a
death signal. `real_program` finds that binary and the environment the wrapper would give it, and
`run_lmp` runs it directly."""

from __future__ import annotations

import ctypes
import functools
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

_PR_SET_PDEATHSIG = 1


def dies_with_this_process():
    """A `preexec_fn` for subprocess: the child gets SIGKILL when the calling process exits (and
    kills itself at once if that process is already gone when the signal is set)."""
    parent = os.getpid()

    def preexec() -> None:
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except OSError:
            pass
        if os.getppid() != parent:  # the parent died between fork and prctl
            os.kill(os.getpid(), signal.SIGKILL)

    return preexec


# the entry-point wrapper that pip writes for the LAMMPS wheel's programs
_WRAPPER = re.compile(rb"^#!(\S+)\n(?:.*\n)*from lammps\.executable import (\w+)", re.M)


@functools.lru_cache(maxsize=None)
def real_program(exe: str) -> tuple[str, tuple[tuple[str, str], ...]]:
    """The binary that really runs for `exe` (looked up on PATH) and the environment variables it
    needs beyond ours. For the wheel's Python wrapper, the wheel's binary and the environment its
    module sets (LD_LIBRARY_PATH of the MPI library, LAMMPS_PLUGIN_PATH of plugins), asked of the
    wrapper's own interpreter; anything else runs as it is."""
    path = shutil.which(exe)
    if path is None:
        raise RuntimeError(f"{exe} not found on PATH (is scripts/env.sh sourced?)")
    with open(path, "rb") as f:
        head = f.read(4096)
    m = _WRAPPER.match(head)
    if not m:
        return path, ()
    python, name = m.group(1).decode(), m.group(2).decode()
    probe = ("import json, os, lammps.executable as e; "
             "print(json.dumps({'dir': e.ROOT_DIR, 'env': dict(os.environ)}))")
    r = subprocess.run([python, "-c", probe], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{path}: cannot find the binary behind this wrapper: {r.stderr.strip()[-300:]}")
    info = json.loads(r.stdout)
    binary = Path(info["dir"]) / name
    if not os.access(binary, os.X_OK):
        raise RuntimeError(f"{path}: the binary behind this wrapper, {binary}, is not executable")
    extra = tuple((k, v) for k, v in sorted(info["env"].items()) if os.environ.get(k) != v)
    return str(binary), extra


def program_env(exe: str, env: dict | None = None) -> tuple[str, dict]:
    """`real_program(exe)`'s binary and the full environment to run it with (`env` added)."""
    binary, extra = real_program(exe)
    return binary, dict(os.environ, **dict(extra), **(env or {}))


def run_lmp(deck: Path, cwd: Path, log: str, vars_: dict, env: dict | None = None, nocite: bool = False,
            exe: str = "lmp", args: tuple[str, ...] = (), ranks: int = 1) -> dict:
    """Runs `lmp -in deck` in `cwd` with `-var` for each of `vars_`, one OpenMP thread, as a child
    that dies with this process. Returns its wall time [s] and peak resident memory [MB] (the
    child's own rusage; with `ranks` > 1, under the wheel's mpirun, the largest of the processes
    it waited for); raises RuntimeError with LAMMPS's last `ERROR` line on failure. `exe` runs
    another code with LAMMPS's command line (liggghts), `args` are added to it."""
    binary, full_env = program_env(exe, {"OMP_NUM_THREADS": "1", **(env or {})})
    mpirun = [str(Path(__file__).resolve().parents[2] / ".venv/bin/mpirun"), "-np", str(ranks)] if ranks > 1 else []
    cmd = [*mpirun, binary, "-in", str(deck), "-log", log, "-screen", "none", *args] + (["-nocite"] if nocite else [])
    for k, v in vars_.items():
        cmd += ["-var", k, str(v)]
    with tempfile.TemporaryFile() as out:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, preexec_fn=dies_with_this_process(),
                             env=full_env)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        code = os.waitstatus_to_exitcode(status)
        p.returncode = code
        if code != 0:
            out.seek(0)
            text = (cwd / log).read_text(errors="replace") if (cwd / log).exists() else ""
            text += out.read().decode(errors="replace")
            m = re.findall(r"^ERROR.*$", text, re.M)
            raise RuntimeError(f"{deck.name} failed (exit {code}): {m[-1] if m else text[-500:]}")
    return {"wall": wall, "maxrss_mb": ru.ru_maxrss / 1024.0}
