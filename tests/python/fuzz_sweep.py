"""Mutates the shipped sweep files at random and reads each mutant with gnndata.sweep.load: a
mutant is either a valid sweep or refused with a SweepError whose message starts with the
file's path (never another exception, never a message that does not say which file).

    python tests/python/fuzz_sweep.py SCRATCH_DIR CASES SEED

Prints the counts; exits 1 with the first offending mutant's text and traceback.
"""

import random
import sys
import traceback
from pathlib import Path

from gnndata import sweep

ROOT = Path(__file__).resolve().parents[2]
SWEEPS = sorted((ROOT / "lammps-inputs" / "sweeps").glob("*.toml"))
# values no key takes, or takes only in some places
VALUES = ["0", "-1", "1e999", "nan", "inf", "-inf", '""', '"x"', "true", "[]", "[1, 2]", "{}", "{a = 1}",
          "3.5", "1500", "0.5", "1e-9", '"hertz_cr"', '"coverage.toml"', '"self.toml"', "[[1]]"]
KEYS = ["seed", "n", "dim", "E", "nu", "e", "mu", "rate", "strain", "pE", "rmin", "rmax", "model", "K",
        "wlen", "tlen", "tstride", "frobnicate", "extends", "name"]


def mutate(text: str, rng: random.Random) -> str:
    lines = text.splitlines()
    for _ in range(rng.randint(1, 3)):
        k = rng.randrange(len(lines) + 1)
        op = rng.randrange(7)
        if op == 6:  # a top-level key, before every table
            lines.insert(0, f"{rng.choice(['extends', 'name', 'grid', 'runs'])} = {rng.choice(VALUES)}")
        elif op == 0 and lines:  # drop a line
            del lines[min(k, len(lines) - 1)]
        elif op == 1 and lines:  # repeat a line (a key twice, a table twice)
            lines.insert(k, lines[min(k, len(lines) - 1)])
        elif op == 2:  # a key with a value
            lines.insert(k, f"{rng.choice(KEYS)} = {rng.choice(VALUES)}")
        elif op == 3 and lines:  # another value for an existing key
            j = min(k, len(lines) - 1)
            if "=" in lines[j]:
                lines[j] = lines[j].split("=")[0] + "= " + rng.choice(VALUES)
        elif op == 4:  # a table header
            lines.insert(k, rng.choice(["[[runs]]", "[defaults]", "[grid]", "[runs]", "[[grid]]", "[x]"]))
        elif lines:  # cut the text short
            lines = lines[:k]
    return "\n".join(lines) + "\n"


def main() -> int:
    scratch, cases, seed = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    scratch.mkdir(parents=True, exist_ok=True)
    # the sweeps a mutant may extend: copies of the shipped ones beside it
    for s in SWEEPS:
        (scratch / s.name).write_text(s.read_text())
    rng = random.Random(seed)
    valid = refused = 0
    for case in range(cases):
        src = rng.choice(SWEEPS)
        text = mutate(src.read_text(), rng)
        path = scratch / "self.toml"
        path.write_text(text)
        try:
            sweep.load(path)
            valid += 1
        except sweep.SweepError as e:
            if not str(e).startswith(str(path)) and not str(e).startswith(str(scratch)):
                print(f"case {case} (from {src.name}): the message does not name the file: {e}\n--- mutant ---\n{text}")
                return 1
            refused += 1
        except RecursionError:
            print(f"case {case} (from {src.name}): RecursionError\n--- mutant ---\n{text}")
            return 1
        except Exception:
            print(f"case {case} (from {src.name}): not a SweepError:\n{traceback.format_exc()}--- mutant ---\n{text}")
            return 1
    print(f"fuzz_sweep: {cases} mutants: {valid} valid, {refused} refused with a message naming the file")
    return 0


if __name__ == "__main__":
    sys.exit(main())
