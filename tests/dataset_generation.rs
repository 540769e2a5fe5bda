//! Training-data generation with the real LAMMPS: `scripts/generate` on a tiny sweep
//! (tests/data/tiny_sweep.toml), run twice (the second does nothing), killed half-way with
//! SIGKILL (no LAMMPS process outlives it) and resumed (complete, checksums verify), a run file
//! changed after generation made again, a second sweep merged into the manifest, a truncated
//! manifest refused, bad sweep files refused before any LAMMPS process, a sweep extending
//! another (its runs first, under their names; cycles refused); the data set
//! read back in Rust and checked against physics and against the raw LAMMPS dumps: contact forces
//! sum to the per-atom forces, second differences of positions give force/mass.

mod common;
use common::*;
use lammps_gnn::dataset::RunData;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn generate(args: &[&str]) -> Output {
    Command::new(root().join("scripts/generate")).args(args).output().expect("scripts/generate runs")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn sweep() -> String {
    root().join("tests/data/tiny_sweep.toml").display().to_string()
}

/// The tiny data set, generated once per test binary.
fn tiny() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let out = scratch("dataset_tiny");
        let o = generate(&[&sweep(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "generate failed:\n{}", text(&o));
        out
    })
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

fn run_dirs(out: &Path) -> Vec<PathBuf> {
    let m = manifest(out);
    let mut v: Vec<PathBuf> = m["runs"].as_object().unwrap().keys().map(|k| out.join("runs").join(k)).collect();
    v.sort();
    v
}

#[test]
fn second_generate_does_nothing_and_checksums_verify() {
    let out = tiny();
    let m = manifest(out);
    assert_eq!(m["planned"].as_array().unwrap().len(), 4);
    assert_eq!(m["runs"].as_object().unwrap().len(), 4, "all runs recorded");
    assert!(m["lammps_version"].as_str().unwrap().contains("22 Jul 2025"), "{}", m["lammps_version"]);
    for k in ["pack.in", "compress.in", "models.in"] {
        assert_eq!(m["decks_sha256"][k].as_str().unwrap().len(), 64, "deck hash of {k}");
    }
    let before: Vec<_> = run_dirs(out).iter().map(|d| std::fs::metadata(d.join("run.safetensors")).unwrap().modified().unwrap()).collect();
    let o = generate(&[&sweep(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("nothing to do: all 4 runs"), "{}", text(&o));
    let after: Vec<_> = run_dirs(out).iter().map(|d| std::fs::metadata(d.join("run.safetensors")).unwrap().modified().unwrap()).collect();
    assert_eq!(before, after, "finished runs untouched");
    let v = generate(&[&sweep(), "--out", out.to_str().unwrap(), "--verify"]);
    assert!(v.status.success() && text(&v).contains("OK"), "{}", text(&v));
}

#[test]
fn verify_detects_a_changed_file() {
    // a copy of the tiny set, one byte of one file changed
    let src = tiny();
    let out = scratch("dataset_corrupt");
    let o = Command::new("cp").arg("-a").arg(format!("{}/.", src.display())).arg(&out).status().unwrap();
    assert!(o.success());
    let f = run_dirs(&out)[0].join("run.series");
    let mut bytes = std::fs::read(&f).unwrap();
    let k = bytes.len() - 3;
    bytes[k] = if bytes[k] == b'1' { b'2' } else { b'1' };
    std::fs::write(&f, bytes).unwrap();
    let v = generate(&[&sweep(), "--out", out.to_str().unwrap(), "--verify"]);
    assert!(!v.status.success(), "{}", text(&v));
    assert!(text(&v).contains("CHECKSUM MISMATCH") && text(&v).contains("run.series"), "{}", text(&v));
}

#[test]
fn a_run_made_with_other_decks_is_kept_aside_and_made_again() {
    let src = tiny();
    let out = scratch("dataset_stale");
    assert!(Command::new("cp").arg("-a").arg(format!("{}/.", src.display())).arg(&out).status().unwrap().success());
    let mut m = manifest(&out);
    let name = m["planned"][0].as_str().unwrap().to_string();
    m["runs"][&name]["decks_sha256"]["compress.in"] = serde_json::json!("0".repeat(64));
    std::fs::write(out.join("manifest.json"), serde_json::to_string(&m).unwrap()).unwrap();
    let o = generate(&[&sweep(), "--out", out.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains(&format!("run {name} was made with other decks: moved to {name}.stale-")), "{t}");
    assert!(t.contains("1 of 4 runs to do (3 finished)"), "{t}");
    let kept = std::fs::read_dir(out.join("runs")).unwrap().flatten().any(|e| e.file_name().to_string_lossy().starts_with(&format!("{name}.stale-")));
    assert!(kept, "the stale run is kept, not deleted");
    assert_eq!(manifest(&out)["runs"][&name]["decks_sha256"], manifest(&out)["decks_sha256"]);
}

#[test]
fn killed_half_way_then_resumed_gives_the_complete_data_set() {
    let out = scratch("dataset_killed");
    let mut child = Command::new(root().join("scripts/generate"))
        .args([&sweep(), "--out", out.to_str().unwrap(), "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // wait until the first run is finished and LAMMPS compresses the second (seconds of work
    // left), then kill the generator
    let t0 = Instant::now();
    let partial = loop {
        std::thread::sleep(Duration::from_millis(20));
        let done = out.join("manifest.json").exists() && manifest(&out)["runs"].as_object().map_or(0, |r| r.len()) >= 1;
        // the LAMMPS binary itself (not a wrapper script around it) compressing
        let binary = |pid: u32| std::fs::read_link(format!("/proc/{pid}/exe")).is_ok_and(|e| e.file_name().is_some_and(|n| n == "lmp"));
        let compressing = processes_working_in(&out.join("runs")).into_iter().find(|(pid, cmd)| binary(*pid) && cmd.contains("compress.in"));
        if let (true, Some((pid, _))) = (done, compressing) {
            break std::fs::read_link(format!("/proc/{pid}/cwd")).unwrap();
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "generator made no progress");
        assert!(child.try_wait().unwrap().is_none(), "generator ended before it could be killed");
    };
    child.kill().unwrap(); // SIGKILL: no clean-up; every child dies with its parent (PDEATHSIG)
    child.wait().unwrap();
    // the death signal reaches the LAMMPS binary itself within moments (a LAMMPS run of the tiny
    // sweep lasts seconds: an orphan would still be there)
    let t_kill = Instant::now();
    let mut left = processes_working_in(&out);
    while !left.is_empty() && t_kill.elapsed() < Duration::from_millis(1000) {
        std::thread::sleep(Duration::from_millis(50));
        left = processes_working_in(&out);
    }
    for (pid, _) in &left {
        let _ = Command::new("kill").args(["-s", "KILL", "--", &pid.to_string()]).status(); // do not leave them running
    }
    assert!(left.is_empty(), "processes outlived the killed generator: {left:?}");
    // and none of them went on writing: the compression's log never reaches LAMMPS's last line
    std::thread::sleep(Duration::from_secs(2));
    let log = std::fs::read_to_string(partial.join("run.log")).unwrap_or_default();
    assert!(!log.contains("Total wall time"), "LAMMPS finished the run in {} after the generator was killed", partial.display());
    let m = manifest(&out);
    let finished = m["runs"].as_object().unwrap().len();
    assert!((1..4).contains(&finished), "killed half-way: {finished} runs finished");

    let o = generate(&[&sweep(), "--out", out.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("removing interrupted run"), "{t}");
    assert!(t.contains(&format!("{} of 4 runs to do ({finished} finished)", 4 - finished)), "{t}");
    assert_eq!(manifest(&out)["runs"].as_object().unwrap().len(), 4);
    let v = generate(&[&sweep(), "--out", out.to_str().unwrap(), "--verify"]);
    assert!(v.status.success() && text(&v).contains("verified") && text(&v).contains("OK"), "{}", text(&v));
    let leftovers: Vec<_> = std::fs::read_dir(out.join("runs")).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".partial")).collect();
    assert!(leftovers.is_empty(), "no partial runs left");
}

fn bad_sweep(name: &str, body: &str) -> (Output, PathBuf) {
    let dir = scratch(&format!("bad_sweep_{name}"));
    let f = dir.join("sweep.toml");
    std::fs::write(&f, body).unwrap();
    let out = dir.join("out");
    (generate(&[f.to_str().unwrap(), "--out", out.to_str().unwrap()]), out)
}

#[test]
fn bad_sweep_files_are_refused_before_any_lammps_process() {
    let cases = [
        ("unknown_key", "name = \"x\"\n[defaults]\nn = 100\n[[runs]]\nseed = 1\n[[runs]]\nradius = 1e-3\n", "runs[1]: unknown key 'radius'"),
        ("negative_radius", "name = \"x\"\n[[runs]]\nseed = 1\nrmin = -0.4e-3\n", "runs[0]: rmin = -0.0004 must be positive and finite"),
        (
            "inverting_strain",
            "name = \"x\"\n[grid]\nseed = [1, 2]\nstrain = [0.02, 1.5]\n",
            "grid(seed[0], strain[1]): strain rate 1.0 /s to strain 1.5 would invert the box",
        ),
        ("bad_toml", "name = \"x\"\n[defaults\n", "not a valid TOML file"),
        ("wrong_type", "[defaults]\nn = \"many\"\n", "defaults: n = 'many' must be of type int"),
    ];
    for (name, body, msg) in cases {
        let (o, out) = bad_sweep(name, body);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {t}");
        assert!(t.contains("ERROR: bad sweep file") && t.contains(msg), "{name}: expected '{msg}' in:\n{t}");
        assert!(!out.exists(), "{name}: nothing was created (no LAMMPS process started)");
    }
}

/// A sweep that `extends` another lists the other's runs first under the same folder names (so a
/// data set of the other is a finished part of it), starts its own runs from the other's
/// `[defaults]` updated by its own, and records a change of the extended file in its sha256. A
/// cycle, a missing file, a bad run in the extended file and an `extends` that is not a path are
/// refused, each message naming the file at fault.
#[test]
fn a_sweep_extending_another_keeps_its_runs_and_names_and_refuses_cycles() {
    let dir = scratch("sweep_extends");
    let write = |name: &str, body: &str| std::fs::write(dir.join(name), body).unwrap();
    write("base.toml", "name = \"base\"\n[defaults]\nn = 200\npE = 2e-4\n[[runs]]\nseed = 1\n[[runs]]\nseed = 2\nmu = 0.0\nmodel = \"hooke_lh\"\n");
    write("ext.toml", "name = \"ext\"\nextends = \"base.toml\"\n[defaults]\nn = 300\n[[runs]]\nseed = 3\n");
    let code = r#"
import json, sys
from gnndata import sweep
b, x = sweep.load(sys.argv[1] + "/base.toml"), sweep.load(sys.argv[1] + "/ext.toml")
print(json.dumps({"base": [n for n, _ in b.named_runs()], "ext": [n for n, _ in x.named_runs()],
                  "new": x.runs[2], "sha": [b.sha256, x.sha256], "sources": [str(p) for p in x.sources], "texts": x.texts}))
"#;
    let load = || {
        let o = Command::new(root().join(".venv/bin/python")).args(["-c", code, dir.to_str().unwrap()]).env("PYTHONPATH", root().join("scripts")).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_str::<serde_json::Value>(String::from_utf8_lossy(&o.stdout).trim()).unwrap()
    };
    let v = load();
    let (base, ext) = (v["base"].as_array().unwrap(), v["ext"].as_array().unwrap());
    assert_eq!(ext.len(), 3, "{v}");
    assert_eq!(&ext[..2], &base[..], "the extended sweep's runs come first, under their names");
    assert!(ext[2].as_str().unwrap().starts_with("run002-"), "{v}");
    assert_eq!(v["new"]["n"], 300, "this file's [defaults] update the other's");
    assert_eq!(v["new"]["pE"], 2e-4, "the other's [defaults] are this file's start");
    assert_eq!(v["sources"].as_array().unwrap().len(), 2, "{v}");
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    assert_eq!((v["texts"][0].as_str(), v["texts"][1].as_str()), (Some(&read("ext.toml")[..]), Some(&read("base.toml")[..])), "the texts read and hashed, which the manifest records");
    write("base.toml", "name = \"base\"\n[defaults]\nn = 200\npE = 3e-4\n[[runs]]\nseed = 1\n[[runs]]\nseed = 2\nmu = 0.0\nmodel = \"hooke_lh\"\n");
    assert_ne!(load()["sha"][1], v["sha"][1], "a change of the extended file changes the sweep's sha256");

    let cases = [
        ("cycle", "name = \"a\"\nextends = \"b.toml\"\n", "b.toml: extends = 'a.toml' makes a cycle"),
        ("missing", "name = \"a\"\nextends = \"nowhere.toml\"\n", "a.toml: extends = 'nowhere.toml': no such file"),
        ("bad_base", "name = \"a\"\nextends = \"bad.toml\"\n", "bad.toml: runs[0]: rmin = -0.0004 must be positive and finite"),
        ("not_a_path", "name = \"a\"\nextends = 3\n", "a.toml: extends = 3 must be the path of another sweep file"),
    ];
    write("b.toml", "name = \"b\"\nextends = \"a.toml\"\n");
    write("bad.toml", "name = \"bad\"\n[[runs]]\nseed = 1\nrmin = -0.4e-3\n");
    for (name, body, msg) in cases {
        write("a.toml", body);
        let out = dir.join(format!("out_{name}"));
        let o = generate(&[dir.join("a.toml").to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {t}");
        assert!(t.contains("ERROR: bad sweep file") && t.contains(msg), "{name}: expected '{msg}' in:\n{t}");
        assert!(!out.exists(), "{name}: nothing was created");
    }
}

/// Sum over contacts of +/- the contact force, per atom, against the dumped per-atom force.
fn force_sum_error(run: &RunData, s: usize) -> f64 {
    let d = run.meta.dim;
    let idx = run.i64("edge/index").unwrap();
    let fnv = run.f64("edge/fn_vec").unwrap();
    let ft = run.has("edge/ft").then(|| run.f64("edge/ft").unwrap());
    let f = run.f64("snap/force").unwrap();
    let n = run.atoms();
    let mut sum = vec![vec![0.0; d]; n];
    let mut scale = vec![0.0; n];
    for e in run.edges(s) {
        let (i, j) = (idx[[e, 0]] as usize, idx[[e, 1]] as usize);
        let mut mag = 0.0;
        for k in 0..d {
            let fk = fnv[[e, k]] + ft.as_ref().map_or(0.0, |t| t[[e, k]]);
            sum[i][k] += fk;
            sum[j][k] -= fk;
            mag += fk * fk;
        }
        scale[i] += mag.sqrt();
        scale[j] += mag.sqrt();
    }
    let mut worst: f64 = 0.0;
    for a in 0..n {
        let err: f64 = (0..d).map(|k| (sum[a][k] - f[[s, a, k]]).powi(2)).sum::<f64>().sqrt();
        if scale[a] == 0.0 {
            assert_eq!(err, 0.0, "atom {a} without contacts has a force");
        } else {
            worst = worst.max(err / scale[a]);
        }
    }
    worst
}

#[test]
fn contact_forces_sum_to_the_atom_forces_and_fd_accelerations_match() {
    for dir in run_dirs(tiny()) {
        let run = RunData::open(&dir.join("run.safetensors")).unwrap();
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        assert!(run.snapshots() >= 2, "{name}: {} snapshots", run.snapshots());
        let mut worst: f64 = 0.0;
        for s in 0..run.snapshots() {
            assert!(run.edges(s).len() > run.atoms(), "{name}: a jammed packing has contacts");
            worst = worst.max(force_sum_error(&run, s));
        }
        assert!(worst < 1e-8, "{name}: contact forces sum to the atom forces to {worst:e}");

        // second differences of positions (undoing fix deform's remap and the periodic wrap)
        // against force/mass, computed here independently of the converter
        let d = run.meta.dim;
        let (pos, img, f, m) = (run.f64("win/pos").unwrap(), run.i32("win/image").unwrap(), run.f64("win/force").unwrap(), run.f64("node/mass").unwrap());
        let (lo, hi) = (run.f64("win/box_lo").unwrap(), run.f64("win/box_hi").unwrap());
        let dt = run.meta.dt;
        let w = pos.shape()[0];
        assert!(w >= 5, "{name}: window of {w} frames");
        let unwrapped = |t: usize, a: usize, k: usize| pos[[t, a, k]] + img[[t, a, k]] as f64 * (hi[[t, k]] - lo[[t, k]]);
        let before_remap = |t: usize, a: usize, k: usize| lo[[t - 1, k]] + (unwrapped(t, a, k) - lo[[t, k]]) * (hi[[t - 1, k]] - lo[[t - 1, k]]) / (hi[[t, k]] - lo[[t, k]]);
        let (mut num, mut den, mut umax): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let mut maxdiff: f64 = 0.0;
        for t in 1..w - 1 {
            for a in 0..run.atoms() {
                for k in 0..d {
                    let acc = (before_remap(t + 1, a, k) - unwrapped(t, a, k) - before_remap(t, a, k) + unwrapped(t - 1, a, k)) / (dt * dt);
                    let fm = f[[t, a, k]] / m[a];
                    num += (acc - fm).powi(2);
                    den += fm * fm;
                    maxdiff = maxdiff.max((acc - fm).abs());
                    umax = umax.max(unwrapped(t, a, k).abs());
                }
            }
        }
        let rel = (num / den).sqrt();
        let roundoff = f64::EPSILON * umax / (dt * dt);
        assert!(maxdiff < 16.0 * roundoff, "{name}: FD accelerations off by {maxdiff:e} (round-off {roundoff:e}, relative RMS {rel:e})");
        // the converter's own FD targets are the same numbers
        let conv = run.f64("win/accel_fd").unwrap();
        assert_eq!(conv.shape(), &[w - 2, run.atoms(), d]);
        let mut worst_conv: f64 = 0.0;
        for t in 1..w - 1 {
            for a in 0..run.atoms() {
                for k in 0..d {
                    let acc = (before_remap(t + 1, a, k) - unwrapped(t, a, k) - before_remap(t, a, k) + unwrapped(t - 1, a, k)) / (dt * dt);
                    worst_conv = common::nan_max(worst_conv, (conv[[t - 1, a, k]] - acc).abs());
                }
            }
        }
        assert!(worst_conv < 16.0 * roundoff, "{name}: the converter's FD accelerations differ from these by {worst_conv:e} (round-off {roundoff:e})");
        println!("{name}: force sum {worst:.1e}, FD vs f/m relative RMS {rel:.1e}, max {:.1} x round-off", maxdiff / roundoff);
    }
}

#[test]
fn records_hold_only_what_the_model_needs() {
    let dirs = run_dirs(tiny());
    let runs: Vec<RunData> = dirs.iter().map(|d| RunData::open(&d.join("run.safetensors")).unwrap()).collect();
    let by_seed = |s: i64| runs.iter().find(|r| r.meta.params["seed"] == s).unwrap();
    let fric3 = by_seed(11);
    assert!(fric3.meta.friction && fric3.meta.history && fric3.has("edge/ft") && fric3.has("edge/history") && fric3.has("snap/omega"));
    assert_eq!(fric3.f64("snap/omega").unwrap().shape()[2], 3);
    let nofric = by_seed(12);
    assert!(!nofric.meta.friction && !nofric.has("edge/ft") && !nofric.has("edge/history") && !nofric.has("snap/omega") && !nofric.has("snap/torque"));
    let two = by_seed(13);
    assert_eq!(two.meta.dim, 2);
    for name in ["snap/pos", "snap/vel", "snap/force", "edge/branch", "edge/fn_vec", "edge/ft", "edge/history", "win/pos"] {
        assert_eq!(*two.f64(name).unwrap().shape().last().unwrap(), 2, "2D {name} has 2 components");
    }
    assert_eq!(two.f64("snap/omega").unwrap().shape()[2], 1, "2D rotation: omega_z only");
    // the history that the contacts carry is the tangential spring: non-zero for most contacts
    let h = fric3.f64("edge/history").unwrap();
    let nonzero = h.outer_iter().filter(|r| r.iter().any(|&x| x != 0.0)).count();
    assert!(nonzero * 2 > h.shape()[0], "{nonzero} of {} contacts hold history", h.shape()[0]);
}

#[test]
fn strided_trajectories_are_recorded_checked_and_make_coarse_windows() {
    use lammps_gnn::contact::model::analytic_model;
    use lammps_gnn::dataset::window::Window;
    let dirs = run_dirs(tiny());
    for d in &dirs {
        let run = RunData::open(&d.join("run.safetensors")).unwrap();
        let seed = run.meta.params["seed"].as_i64().unwrap();
        let tlen = run.meta.params["tlen"].as_i64().unwrap();
        assert_eq!(run.has("traj/pos"), tlen > 0, "seed {seed}: trajectories recorded exactly when tlen > 0");
        assert!(!d.join("run.traj.dump").exists(), "seed {seed}: the converted text dump is removed");
        if tlen == 0 {
            continue;
        }
        let stride = run.i64("traj/stride").unwrap().iter().next().copied().unwrap();
        assert_eq!(stride, 10);
        let off = run.i64("traj/offset").unwrap().iter().copied().collect::<Vec<i64>>();
        let steps = run.i64("traj/step").unwrap().iter().copied().collect::<Vec<i64>>();
        let snaps = run.i64("snap/step").unwrap().iter().copied().collect::<Vec<i64>>();
        assert_eq!(off.len(), 4, "seed {seed}: three trajectories (start, middle, end)");
        assert!(snaps.windows(2).all(|w| w[1] > w[0]), "seed {seed}: one snapshot per step: {snaps:?}");
        for t in 0..3 {
            let (a, b) = (off[t] as usize, off[t + 1] as usize);
            assert_eq!(b - a, (tlen / stride + 1) as usize, "seed {seed}: trajectory {t} has tlen/tstride + 1 frames");
            assert!(steps[a..b].windows(2).all(|w| w[1] - w[0] == stride) && steps[a] % stride == 0);
            assert!(snaps.contains(&steps[a]), "seed {seed}: a snapshot at the first frame (the history)");
            if t > 0 {
                assert!(steps[a] > steps[off[t] as usize - 1] + stride, "trajectories are apart");
            }
        }
        // the recorded virial pressure of each trajectory's first frame against the contacts of
        // the snapshot at the same step, recomputed here: P_ab = sum_c b_a f_b / V
        let press = run.f64("traj/pressure").unwrap();
        let (idx, br, fnv, ft) = (run.i64("edge/index").unwrap(), run.f64("edge/branch").unwrap(), run.f64("edge/fn_vec").unwrap(), run.f64("edge/ft").unwrap());
        let (lo, hi) = (run.f64("traj/box_lo").unwrap(), run.f64("traj/box_hi").unwrap());
        let _ = idx;
        for t in 0..3 {
            let a = off[t] as usize;
            let s = snaps.iter().position(|&x| x == steps[a]).unwrap();
            let vol: f64 = (0..3).map(|k| hi[[a, k]] - lo[[a, k]]).product();
            let voigt = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
            let want: Vec<f64> = voigt.iter().map(|&(i, j)| run.edges(s).map(|e| br[[e, i]] * (fnv[[e, j]] + ft[[e, j]])).sum::<f64>() / vol).collect();
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (c, w) in want.iter().enumerate() {
                assert!((press[[a, c]] - w).abs() <= 1e-9 * scale, "seed {seed} trajectory {t} component {c}: {} against {w}", press[[a, c]]);
            }
            assert!(want[2] > 0.0, "compressed along z: positive zz pressure");
        }
        // coarse windows: one per trajectory; at stride 20 every second frame, dt 20 dt
        let (_, model) = analytic_model(&run.meta.pair_coeff).unwrap();
        let ws = Window::coarse_from_run(&run, &model, 20).unwrap();
        assert_eq!(ws.len(), 3);
        let pos = run.f64("traj/pos").unwrap();
        let img = run.i32("traj/image").unwrap();
        for (t, w) in ws.iter().enumerate() {
            assert_eq!(w.frames(), (tlen / 20 + 1) as usize);
            assert!((w.dt - 20.0 * run.meta.dt).abs() <= 1e-15 * w.dt);
            for (f, c) in w.calls.iter().enumerate() {
                assert_eq!(c.step, steps[off[t] as usize + 2 * f]);
                assert!(c.pressure.is_some());
                assert_eq!(c.history_update, f > 0);
            }
            // dumped unwrapped positions of frame f are w.u[f]
            let r = off[t] as usize + 2;
            let l = hi[[r, 0]] - lo[[r, 0]];
            assert_eq!(w.u[1][7][0], pos[[r, 7, 0]] + img[[r, 7, 0]] as f64 * l);
            // the half-step velocity of call 1 spans the coarse step
            let v = (w.calls[1].x[7][2] - w.u[0][7][2]) / w.dt;
            assert!((w.calls[1].v[7][2] - v).abs() <= 1e-12 * v.abs().max(1e-30));
        }
        assert!(Window::coarse_from_run(&run, &model, 15).unwrap_err().to_string().contains("not a multiple of the recorded trajectory stride 10"));
    }
    assert!(dirs.iter().any(|d| RunData::open(&d.join("run.safetensors")).unwrap().has("traj/pos")), "the tiny sweep records trajectories");
}

#[test]
fn converter_matches_the_raw_dumps_read_by_mdanalysis() {
    // the Python check reads every raw dump with MDAnalysis (and the contact dumps as text) and
    // compares them with the safetensors file, value by value
    for dir in run_dirs(tiny()) {
        let o = Command::new(root().join(".venv/bin/python"))
            .arg(root().join("tests/python/check_converter.py"))
            .arg(&dir)
            .env("PYTHONPATH", root().join("scripts"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}: {}", dir.display(), text(&o));
        assert!(text(&o).contains("converter matches the raw dumps"), "{}", text(&o));
    }
}

#[test]
fn rust_reader_matches_the_raw_dumps() {
    let dir = &run_dirs(tiny())[0];
    let run = RunData::open(&dir.join("run.safetensors")).unwrap();
    let frames = read_dump(&dir.join("run.atoms.dump"));
    assert_eq!(frames.len(), run.snapshots());
    let steps = run.i64("snap/step").unwrap();
    let pos = run.f64("snap/pos").unwrap();
    let f = run.f64("snap/force").unwrap();
    for (s, (step, fr)) in frames.iter().enumerate() {
        assert_eq!(steps[s], *step);
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            let col = fr.col(c);
            assert!(col.iter().enumerate().all(|(a, &v)| v == pos[[s, a, k]]), "snapshot {s} {c} bit-identical");
            let fc = fr.col(&format!("f{c}"));
            assert!(fc.iter().enumerate().all(|(a, &v)| v == f[[s, a, k]]), "snapshot {s} f{c} bit-identical");
        }
    }
    let contacts = read_dump(&dir.join("run.contacts.dump"));
    let fnv = run.f64("edge/fn").unwrap();
    for (s, fr) in contacts.values().enumerate() {
        let r = run.edges(s);
        assert_eq!(fr.rows.len(), r.len());
        // column 4 (after id1 id2 dist) is the normal force F_ntot
        assert!(fr.rows.iter().zip(r).all(|(row, e)| row[3] == fnv[e]));
    }
}

#[test]
fn corrupt_or_foreign_data_files_are_refused() {
    let dir = scratch("dataset_bad_files");
    let good = run_dirs(tiny())[0].join("run.safetensors");
    let bytes = std::fs::read(&good).unwrap();
    let trunc = dir.join("truncated.safetensors");
    std::fs::write(&trunc, &bytes[..bytes.len() / 2]).unwrap();
    let e = RunData::open(&trunc).err().expect("truncated file refused").to_string();
    assert!(e.contains("truncated.safetensors: not a valid safetensors file"), "{e}");
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"definitely not a tensor file").unwrap();
    assert!(RunData::open(&junk).is_err());
    let e = RunData::open(&dir.join("missing.safetensors")).err().unwrap().to_string();
    assert!(e.contains("missing.safetensors: cannot read"), "{e}");
}

/// A copy of the tiny data set in a scratch folder.
fn tiny_copy(name: &str) -> PathBuf {
    let out = scratch(name);
    assert!(Command::new("cp").arg("-a").arg(format!("{}/.", tiny().display())).arg(&out).status().unwrap().success());
    out
}

/// The run of the tiny data set with `seed`.
fn run_of_seed(out: &Path, seed: i64) -> String {
    let m = manifest(out);
    m["runs"].as_object().unwrap().iter().find(|(_, r)| r["params"]["seed"] == seed).map(|(k, _)| k.clone()).unwrap()
}

#[test]
fn a_run_file_changed_after_generation_is_made_again() {
    let out = tiny_copy("dataset_tampered");
    let name = run_of_seed(&out, 13); // the 2D run: the quickest to make again
    let f = out.join("runs").join(&name).join("run.safetensors");
    let mut bytes = std::fs::read(&f).unwrap();
    let k = bytes.len() - 5; // a byte of the last tensor's data: the file still reads
    bytes[k] ^= 0x01;
    std::fs::write(&f, &bytes).unwrap();
    let o = generate(&[&sweep(), "--out", out.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(!t.contains("nothing to do"), "the changed run is noticed: {t}");
    assert!(t.contains(&format!("run {name}: runs/{name}/run.safetensors changed after it was made")), "{t}");
    assert!(t.contains("1 of 4 runs to do (3 finished)"), "{t}");
    let kept = std::fs::read_dir(out.join("runs")).unwrap().flatten().any(|e| e.file_name().to_string_lossy().starts_with(&format!("{name}.modified-")));
    assert!(kept, "the changed run is kept aside, not deleted");
    let v = generate(&[&sweep(), "--out", out.to_str().unwrap(), "--verify"]);
    assert!(v.status.success() && text(&v).contains("OK"), "{}", text(&v));
}

#[test]
fn a_second_sweep_into_the_same_folder_adds_its_runs_to_the_manifest() {
    let out = tiny_copy("dataset_two_sweeps");
    let first: Vec<String> = manifest(&out)["runs"].as_object().unwrap().keys().cloned().collect();
    let second = out.join("second.toml");
    std::fs::write(&second, "name = \"second\"\n[defaults]\nn = 150\nstrain = 0.004\nK = 300\nwlen = 6\ndim = 2\n[[runs]]\nseed = 21\n").unwrap();
    let o = generate(&[second.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let m = manifest(&out);
    let runs = m["runs"].as_object().unwrap();
    assert_eq!(runs.len(), first.len() + 1, "the first sweep's runs stay: {:?}", runs.keys().collect::<Vec<_>>());
    assert!(first.iter().all(|n| runs.contains_key(n)), "every run of the first sweep is still recorded");
    let sweeps: Vec<&str> = m["sweeps"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(sweeps, ["tiny", "second"]);
    assert_eq!(m["planned"].as_array().unwrap().len(), first.len() + 1);
    // the first sweep again: nothing to do, nothing dropped; every file of both verifies
    let o = generate(&[&sweep(), "--out", out.to_str().unwrap()]);
    assert!(text(&o).contains("nothing to do: all 4 runs"), "{}", text(&o));
    assert_eq!(manifest(&out)["runs"].as_object().unwrap().len(), first.len() + 1);
    let v = generate(&[&sweep(), "--out", out.to_str().unwrap(), "--verify"]);
    assert!(v.status.success() && text(&v).contains(&format!("of {} runs: OK", first.len() + 1)), "{}", text(&v));
}

#[test]
fn a_truncated_manifest_is_refused_with_its_name() {
    let out = tiny_copy("dataset_truncated_manifest");
    let p = out.join("manifest.json");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    for args in [vec![sweep(), "--out".into(), out.display().to_string(), "--verify".into()], vec![sweep(), "--out".into(), out.display().to_string()]] {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = generate(&a);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?}: {t}");
        assert!(t.contains(&format!("{}: not a readable manifest (truncated or corrupt", p.display())), "{args:?}: {t}");
        assert!(!t.contains("Traceback"), "{args:?}: {t}");
    }
    assert_eq!(std::fs::read(&p).unwrap(), &bytes[..bytes.len() / 2], "the manifest is left as it was");
}
