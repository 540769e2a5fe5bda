//! Helpers for tests that run the real LAMMPS of the pip wheel (`.venv/bin/lmp`, installed by
//! scripts/setup.sh) with the real plugin (`build/plugin/gnnplugin.so`).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn lmp() -> PathBuf {
    let p = root().join(".venv/bin/lmp");
    assert!(p.exists(), "{} missing: run scripts/setup.sh first", p.display());
    p
}

pub fn plugin_dir() -> PathBuf {
    let p = root().join("build/plugin");
    assert!(p.join("gnnplugin.so").exists(), "plugin missing in {}: run scripts/setup.sh", p.display());
    p
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join("target/lammps-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub struct LammpsRun {
    pub ok: bool,
    /// Screen output (stdout + stderr).
    pub output: String,
}

/// Runs `lmp -in deck` in `dir` with `-var name value` pairs, the plugin on LAMMPS_PLUGIN_PATH.
pub fn run_lammps(dir: &Path, deck: &Path, vars: &[(&str, &str)]) -> LammpsRun {
    run_lammps_ranks(1, dir, deck, vars)
}

/// As [`run_lammps`], on `ranks` MPI ranks (the wheel's mpirun) when `ranks > 1`.
pub fn run_lammps_ranks(ranks: usize, dir: &Path, deck: &Path, vars: &[(&str, &str)]) -> LammpsRun {
    let mut cmd = if ranks > 1 {
        let mut c = Command::new(root().join(".venv/bin/mpirun"));
        c.arg("-np").arg(ranks.to_string()).arg(lmp());
        c
    } else {
        Command::new(lmp())
    };
    cmd.current_dir(dir).arg("-in").arg(deck).arg("-log").arg("log.lammps").arg("-nocite");
    for (k, v) in vars {
        cmd.arg("-var").arg(k).arg(v);
    }
    cmd.env("LAMMPS_PLUGIN_PATH", plugin_dir()).env("OMP_NUM_THREADS", "1");
    let out = cmd.output().expect("lmp runs");
    let mut output = String::from_utf8_lossy(&out.stdout).into_owned();
    output.push_str(&String::from_utf8_lossy(&out.stderr));
    LammpsRun { ok: out.status.success(), output }
}

/// Writes `text` as a deck in `dir` and runs it.
pub fn run_deck_text(dir: &Path, text: &str, vars: &[(&str, &str)]) -> LammpsRun {
    let deck = dir.join("in.test");
    std::fs::write(&deck, text).unwrap();
    run_lammps(dir, &deck, vars)
}

/// One frame of a LAMMPS custom dump: column names and rows (sorted by id in our decks).
pub struct Frame {
    pub cols: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Frame {
    pub fn col(&self, name: &str) -> Vec<f64> {
        let k = self.cols.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[k]).collect()
    }
}

/// Reads every frame of a text custom dump, keyed by timestep.
pub fn read_dump(path: &Path) -> BTreeMap<i64, Frame> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = BTreeMap::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].starts_with("ITEM: TIMESTEP") {
            let step: i64 = lines[i + 1].trim().parse().unwrap();
            let n: usize = lines[i + 3].trim().parse().unwrap();
            let cols: Vec<String> = lines[i + 8].split_whitespace().skip(2).map(String::from).collect();
            let rows = lines[i + 9..i + 9 + n]
                .iter()
                .map(|l| l.split_whitespace().map(|x| x.parse::<f64>().unwrap()).collect())
                .collect();
            frames.insert(step, Frame { cols, rows });
            i += 9 + n;
        } else {
            i += 1;
        }
    }
    frames
}

/// Thermo rows (all numeric columns) of a log: (header, rows).
pub fn thermo(output: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut header = Vec::new();
    let mut rows = Vec::new();
    let mut inside = false;
    for line in output.lines() {
        let t = line.trim();
        if t.starts_with("Step ") {
            header = t.split_whitespace().map(String::from).collect();
            inside = true;
            continue;
        }
        if inside {
            let vals: Option<Vec<f64>> = t.split_whitespace().map(|x| x.parse::<f64>().ok()).collect();
            match vals {
                Some(v) if v.len() == header.len() && !v.is_empty() => rows.push(v),
                _ => inside = false,
            }
        }
    }
    (header, rows)
}

/// The LAMMPS `ERROR:` line of an output, if any.
pub fn error_line(output: &str) -> Option<String> {
    output.lines().find(|l| l.starts_with("ERROR")).map(String::from)
}
