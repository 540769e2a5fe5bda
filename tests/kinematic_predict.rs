//! Contact forces from kinematics alone (issue 23): a kinematic model trained here on the tiny
//! LAMMPS data set; `gnn-train predict` on the per-atom dump that LAMMPS wrote for that data set
//! reproduces the model's forces computed from the data set itself, detects exactly LAMMPS's
//! contacts at gap tolerance 0, and refuses bad inputs naming the file and the column.
#![cfg(feature = "train")]

mod common;
use common::*;
use lammps_gnn::dataset::kinematic::{forces_from_outputs, kinematic_sample};
use lammps_gnn::dataset::RunData;
use lammps_gnn::model::Model;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The tiny data set, generated (or resumed) once per process: two tests calling
/// scripts/generate at once would find its lock taken.
fn data() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(tiny_training_data)
}

/// The run folder of seed 11 of the tiny data set.
fn run_dir() -> PathBuf {
    let data = data();
    let man: serde_json::Value = serde_json::from_slice(&std::fs::read(data.join("manifest.json")).unwrap()).unwrap();
    let name = man["runs"].as_object().unwrap().iter().find(|(_, r)| r["params"]["seed"] == 11).map(|(n, _)| n.clone()).unwrap();
    data.join("runs").join(name)
}

/// A kinematic model (M = 2) trained on seed 11, validated on seed 14, trained once per process.
fn model() -> &'static PathBuf {
    static M: OnceLock<PathBuf> = OnceLock::new();
    M.get_or_init(|| {
        let data = data();
        let text = "[select]\ndim = 3\nmodel = \"hertz_cr\"\nfriction = true\n[select.kinematic]\nposition_noise = 0.0\n[split]\nval_seeds = [14]\n[model]\nlatent = 16\ndepth = 1\nmessage_passing = 2\n[train]\nepochs = 4\nbatch_graphs = 2\nthreads = 1\nseed = 2\n";
        let dir = scratch("kinematic_model");
        let cfg = dir.join("kin.toml");
        std::fs::write(&cfg, text).unwrap();
        let out = dir.join("kin.gnn");
        let o = Command::new(env!("CARGO_BIN_EXE_gnn-train")).args(["train", "--data", data.to_str().unwrap(), "--config", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
        assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        out
    })
}

fn gnn_train(args: &[&str]) -> Bounded {
    run_bounded(Command::new(env!("CARGO_BIN_EXE_gnn-train")).args(args), std::time::Duration::from_secs(120))
}

/// (id1, id2) -> fn of a contacts.csv.
fn read_contacts_csv(path: &Path) -> HashMap<(i64, i64), f64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("id1"))
        .map(|l| {
            let w: Vec<&str> = l.split(',').collect();
            let (a, b): (i64, i64) = (w[0].parse().unwrap(), w[1].parse().unwrap());
            ((a.min(b), a.max(b)), w[2].parse().unwrap())
        })
        .collect()
}

