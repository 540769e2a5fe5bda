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
