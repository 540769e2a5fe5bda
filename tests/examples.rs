//! The shipped models (`lammps-inputs/models/`) and the example decks (`lammps-inputs/examples/`):
//! every shipped model has its card, and the card is what `gnn-train describe` says of the model
//! file now (so that a model and its card cannot drift apart); every example deck and the Python
//! example run with the real lmp and plugin (shortened), the learned ones with a shipped model
//! taking learned forces.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn shipped_models() -> Vec<PathBuf> {
    let dir = root().join("lammps-inputs/models");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "gnn")).collect();
    v.sort();
    v
}

fn card_path(model: &Path) -> PathBuf {
    model.with_extension("card.json")
}

#[test]
fn every_shipped_model_has_the_card_that_describe_writes() {
    let models = shipped_models();
    assert!(models.iter().any(|m| m.file_name().unwrap() == "m0.gnn"), "m0 is shipped: {models:?}");
    let dir = scratch("shipped_cards");
    for m in &models {
        let shipped: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(card_path(m)).unwrap_or_else(|e| panic!("{}: no card: {e}", m.display()))).unwrap();
        let now = dir.join("card.json");
        let o = Command::new(env!("CARGO_BIN_EXE_gnn-train")).args(["describe", "--model", m.to_str().unwrap(), "--card", now.to_str().unwrap()]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let now: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&now).unwrap()).unwrap();
        if let Some(k) = now.as_object().unwrap().keys().find(|k| now[k.as_str()] != shipped[k.as_str()]) {
            panic!("{}: the card's {k} is {} where the model says {}", m.display(), shipped[k.as_str()], now[k.as_str()]);
        }
        assert_eq!(now, shipped, "{}", m.display());
        // what a card must tell a user
        for k in ["dataset_manifest_sha256", "trained_ranges", "timestep", "figures", "training_config", "model_file_sha256"] {
            assert!(!shipped[k].is_null(), "{}: the card has no {k}", m.display());
        }
        if shipped["kinematic"].is_null() {
            let rmse = shipped["figures"]["test_normal_rel_rmse"].as_f64().unwrap();
            assert!(rmse > 0.0 && rmse < 0.05, "{}: test normal-force relative RMSE {rmse}", m.display());
        } else {
            // a kinematic model (gnn-train predict): no fallback law, its NPMNCF figure on the test runs
            assert!(shipped["fallback_law"].is_null(), "{}: a kinematic model has no fallback law", m.display());
            let p = shipped["figures"]["test_npmncf_pearson"].as_f64().unwrap();
            assert!(p > 0.5 && p <= 1.0, "{}: test NPMNCF Pearson {p}", m.display());
        }
    }
}

/// The last thermo row of the deck's last run (Step Atoms KE height stress contacts fallback
/// inference) and the number of rows.
fn last_row(output: &str) -> (Vec<f64>, usize) {
    let (head, rows) = thermo(output);
    assert_eq!(head.first().map(String::as_str), Some("Step"), "{output}");
    (rows.last().unwrap().clone(), rows.len())
}

#[test]
fn the_pour_example_runs_with_a_shipped_model_and_with_none() {
    let dir = scratch("example_pour");
    let m0 = root().join("lammps-inputs/models/m0.gnn");
    let deck = root().join("lammps-inputs/examples/pour_compress.in");
    // shortened settling (20000 steps: the spheres have landed) and the full compression: its
    // middle loads the contacts as the training data did (kPa), its end (about 20 kPa) goes
    // beyond, where contacts leave the envelope and fall back
    let short = [("settle", "20000")];
    let learned = run_lammps(&dir, &deck, &[&short[..], &[("model", m0.to_str().unwrap())]].concat());
    assert!(learned.ok, "{}", learned.output);
    assert!(learned.output.contains("example: done, stress zz"), "{}", learned.output);
    let (row, n) = last_row(&learned.output);
    assert!(n > 3, "thermo rows");
    let rows = thermo(&learned.output).1;
    let least = rows.iter().map(|r| r[6]).fold(f64::INFINITY, f64::min);
    assert!(row[5] > 100.0 && least < 0.5, "the packing's contacts take learned forces during the compression: {} contacts at the end, least fallback fraction {least}", row[5]);
    assert!(row[7] > 0.0 && row[4] > 0.0, "inference time and a compressive stress: {row:?}");
    let none = run_lammps(&dir, &root().join("lammps-inputs/examples/pour_compress_none.in"), &short);
    assert!(none.ok, "{}", none.output);
    let (row_none, _) = last_row(&none.output);
    assert_eq!((row_none[6], row_none[7]), (0.0, 0.0), "pair gnn none: no fallback, no inference");
    assert!(row_none[5] > 100.0, "{row_none:?}");
    // both decks settle the pour with the analytic law and compress the same packing; the
    // learned run ends near the analytic one (2026-12-23: 21.0 against 20.6 kPa; before the
    // decks shared the settled packing, 2026-12-16: 23.1 against 20.6 kPa, and the hard switch
    // between learned and analytic forces, `blend 0 blend_floor 0`, gave 4.8 kPa)
    let rel = (row[4] - row_none[4]).abs() / row_none[4];
    assert!(rel < 0.25, "final stress zz {} against pair gnn none's {}: {rel:.3} relative", row[4], row_none[4]);
}

#[test]
fn the_2d_example_runs() {
    let dir = scratch("example_2d");
    let r = run_lammps(&dir, &root().join("lammps-inputs/examples/pour_compress_2d.in"), &[("settle", "20000"), ("compress", "4000")]);
    assert!(r.ok, "{}", r.output);
    let (row, _) = last_row(&r.output);
    assert!(row[5] > 100.0 && row[4] > 0.0, "{row:?}");
}

#[test]
fn the_python_example_runs_the_deck_through_the_wheels_module() {
    let m0 = root().join("lammps-inputs/models/m0.gnn");
    let o = Command::new(root().join(".venv/bin/python"))
        .arg(root().join("lammps-inputs/examples/from_python.py"))
        // the compression's first 70% at the deck's lid speed (strain 0.14 over 14000 steps):
        // it ends at a few kPa, within the stresses of the model's training data
        .args(["--model", m0.to_str().unwrap(), "--settle", "20000", "--compress", "14000", "--strain", "0.14"])
        .current_dir(scratch("example_python"))
        .env("OMP_NUM_THREADS", "1")
        .env_remove("LAMMPS_PLUGIN_PATH")
        .output()
        .unwrap();
    let out = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{out}");
    // "atoms 396, contacts 778, fallback 12 (step fraction 0.0154, cumulative ...), inference ... s"
    let line = out.lines().find(|l| l.starts_with("atoms ")).unwrap_or_else(|| panic!("{out}"));
    let nums: Vec<f64> = line.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-')).filter_map(|w| w.parse().ok()).collect();
    let (atoms, contacts, fraction) = (nums[0], nums[1], nums[3]);
    assert!(atoms > 300.0 && contacts > 100.0 && fraction < 0.5, "{line}");
    assert!(out.contains("stress zz"), "{out}");
}