#[test]
fn predict_on_a_lammps_dump_reproduces_the_models_forces() {
    let model_path = model();
    let model = Model::load(model_path).unwrap();
    let dir = run_dir();
    let run = RunData::open(&dir.join("run.safetensors")).unwrap();
    let steps = run.i64("snap/step").unwrap().to_owned();
    let ids = run.i64("node/id").unwrap().to_owned();
    let k = model.meta.kinematic.unwrap();
    for s in [1, run.snapshots() - 1] {
        // the model's forces from the data set (the same LAMMPS run)
        let smp = kinematic_sample(&run, s, &k, 0).unwrap();
        let y: Vec<f64> = model.predict(&smp.labelled.graph).y.column(0).to_vec();
        let rel = forces_from_outputs(&y, &smp.lengths, None);
        let abs = forces_from_outputs(&y, &smp.lengths, Some(smp.virial_trace));
        // at gap tolerance 0 the detected network is LAMMPS's own contact list
        assert_eq!(smp.pairs, smp.rec_pairs, "snapshot {s}: detected and recorded contacts");
        let want: HashMap<(i64, i64), (f64, f64)> = smp.pairs.iter().zip(rel.iter().zip(&abs)).map(|(&(i, j), (&r, &a))| ((ids[[i]].min(ids[[j]]), ids[[i]].max(ids[[j]])), (r, a))).collect();
        // predict from the text dump LAMMPS wrote, relative and with the recorded mean stress
        let p = smp.virial_trace / (3.0 * run_volume(&run, s));
        for (tag, extra) in [("relative", vec![]), ("absolute", vec!["--pressure".to_string(), format!("{p:.17e}")])] {
            let out = scratch(&format!("kinematic_predict_{s}_{tag}"));
            let step = steps[[s]].to_string();
            let atoms = dir.join("run.atoms.dump");
            let mut args = vec!["predict", "--model", model_path.to_str().unwrap(), "--atoms", atoms.to_str().unwrap(), "--step", &step, "--out", out.to_str().unwrap()];
            args.extend(extra.iter().map(String::as_str));
            let r = gnn_train(&args);
            assert_eq!(r.code, Some(0), "{}", r.output);
            assert!(r.output.contains("predict: contact network:") && r.output.contains("predict: wrote"), "progress lines: {}", r.output);
            let got = read_contacts_csv(&out.join("contacts.csv"));
            assert_eq!(got.len(), want.len(), "snapshot {s} {tag}: contacts");
            let mut worst: f64 = 0.0;
            for (pair, (r, a)) in &want {
                let w = if tag == "relative" { *r } else { *a };
                let g = got.get(pair).unwrap_or_else(|| panic!("contact {pair:?} missing from predict's output"));
                worst = common::nan_max(worst, (g - w).abs() / w.abs().max(1e-300 + 1e-12 * a.abs().max(*r)));
            }
            assert!(worst < 1e-9, "snapshot {s} {tag}: predict's forces differ from the model's by {worst:e} (relative)");
            // the per-atom dump is a LAMMPS dump again, with the NPMNCF column
            let back = lammps_gnn::snapshot::dump::read_atoms(&out.join("particles.dump"), None).unwrap();
            assert_eq!(back.len(), run.atoms());
        }
    }
}

fn run_volume(run: &RunData, s: usize) -> f64 {
    let (lo, hi) = (run.f64("snap/box_lo").unwrap(), run.f64("snap/box_hi").unwrap());
    (0..3).map(|k| hi[[s, k]] - lo[[s, k]]).product()
}

/// A copy of the first two frames of the run's dump with `edit` applied to the text.
fn edited_dump(dir: &Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(run_dir().join("run.atoms.dump")).unwrap();
    let second = text.match_indices("ITEM: TIMESTEP").nth(2).map_or(text.len(), |(k, _)| k);
    let p = dir.join(name);
    std::fs::write(&p, edit(&text[..second])).unwrap();
    p
}

