"""Checks retrained models against the cards of the shipped ones (lammps-inputs/models/NAME.card.json,
written by `gnn-train describe --card`): the same training data (data-set manifest hash), the same
training configuration, and the same test and validation figures (a different data-set manifest
hash is noted: it also records the code version that generated or resumed the data), each within a relative
tolerance (default 1e-3: the four digits a card is read at; training runs the same arithmetic on
the same data with a fixed seed, so on one machine the figures agree exactly, and another CPU's
libtorch kernels may change the last digits).

    python -m gnndata.cards --shipped lammps-inputs/models --retrained build/models [--rel 1e-3]

Prints one row per figure; exits 1 when a model is missing, its data or configuration differs, or
a figure lies outside the tolerance.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from .cli import ArgError, Parser, backstop, number, path

ROOT = Path(__file__).resolve().parents[2]
GNN_TRAIN = ROOT / "target" / "release" / "gnn-train"


def describe(model: Path) -> dict:
    r = subprocess.run([str(GNN_TRAIN), "describe", "--model", str(model)], capture_output=True, text=True)
    if r.returncode != 0:
        raise ArgError(f"{model}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def compare(card: dict, now: dict, rel: float) -> list[str]:
    """The differences of a retrained model's description `now` from its shipped `card`."""
    bad = []
    # the manifest records the code version and plugin hash of the generating tree as well as the
    # runs, so a resumed data set under newer code has another hash with the same data: noted,
    # and the figures decide
    if card.get("dataset_manifest_sha256") != now.get("dataset_manifest_sha256"):
        print(f"cards:   note: data-set manifest differs (shipped {card.get('dataset_manifest_sha256', '')[:12]}, retrained {now.get('dataset_manifest_sha256', '')[:12]}): another code version or data")
    for k in ("training_config", "architecture", "dimension", "dtype"):
        if card.get(k) != now.get(k):
            bad.append(f"{k} differs: shipped {card.get(k)!r:.80}, retrained {now.get(k)!r:.80}")
    for k, v in sorted(card["figures"].items()):
        w = now["figures"].get(k)
        ok = w is not None and abs(w - v) <= rel * max(abs(v), 1e-300)
        print(f"cards:   {k:40s} shipped {v:<12.5g} retrained {w if w is None else format(w, '<12.5g')} {'ok' if ok else 'DIFFERS'}")
        if not ok:
            bad.append(f"{k}: shipped {v:.6g}, retrained {w}")
    return bad


def main(argv=None) -> int:
    ap = Parser(prog="gnndata.cards", description=__doc__.splitlines()[0])
    ap.add_argument("--shipped", type=path, default=ROOT / "lammps-inputs" / "models")
    ap.add_argument("--retrained", type=path, default=ROOT / "build" / "models")
    ap.add_argument("--rel", type=number(0.0, 1.0, open_low=False), default=1e-3, help="relative tolerance of a figure")
    a = ap.parse_args(argv)
    cards = sorted(a.shipped.glob("*.card.json"))
    if not cards:
        raise ArgError(f"--shipped {a.shipped}: no *.card.json")
    failed = 0
    for c in cards:
        name = c.name[: -len(".card.json")]
        model = a.retrained / f"{name}.gnn"
        print(f"cards: {name}: shipped {c}, retrained {model}")
        if not model.is_file():
            print(f"cards: {name}: MISSING retrained model {model}")
            failed += 1
            continue
        bad = compare(json.loads(c.read_text()), describe(model), a.rel)
        for b in bad:
            print(f"cards: {name}: {b}")
        print(f"cards: {name}: {'the same figures' if not bad else f'{len(bad)} differences'} (relative tolerance {a.rel:g})")
        failed += bool(bad)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(backstop("gnndata.cards", main))
