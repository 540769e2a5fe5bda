//! The command lines (`scripts/generate`, `scripts/report`, `gnn-train`) check every argument
//! before they start work: a bad argument ends within seconds, with a non-zero exit and a message
//! that names it, never a traceback. `tests/fuzz_inputs.rs` has the random-argument property.

mod common;
use common::*;
use std::process::Command;
use std::time::Duration;

/// Time a refused command may take (it starts no LAMMPS run and no training).
const LIMIT: Duration = Duration::from_secs(30);

fn generate(args: &[&str]) -> Bounded {
    run_bounded(Command::new(root().join("scripts/generate")).args(args), LIMIT)
}

fn sweep() -> String {
    root().join("tests/data/tiny_sweep.toml").display().to_string()
}

/// Refused within the limit, exit code `code`, the message contains `msg`, no traceback.
fn refused(b: &Bounded, code: i32, msg: &str, what: &str) {
    assert!(!b.timed_out, "{what}: still running after {LIMIT:?} (killed):\n{}", b.output);
    assert_eq!(b.code, Some(code), "{what}:\n{}", b.output);
    assert!(b.output.contains(msg), "{what}: expected '{msg}' in:\n{}", b.output);
    assert!(!b.output.contains("Traceback") && !b.output.contains("panicked"), "{what}:\n{}", b.output);
}

#[test]
fn generate_refuses_a_job_count_below_one() {
    for jobs in ["0", "-1"] {
        let out = scratch(&format!("cli_jobs_{jobs}"));
        let b = generate(&[&sweep(), "--out", out.join("d").to_str().unwrap(), "--jobs", jobs]);
        refused(&b, 2, &format!("argument --jobs: {jobs} is not a whole number >= 1"), &format!("--jobs {jobs}"));
        assert!(!out.join("d").exists(), "--jobs {jobs}: refused before anything was made");
    }
}

