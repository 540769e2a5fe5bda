"""Child processes that cannot outlive their parent (Linux PR_SET_PDEATHSIG), so a killed
generator leaves no LAMMPS process writing into its folders."""

from __future__ import annotations

import ctypes
import signal

_PR_SET_PDEATHSIG = 1


def child_dies_with_parent() -> None:
    """`preexec_fn` for subprocess: the child gets SIGKILL when its parent exits."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass
