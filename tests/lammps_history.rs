//! The contact history stays with the right pairs through what decks do between runs (issue 19):
//! `reset_atoms id sort yes`, `delete_atoms` with `compress yes` (which renumbers every atom),
//! `write_restart` and `read_restart` (with the pair style restored from the file alone, or given
//! again). The deck `lammps-inputs/parity/in.history_ops` compresses a packing with tangential,
//! rolling and twisting history, applies the operation, and dumps the forces at `run 0` and the
//! state after 300 more steps of compression; `in.history_restart` continues from its restart
//! file in a new LAMMPS process.
//!
//! The reference is the continuous run, which pair gnn none and pair granular give identically
//! (checked here). pair granular itself does not survive these operations (LAMMPS 22 Jul 2025:
//! its forces at `run 0` after `reset_atoms id` differ from its own continuous run's by 74 times
//! the largest force; see README), so it cannot be the reference for them.

mod common;
use common::*;
use std::path::{Path, PathBuf};

const OPS: &str = "lammps-inputs/parity/in.history_ops";
const RESTART: &str = "lammps-inputs/parity/in.history_restart";

/// A dump frame with its rows ordered by position (wrapped into the box), so that frames of
/// renumbered atoms can be compared row by row; atom IDs are dropped.
fn by_position(path: &Path) -> Frame {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let lines: Vec<&str> = text.lines().collect();
    let b = lines.iter().position(|l| l.starts_with("ITEM: BOX BOUNDS")).expect("box");
    let bounds: Vec<(f64, f64)> = (1..=3)
        .map(|k| {
            let v: Vec<f64> = lines[b + k].split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        })
        .collect();
    let frame = read_dump(path).into_iter().next_back().expect("a frame").1;
    let x = frame.cols.iter().position(|c| c == "x").expect("x column");
    let mut rows: Vec<Vec<f64>> = frame
        .rows
        .into_iter()
        .map(|mut r| {
            for d in 0..3 {
                let (lo, hi) = bounds[d];
                r[x + d] = lo + (r[x + d] - lo).rem_euclid(hi - lo);
            }
            r
        })
        .collect();
    let key = |r: &Vec<f64>| [(r[x] * 1e6).round() as i64, (r[x + 1] * 1e6).round() as i64, (r[x + 2] * 1e6).round() as i64];
    rows.sort_by_key(key);
    for w in rows.windows(2) {
        assert_ne!(key(&w[0]), key(&w[1]), "two atoms at one position key in {}", path.display());
    }
    let id = frame.cols.iter().position(|c| c == "id").unwrap();
    for r in rows.iter_mut() {
        r[id] = 0.0;
    }
    Frame { cols: frame.cols, rows }
}

/// Runs in.history_ops with `style` and `op` in a directory of its own for test `test`; returns
/// the directory.
fn ops(test: &str, style: &str, op: &str) -> PathBuf {
    let dir = scratch(&format!("history_{test}_{}_{op}", style.replace(' ', "_")));
    let r = run_lammps(&dir, &root().join(OPS), &[("style", style), ("op", op), ("out", "run")]);
    assert!(r.ok, "{style} {op}: {:?}\n{}", error_line(&r.output), r.output);
    dir
}

/// Both dumps of two runs are equal, number for number, except the atom IDs.
fn assert_same_runs(what: &str, a: &Path, b: &Path, pa: &str, pb: &str) {
    for k in ["0", "1"] {
        let (fa, fb) = (by_position(&a.join(format!("{pa}.{k}.dump"))), by_position(&b.join(format!("{pb}.{k}.dump"))));
        assert_frames_equal(&format!("{what}: dump {k}"), &fa, &fb);
    }
}

/// The continuous run: pair gnn none equals pair granular.
#[test]
fn continuous_run_is_pair_granulars() {
    let (g, n) = (ops("cont", "granular", "none"), ops("cont", "gnn none", "none"));
    assert_same_runs("continuous run", &g, &n, "run", "run");
}

/// reset_atoms id sort yes and delete_atoms (compress yes) of nothing renumber every atom; the
/// forces at run 0 and the state 300 steps later equal the continuous run's, to the last bit.
/// With the per-atom records looked up by the current IDs instead of the IDs they were written
/// with, both fail (forces off by about the largest force).
#[test]
fn history_survives_renumbered_atoms() {
    let none = ops("renum", "gnn none", "none");
    for op in ["reset", "delete0"] {
        let d = ops("renum", "gnn none", op);
        assert_same_runs(op, &none, &d, "run", "run");
    }
    // atoms deleted: compress yes renumbers the rest, compress no keeps their IDs; pair granular
    // with compress no is the reference for the deletion itself
    let (yes, no, granular_no) = (ops("renum", "gnn none", "delete_yes"), ops("renum", "gnn none", "delete_no"), ops("renum", "granular", "delete_no"));
    assert_same_runs("delete_atoms compress no, pair granular", &granular_no, &no, "run", "run");
    assert_same_runs("delete_atoms compress yes", &no, &yes, "run", "run");
}

/// write_restart, then a new LAMMPS process that reads the file: the forces at run 0 and the
/// state after 300 more steps equal the continuous run's, with the pair style and coefficients
/// restored from the restart file alone or given again. Without the per-atom records in the
/// restart file (unpack_restart emptied), run 0's forces differ.
#[test]
fn restart_continues_the_run() {
    let none = ops("restart", "gnn none", "none");
    let written = ops("restart", "gnn none", "write");
    assert_same_runs("write_restart in the run", &none, &written, "run", "run");
    for respecify in ["no", "yes"] {
        let dir = scratch(&format!("history_restart_{respecify}"));
        let restart = written.join("run.restart");
        let r = run_lammps(&dir, &root().join(RESTART), &[("style", "gnn none"), ("restart", restart.to_str().unwrap()), ("respecify", respecify), ("out", "run")]);
        assert!(r.ok, "restart respecify {respecify}: {:?}\n{}", error_line(&r.output), r.output);
        assert!(r.output.contains("pair gnn: restored from the restart file"), "the pair style came from the file");
        assert_same_runs(&format!("read_restart, respecify {respecify}"), &none, &dir, "run", "run");
    }
}

/// Diameters growing by fix adapt during a compression (lammps-inputs/parity/in.adapt_grow): every
/// dumped value equals pair granular's, newton on and off. As LAMMPS's fix neigh/history, a pair
/// keeps its history at a re-neighbouring only if it touches with the positions and radii of the
/// build. Keeping it for every pair that had history instead made this fail (the thermo rows
/// parted between steps 20 and 30 of a first version of this deck).
#[test]
fn growing_radii_follow_pair_granular() {
    for newton in ["on", "off"] {
        let mut runs = Vec::new();
        for style in ["granular", "gnn none"] {
            let dir = scratch(&format!("history_adapt_{newton}_{}", style.replace(' ', "_")));
            let r = run_lammps(&dir, &root().join("lammps-inputs/parity/in.adapt_grow"), &[("style", style), ("newton", newton), ("out", "run")]);
            assert!(r.ok, "{style}: {:?}\n{}", error_line(&r.output), r.output);
            runs.push((read_dump(&dir.join("run.dump")), thermo(&r.output).1));
        }
        assert_eq!(runs[0].0.len(), 7, "frames every 100 steps");
        for (step, a) in &runs[0].0 {
            assert_frames_equal(&format!("newton {newton}, step {step}"), a, &runs[1].0[step]);
        }
        assert_eq!(runs[0].1, runs[1].1, "newton {newton}: thermo rows");
    }
}

/// A rotating drum of region walls (lammps-inputs/parity/in.drum: fix pour of a hertz/material
/// and a jkr + rolling sds + twisting marshall type, fix wall/gran/region side and floor, fix
/// balance, then delete_atoms of the spheres above half height, a lid, sideways gravity and a
/// rotating cylinder). pair gnn none equals pair granular without the deletion and with
/// `compress no`, on 1 rank and on 2; with `compress yes` (which renumbers the atoms) it equals its
/// own `compress no` run, where pair granular departs from it.
#[test]
fn rotating_drum_follows_pair_granular() {
    let deck = root().join("lammps-inputs/parity/in.drum");
    let run = |ranks: usize, style: &str, compress: &str| {
        let dir = scratch(&format!("history_drum{ranks}_{}_{compress}", style.replace(' ', "_")));
        let r = run_lammps_ranks(ranks, &dir, &deck, &[("style", style), ("compress", compress), ("out", "run")]);
        assert!(r.ok, "drum {style} {compress} on {ranks}: {:?}\n{}", error_line(&r.output), r.output);
        if compress != "skip" {
            assert!(r.output.contains("Deleted 273 atoms, new total = 727"), "the deletion happened:\n{}", r.output);
        }
        (dir, thermo(&r.output).1)
    };
    for (ranks, compress) in [(1, "skip"), (1, "no"), (2, "no")] {
        let (g, tg) = run(ranks, "granular", compress);
        let (n, tn) = run(ranks, "gnn none", compress);
        assert_eq!(tg, tn, "drum on {ranks} ranks, compress {compress}: thermo rows");
        let (fg, fn_) = (read_dump(&g.join("run.dump")), read_dump(&n.join("run.dump")));
        let (a, b) = (fg.values().next().unwrap(), fn_.values().next().unwrap());
        assert_frames_equal(&format!("drum on {ranks} ranks, compress {compress}: final state"), a, b);
    }
    // the final dumps, number for number, except the atom IDs (compress yes renumbers them)
    let (no, _) = run(1, "gnn none", "no");
    let (yes, _) = run(1, "gnn none", "yes");
    let (fno, fyes) = (by_position(&no.join("run.dump")), by_position(&yes.join("run.dump")));
    assert_frames_equal("drum, delete_atoms compress yes against no", &fno, &fyes);
}