#[test]
fn generate_refuses_output_folders_it_cannot_use() {
    let dir = scratch("cli_out");
    let file = dir.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let f = file.to_str().unwrap();
    let cases: Vec<(Vec<&str>, String)> = vec![
        (vec!["--out", "/proc/x"], "--out /proc/x: cannot write a folder there".into()),
        (vec!["--out", f], format!("--out {f}: exists and is not a folder")),
        (vec!["--out", f, "--verify"], format!("--out {f}: not a folder")),
        (vec!["--out", dir.to_str().unwrap(), "--verify"], format!("--verify: no manifest.json in {}", dir.display())),
    ];
    for (args, msg) in cases {
        let mut a = vec![sweep()];
        a.extend(args.iter().map(|s| s.to_string()));
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        refused(&generate(&a), 2, &msg, &format!("{args:?}"));
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x", "the file given as --out is untouched");
}

#[test]
fn generate_refuses_a_bad_kefrac_before_any_lammps_run() {
    let dir = scratch("cli_kefrac");
    for (k, v) in [("negative", "-1.0"), ("zero", "0.0"), ("one", "1.0")] {
        let f = dir.join(format!("{k}.toml"));
        std::fs::write(&f, format!("name = \"x\"\n[defaults]\nn = 100\n[[runs]]\nseed = 1\nkefrac = {v}\n")).unwrap();
        let out = dir.join(format!("out_{k}"));
        let b = generate(&[f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        refused(&b, 2, &format!("runs[0]: kefrac = {v} must be in (0, 1)"), &format!("kefrac {v}"));
        assert!(!out.exists(), "kefrac {v}: no LAMMPS process started");
    }
}

#[test]
fn generate_refuses_an_unknown_size_distribution_before_any_lammps_run() {
    let dir = scratch("cli_dist");
    let f = dir.join("dist.toml");
    std::fs::write(&f, "name = \"x\"\n[defaults]\nn = 100\n[[runs]]\nseed = 1\ndist = \"trimodal\"\n").unwrap();
    let out = dir.join("out");
    let b = generate(&[f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    refused(&b, 2, "runs[0]: dist = 'trimodal' is not one of uniform, bimodal", "dist trimodal");
    assert!(!out.exists(), "no LAMMPS process started");
}

#[test]
fn report_refuses_a_missing_model_file_naming_it() {
    let dir = scratch("cli_report");
    let a = dir.join("a.gnn");
    std::fs::write(&a, "not looked at: the typo is refused first").unwrap();
    let typo = dir.join("typo.gnn");
    let out = dir.join("report");
    let b = run_bounded(
        Command::new(root().join("scripts/report")).args(["--models", a.to_str().unwrap(), typo.to_str().unwrap(), "--out", out.to_str().unwrap()]),
        LIMIT,
    );
    refused(&b, 2, &format!("--models {}: no such file", typo.display()), "--models a.gnn typo.gnn");
    assert!(!out.exists(), "refused before any run");
}

#[cfg(feature = "train")]
fn gnn_train(args: &[&str]) -> Bounded {
    run_bounded(Command::new(env!("CARGO_BIN_EXE_gnn-train")).args(args), LIMIT)
}

#[cfg(feature = "train")]
#[test]
fn gnn_train_without_arguments_prints_its_usage() {
    let b = gnn_train(&[]);
    refused(&b, 2, "gnn-train: ERROR: no command given", "no arguments");
    let help = gnn_train(&["--help"]);
    assert_eq!(help.code, Some(0), "{}", help.output);
    // every subcommand and the options that its source reads
    let src = std::fs::read_to_string(root().join("src/bin/gnn_train.rs")).unwrap();
    for cmd in ["train", "eval", "calibrate", "bench"] {
        assert!(b.output.contains(&format!("gnn-train {cmd} ")), "usage lists {cmd}:\n{}", b.output);
        assert!(src.contains(&format!("\"{cmd}\" =>")), "{cmd} is a command of the source");
    }
    let read: std::collections::BTreeSet<&str> = src.match_indices("args, \"--").map(|(k, _)| {
        let rest = &src[k + 7..];
        &rest[..rest.find('"').unwrap()]
    }).collect();
    assert!(read.len() >= 9, "{read:?}");
    for flag in read {
        assert!(b.output.contains(&format!("      {flag} ")), "the usage explains {flag}:\n{}", b.output);
    }
    assert!(help.output.trim() == b.output.trim_start_matches("gnn-train: ERROR: no command given").trim(), "--help prints the same usage");
}

#[cfg(feature = "train")]
#[test]
fn gnn_train_refuses_bad_arguments_naming_them() {
    let dir = scratch("cli_gnn_train");
    let file = dir.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let ds = dir.join("ds"); // looks like a data set to the argument checks
    std::fs::create_dir_all(&ds).unwrap();
    std::fs::write(ds.join("manifest.json"), "{}").unwrap();
    let (d, f, ds) = (dir.to_str().unwrap(), file.to_str().unwrap(), ds.to_str().unwrap());
    let cases: Vec<(Vec<&str>, String)> = vec![
        (vec!["frobnicate"], "unknown command \"frobnicate\"".into()),
        (vec!["train", "--data", "/nonexistent", "--config", f, "--out", "m.gnn"], "train: --data /nonexistent: no such folder".into()),
        (vec!["train", "--data", d, "--config", f, "--out", "m.gnn"], format!("train: --data {d}: no manifest.json")),
        (vec!["train", "--config", f], "train: missing --data DIR".into()),
        (vec!["train", "--data"], "train: --data needs a value".into()),
        (vec!["eval", "--model", f, "--colour", "red"], "eval: unknown option \"--colour\"".into()),
        (vec!["eval", "--model", f, "--run", f, "--split", "val"], "eval: --split goes with --data".into()),
        (vec!["eval", "--model", f, "--run", f, "--out", f], format!("eval: --out {f}: exists and is not a folder")),
        (vec!["bench", "--model", f, "--data", ds, "--runs", "0"], "bench: --runs 0: not a whole number >= 1".into()),
        (vec!["calibrate", "--model", f, "--model", f], "calibrate: --model given twice".into()),
        (vec!["calibrate", "--model", "/nonexistent.gnn", "--data", ds], "calibrate: --model /nonexistent.gnn: no such file".into()),
    ];
    for (args, msg) in cases {
        refused(&gnn_train(&args), 2, &msg, &format!("{args:?}"));
    }
}

#[test]
fn timestep_report_refuses_bad_implicit_arguments_naming_them() {
    let dir = scratch("cli_timestep_report");
    let out = dir.join("report");
    let run = |args: &[&str]| run_bounded(Command::new(root().join("scripts/timestep_report")).args(args).arg("--out").arg(&out), LIMIT);
    refused(&run(&["--implicit", "3,0"]), 2, "every fraction of T_R must be in (0, 100)", "--implicit 3,0");
    refused(&run(&["--implicit-tol", "-1"]), 2, "argument --implicit-tol: -1 is not a finite number in (0, inf)", "--implicit-tol -1");
    refused(&run(&["--implicit-filter", "0,-3"]), 2, "every implicit_filter value must be finite and >= 0", "--implicit-filter 0,-3");
    refused(&run(&["--implicit-filter", "3,x"]), 2, "is not a comma-separated list of numbers", "--implicit-filter 3,x");
    refused(&run(&["--implicit-friction", "-1"]), 2, "argument --implicit-friction: -1 is not a finite number in [0, inf)", "--implicit-friction -1");
    let typo = dir.join("typo.gnn");
    refused(&run(&["--implicit-models", typo.to_str().unwrap()]), 2, &format!("--implicit-models {}: no such file", typo.display()), "--implicit-models typo.gnn");
    assert!(!out.exists(), "refused before any run");
}

/// Every sweep file the repository ships loads and validates (no LAMMPS run), and the coverage
/// sweeps (`coverage`, and `coverage_fast`, the shipped m0_coverage's data) span what issue 18
/// asks of the learned model's data: confining pressures over at least two decades, e from 0.3
/// to 0.95, mu from 0.1 to 1, more than one Poisson ratio, size ratios from 1 to 3, and uniform
/// as well as bimodal packings.
#[test]
fn every_shipped_sweep_loads_and_the_coverage_sweep_spans_issue_18s_ranges() {
    let code = r#"
import glob, json, sys
from gnndata import sweep
spans = {}
for f in sorted(glob.glob("lammps-inputs/sweeps/*.toml")):
    s = sweep.load(f)
    assert s.runs, f
    if s.name.startswith("coverage"):
        r = s.runs
        span = {k: [min(p[k] for p in r), max(p[k] for p in r)] for k in ("pE", "e", "mu", "nu")}
        span["ratio"] = [min(p["rmax"] / p["rmin"] for p in r), max(p["rmax"] / p["rmin"] for p in r)]
        span["dists"] = sorted({p["dist"] for p in r})
        spans[s.name] = span
print(json.dumps(spans))
"#;
    let out = Command::new(root().join(".venv/bin/python")).args(["-c", code]).env("PYTHONPATH", root().join("scripts")).current_dir(root()).output().unwrap();
    let (text, err) = (String::from_utf8_lossy(&out.stdout).to_string(), String::from_utf8_lossy(&out.stderr).to_string());
    assert!(out.status.success(), "a shipped sweep does not load:\n{text}{err}");
    let spans: serde_json::Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}{err}"));
    let names: Vec<&String> = spans.as_object().unwrap().keys().collect();
    assert_eq!(names, ["coverage", "coverage_fast"], "the coverage sweeps");
    for (name, span) in spans.as_object().unwrap() {
        coverage_spans_issue_18s_ranges(name, span);
    }
}

fn coverage_spans_issue_18s_ranges(name: &str, span: &serde_json::Value) {
    let r = |k: &str| (span[k][0].as_f64().unwrap(), span[k][1].as_f64().unwrap());
    let (p0, p1) = r("pE");
    assert!(p1 / p0 >= 100.0 * (1.0 - 1e-12), "{name}: pressures {p0:e} to {p1:e}: less than two decades");
    let (e0, e1) = r("e");
    assert!(e0 <= 0.3 && e1 >= 0.95, "{name}: e from {e0} to {e1}");
    let (m0, m1) = r("mu");
    assert!(m0 <= 0.1 && m1 >= 1.0, "{name}: mu from {m0} to {m1}");
    let (n0, n1) = r("nu");
    assert!(n1 > n0, "{name}: one Poisson ratio only ({n0})");
    let (q0, q1) = r("ratio");
    assert!((q0 - 1.0).abs() < 1e-12 && q1 >= 3.0 - 1e-12, "{name}: size ratios from {q0} to {q1}");
    assert_eq!(span["dists"], serde_json::json!(["bimodal", "uniform"]), "{name}: size distributions");
}

#[test]
fn pressures_refuses_bad_scene_coefficients_naming_them() {
    let dir = scratch("cli_pressures");
    let out = dir.join("p");
    for (args, msg) in [
        (["--nu", "0.5"], "--nu 0.5: Poisson's ratio must lie in (-1, 0.5)"),
        (["--e", "1.5"], "--e 1.5: the restitution coefficient must lie in (0, 1]"),
        (["--mu", "-1"], "--mu -1.0: the friction coefficient must be finite and positive"),
    ] {
        let b = run_bounded(
            Command::new(root().join(".venv/bin/python"))
                .args(["-m", "gnndata.pressures", "--model", "lammps-inputs/models/m0.gnn", "--out", out.to_str().unwrap()])
                .args(args)
                .env("PYTHONPATH", root().join("scripts"))
                .current_dir(root()),
            LIMIT,
        );
        refused(&b, 2, msg, &format!("{args:?}"));
        assert!(!out.exists(), "{args:?}: refused before any run");
    }
}