#[test]
fn predict_refuses_bad_inputs_naming_the_file_and_the_column() {
    let model_path = model().to_str().unwrap().to_string();
    let out = scratch("kinematic_bad_out");
    let bad = scratch("kinematic_bad");
    let cases: Vec<(PathBuf, Vec<String>, Vec<&str>)> = vec![
        (edited_dump(&bad, "no_radius.dump", |t| t.replace(" radius mass ", " rad mass ")), vec![], vec!["no_radius.dump", "no column 'radius' or 'diameter'"]),
        (edited_dump(&bad, "no_x.dump", |t| t.replace(" x y z ", " q y z ")), vec![], vec!["no_x.dump", "no position column"]),
        (edited_dump(&bad, "triclinic.dump", |t| t.replace("ITEM: BOX BOUNDS pp pp pp", "ITEM: BOX BOUNDS xy xz yz pp pp pp")), vec![], vec!["triclinic.dump", "triclinic"]),
        (edited_dump(&bad, "flat.dump", |t| t.replace(" x y z ", " x y zz ")), vec![], vec!["flat.dump", "2D", "3D"]),
        (edited_dump(&bad, "nan.dump", |t| t.replacen("\n1 1 0.", "\n1 1 nan", 1)), vec![], vec!["nan.dump", "column 'radius'", "not a finite number"]),
        (edited_dump(&bad, "truncated.dump", |t| t[..t.len() / 2 + 50].to_string()), vec![], vec!["truncated.dump", "truncated"]),
        (edited_dump(&bad, "one_frame.dump", |t| t[t.match_indices("ITEM: TIMESTEP").nth(1).unwrap().0..].to_string()), vec![], vec!["one_frame.dump", "needs the previous snapshot"]),
        (run_dir().join("run.atoms.dump"), vec!["--units".into(), "lj".into()], vec!["--units lj", "trained in units si"]),
        (run_dir().join("run.atoms.dump"), vec!["--step".into(), "7".into()], vec!["run.atoms.dump", "no frame at timestep 7"]),
        (run_dir().join("run.atoms.dump"), vec!["--step".into(), "40".into(), "--contacts".into(), edited_dump(&bad, "contacts_bad.dump", |t| t.to_string()).to_str().unwrap().into()], vec!["contacts_bad.dump", "per-contact"]),
    ];
    for (atoms, extra, want) in cases {
        let mut args = vec!["predict".to_string(), "--model".into(), model_path.clone(), "--atoms".into(), atoms.to_str().unwrap().into(), "--out".into(), out.to_str().unwrap().into()];
        args.extend(extra);
        let r = gnn_train(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(matches!(r.code, Some(1 | 2)), "{args:?}: exit {:?}\n{}", r.code, r.output);
        assert!(r.output.contains("gnn-train: ERROR:") && !r.output.contains("panicked"), "{args:?}: {}", r.output);
        for w in want {
            assert!(r.output.contains(w), "{args:?}: the message should name '{w}': {}", r.output);
        }
    }
    // a previous snapshot of other particles, and a contact model given as a kinematic one
    let other = data().join("runs");
    let seed14 = std::fs::read_dir(&other).unwrap().map(|e| e.unwrap().path()).find(|p| p.join("run.atoms.dump").exists() && *p != run_dir() && std::fs::read_to_string(p.join("result.json")).map_or(false, |t| t.contains("\"seed\": 14"))).unwrap();
    let r = gnn_train(&["predict", "--model", &model_path, "--atoms", run_dir().join("run.atoms.dump").to_str().unwrap(), "--previous", seed14.join("run.atoms.dump").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(r.code == Some(1) && (r.output.contains("is not in") || r.output.contains("radius")), "{}", r.output);
    let contact_model = bad.join("contact.gnn");
    random_weight_model(&contact_model, "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5");
    let r = gnn_train(&["predict", "--model", contact_model.to_str().unwrap(), "--atoms", run_dir().join("run.atoms.dump").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(r.code == Some(1) && r.output.contains("not a kinematic model"), "{}", r.output);
}

#[test]
fn pair_gnn_refuses_a_kinematic_model_with_an_error_line() {
    let dir = scratch("kinematic_pair_gnn");
    let deck = format!(
        "units si\natom_style sphere\nregion b block 0 0.01 0 0.01 0 0.01\ncreate_box 1 b\ncreate_atoms 1 single 0.005 0.005 0.005\nset type 1 diameter 0.001 density 2500\nplugin load {}/gnnplugin.so\npair_style gnn {}\npair_coeff * * hertz/material 1e7 0.5 0.3 tangential linear_nohistory 1.0 0.5\nrun 0\n",
        plugin_dir().display(),
        model().display()
    );
    let r = run_deck_text(&dir, &deck, &[]);
    let e = error_line(&r.output).unwrap_or_else(|| panic!("no ERROR line: {}", r.output));
    assert!(e.contains("kinematic model") && e.contains("not a contact law"), "{e}");
}

#[test]
fn eval_of_a_kinematic_model_reports_every_snapshot_of_the_split() {
    let out = scratch("kinematic_eval");
    let r = gnn_train(&["eval", "--model", model().to_str().unwrap(), "--data", data().to_str().unwrap(), "--split", "val", "--noise", "0.01", "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.output);
    let csv = std::fs::read_to_string(out.join("kinematic.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let man: serde_json::Value = serde_json::from_slice(&std::fs::read(data().join("manifest.json")).unwrap()).unwrap();
    // every run of seed 14 that the manifest lists (a resumed data set may list earlier versions)
    let snaps: u64 = man["runs"].as_object().unwrap().iter().filter(|(_, r)| r["params"]["seed"] == 14).map(|(n, _)| RunData::open(&data().join("runs").join(n).join("run.safetensors")).unwrap().snapshots() as u64 - 1).sum();
    assert_eq!(rows.len() as u64, snaps, "one row per snapshot after the first: {csv}");
    assert!(rows.iter().all(|l| l.contains(",0.01,")), "at the asked noise: {csv}");
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let p = m["npmncf_pearson_min"].as_f64().unwrap();
    // the minimum is the csv's column's (printed to 6 digits), and the model's NPMNCF correlates
    // positively with the recorded one at every snapshot (4 epochs on the tiny runs, at a noise
    // of 1% it was not trained for: 0.17 at least, 0.33 on average when written)
    let column: Vec<f64> = rows.iter().map(|l| l.split(',').nth(5).unwrap().parse().unwrap()).collect();
    let least = column.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!((p - least).abs() <= 1e-6, "npmncf_pearson_min {p} against the csv's least {least}: {csv}");
    assert!(p > 0.0, "the model's NPMNCF correlates with the recorded one: {m}");
}
