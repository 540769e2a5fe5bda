"""Child processes that cannot outlive their parent (Linux PR_SET_PDEATHSIG), so a killed
generator leaves no LAMMPS process writing into its folders."""

from __future__ import annotations

import ctypes
import os
import re
import signal
import subprocess
import tempfile
import time
from pathlib import Path

_PR_SET_PDEATHSIG = 1


def child_dies_with_parent() -> None:
    """`preexec_fn` for subprocess: the child gets SIGKILL when its parent exits."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass


def run_lmp(deck: Path, cwd: Path, log: str, vars_: dict, env: dict | None = None, nocite: bool = False,
            exe: str = "lmp", args: tuple[str, ...] = ()) -> dict:
    """Runs `lmp -in deck` in `cwd` with `-var` for each of `vars_`, one OpenMP thread, as a child
    that dies with this process. Returns its wall time [s] and peak resident memory [MB] (the
    child's own rusage); raises RuntimeError with LAMMPS's last `ERROR` line on failure. `exe`
    runs another code with LAMMPS's command line (liggghts), `args` are added to it."""
    cmd = [exe, "-in", str(deck), "-log", log, "-screen", "none", *args] + (["-nocite"] if nocite else [])
    for k, v in vars_.items():
        cmd += ["-var", k, str(v)]
    with tempfile.TemporaryFile() as out:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, preexec_fn=child_dies_with_parent,
                             env=dict(os.environ, OMP_NUM_THREADS="1", **(env or {})))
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
