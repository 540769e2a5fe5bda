"""What the command lines share: argument types that refuse bad values while parsing (argparse
then names the argument: `argument --jobs: 0 is not a whole number >= 1`), checks of input files
and output folders before any work starts, and the last-resort handler that turns an unexpected
exception into one line and a non-zero exit instead of a traceback."""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from pathlib import Path


class ArgError(ValueError):
    """A command-line argument that cannot be used; the message names it."""


class Parser(argparse.ArgumentParser):
    """argparse's parser, except that the arguments it does not recognise are shown quoted as a
    shell would need them (`unrecognized arguments: ''` for an empty one, which argparse itself
    prints as nothing)."""

    def parse_args(self, args=None, namespace=None):
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            self.error("unrecognized arguments: " + " ".join(shlex.quote(a) for a in extra))
        return ns


class Once(argparse.Action):
    """argparse action: an option given twice is an error (the later value would silently replace
    the first, checked one)."""

    def __call__(self, parser, namespace, values, option_string=None):
        seen = f"_given_{self.dest}"
        if getattr(namespace, seen, False):
            raise argparse.ArgumentError(self, "given twice")
        setattr(namespace, seen, True)
        setattr(namespace, self.dest, values)


def path(text: str) -> Path:
    """argparse type: a path, not empty (an empty one would mean the current folder)."""
    if not text:
        raise argparse.ArgumentTypeError("'' is not a path")
    return Path(text)


def whole(low: int = 1):
    """argparse type: an integer >= low."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"{v} is not a whole number >= {low}")
        return v

    return parse


def number(low: float | None = None, high: float | None = None, open_low: bool = True, open_high: bool = True):
    """argparse type: a finite float in (low, high) (bounds open unless told)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        bad = not math.isfinite(v)
        if low is not None:
            bad |= v <= low if open_low else v < low
        if high is not None:
            bad |= v >= high if open_high else v > high
        if bad:
            lo = "(-inf" if low is None else f"{'(' if open_low else '['}{low:g}"
            hi = "inf)" if high is None else f"{high:g}{')' if open_high else ']'}"
            raise argparse.ArgumentTypeError(f"{text} is not a finite number in {lo}, {hi}")
        return v

    return parse


def input_file(flag: str, path: Path) -> Path:
    """An existing, readable regular file."""
    if not path.exists():
        raise ArgError(f"{flag} {path}: no such file")
    if not path.is_file():
        raise ArgError(f"{flag} {path}: not a regular file")
    if not os.access(path, os.R_OK):
        raise ArgError(f"{flag} {path}: not readable")
    return path


def input_folder(flag: str, path: Path) -> Path:
    """An existing folder."""
    if not path.exists():
        raise ArgError(f"{flag} {path}: no such folder")
    if not path.is_dir():
        raise ArgError(f"{flag} {path}: not a folder")
    return path


def output_folder(flag: str, path: Path) -> Path:
    """A folder to write into: an existing writable folder, or one that can be made (created
    here, with its parents). Refuses an existing file and places where no folder can be made."""
    if path.exists() and not path.is_dir():
        raise ArgError(f"{flag} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".write-test-{os.getpid()}"
        probe.touch()
        probe.unlink()
    except OSError as e:
        raise ArgError(f"{flag} {path}: cannot write a folder there: {e.strerror or e}") from None
    return path


def backstop(prog: str, main) -> int:
    """Runs `main()`; an exception that escaped every check becomes one line on stderr and exit
    1 (a backstop: the checks above are the mechanism, this only guarantees no traceback)."""
    try:
        return main()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except ArgError as e:
        print(f"{prog}: ERROR: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # noqa: BLE001 - the backstop itself
        print(f"{prog}: ERROR: unexpected {type(e).__name__}: {e}", file=sys.stderr)
        return 1
