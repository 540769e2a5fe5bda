//! Training with tch (feature `train`) on a tiny LAMMPS data set: the loss falls, the model file
//! is written, native inference equals the tch forward pass, training is reproducible with a
//! seed, and the `gnn-train` command line trains and evaluates.
#![cfg(feature = "train")]

mod common;
use common::*;
use lammps_gnn::model::Model;
use lammps_gnn::train::data::load;
use lammps_gnn::train::fit::{split, tch_forces, tch_forward, train};
use lammps_gnn::train::Config;
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// The tiny data set (tests/data/tiny_sweep.toml), generated once and resumed on later runs.
fn data() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(tiny_training_data)
}

/// Held by every test that trains in this process: `train` seeds torch's global random number
/// generator (and sets its thread count), so two trainings at once in one process draw from one
/// stream and neither is reproducible.
static IN_PROCESS_TRAINING: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn training_lock() -> std::sync::MutexGuard<'static, ()> {
    IN_PROCESS_TRAINING.lock().unwrap_or_else(|e| e.into_inner())
}

/// M = 1, 12 epochs.
fn config() -> String {
    tiny_config(1, "epochs = 12\nbatch_graphs = 2\nlr = 3e-3\npatience = 50\nseed = 7\nthreads = 1")
}

#[test]
fn small_model_trains_its_loss_falls_and_native_inference_equals_tch() {
    let _one_at_a_time = training_lock();
    let text = config();
    let cfg = Config::parse(&text).unwrap();
    let set = load(data(), &cfg.select).unwrap();
    let dir = scratch("training_small");
    let out = dir.join("small.gnn");
    let mut lines = vec![];
    let rep = train(&set, &cfg, &text, &out, "test", None, &mut |l| lines.push(l.to_string())).unwrap();
    assert_eq!(lines.iter().filter(|l| l.starts_with("epoch")).count(), rep.epochs, "one progress line per epoch: {lines:?}");
    assert!(lines.last().unwrap().starts_with("accuracy floor: delta/R >= "), "the floor is measured last: {lines:?}");
    assert!(rep.last_train_loss < 0.2 * rep.first_train_loss, "loss fell: {:?}", rep.history);
    let model = Model::load(&out).unwrap();
    assert_eq!(model.meta.arch.message_passing, 1);
    assert_eq!(model.meta.dim, 3);
    assert!(model.meta.analytic.starts_with("hertz/material"), "{}", model.meta.analytic);
    assert_eq!(model.meta.dataset_manifest_sha256.len(), 64);
    let floor = model.meta.accuracy_floor.expect("the accuracy floor is stored");
    // a floor inside the data's overlaps (delta/R below 0.1) with some validation contacts above
    // it, or, for a model accurate nowhere (this one trains 12 epochs: it is, when written), the
    // sentinel with every validation contact below it; nothing in between
    let nowhere = floor.delta_over_r_min == lammps_gnn::eval::accuracy::NOTHING_TRUSTED;
    assert!(if nowhere { floor.val_below_fraction == 1.0 } else { floor.delta_over_r_min > 0.0 && floor.delta_over_r_min < 0.1 && floor.val_below_fraction < 1.0 }, "the accuracy floor: {floor:?}");
    assert_eq!(floor.p90_rel_error, lammps_gnn::eval::accuracy::LOAD_FLOOR_TOL);

    let sp = split(&set, &cfg).unwrap();
    let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
    for g in &sp.val {
        let a = model.forward_normalised(&g.graph);
        let b = tch_forward(&model, &g.graph);
        for (x, y) in a.iter().zip(b.iter()) {
            worst = worst.max((x - y).abs());
            scale = scale.max(y.abs());
        }
    }
    assert!(worst <= 1e-5 * scale, "native against tch: max difference {worst:e} of {scale:e}");
}

/// A model with e as an input (`select.material_inputs`): each graph's last edge feature is the
/// damping ratio of its run's e; a set whose runs share one e is refused for training, and one
/// whose runs differ (here the validation run's e set to 0.7 in memory) trains a model that
/// names the input, whose native inference equals tch's, and whose outputs depend on the input.
#[test]
fn a_material_input_is_the_runs_coefficient_and_trains_when_the_runs_vary_it() {
    use lammps_gnn::model::features::{restitution_damping_ratio, MaterialInput};
    let _one_at_a_time = training_lock();
    let text = tiny_config(0, "epochs = 4\nbatch_graphs = 2\nlr = 3e-3\nseed = 5\nthreads = 1").replace("friction = true\n", "friction = true\nmaterial_inputs = [\"e\"]\n");
    let cfg = Config::parse(&text).unwrap();
    let mut set = load(data(), &cfg.select).unwrap();
    let z5 = restitution_damping_ratio(0.5);
    for r in &set.runs {
        assert_eq!(r.material, vec![z5], "{}", r.name);
        for g in &r.graphs {
            assert_eq!(g.graph.edge_x.ncols(), 7);
            assert!(g.graph.edge_x.column(6).iter().all(|&v| v == z5), "{}: the last feature is the damping ratio of e = 0.5", r.name);
        }
    }
    let dir = scratch("training_material");
    let out = dir.join("material.gnn");
    let e = train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).err().expect("refused");
    assert!(e.contains("every selected run has the same e (0.5)"), "{e}");
    let z7 = restitution_damping_ratio(0.7);
    for r in set.runs.iter_mut().filter(|r| r.seed == 14) {
        r.material = vec![z7];
        for g in &mut r.graphs {
            g.graph.edge_x.column_mut(6).fill(z7);
        }
    }
    train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
    let model = Model::load(&out).unwrap();
    assert_eq!(model.meta.material_inputs, vec![MaterialInput::Restitution]);
    assert_eq!(model.meta.edge_features.last().map(String::as_str), Some("restitution_damping_ratio"));
    let g = &set.runs.iter().find(|r| r.seed == 14).unwrap().graphs[0].graph;
    let (a, b) = (model.forward_normalised(g), tch_forward(&model, g));
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() <= 1e-5 * scale), "native against tch");
    let mut g5 = g.clone();
    g5.edge_x.column_mut(6).fill(z5);
    assert_ne!(model.forward_normalised(g).column(0).to_vec(), model.forward_normalised(&g5).column(0).to_vec(), "the outputs depend on the input");
}

/// A dissipative normal output (`select.normal_output = "dissipative"`): the trained network
/// has the damping output, is blind to v_n/v_s (the file's first-layer weights on it are 0:
/// `model_file` tests the refusal of a file where they are not), its native outputs equal
/// tch's, and on every
/// contact of a held-out graph the learned normal force at v_n differs from the force at v_n = 0
/// by a term that opposes v_n (dissipative for either sign of v_n).
#[test]
fn a_dissipative_normal_output_is_blind_to_v_n_and_its_damping_opposes_v_n() {
    use lammps_gnn::model::features::{NormalOutput, NORMAL_DAMPING_OUTPUT};
    let _one_at_a_time = training_lock();
    let text = tiny_config(0, "epochs = 4\nbatch_graphs = 2\nlr = 3e-3\nseed = 5\nthreads = 1").replace("friction = true\n", "friction = true\nnormal_output = \"dissipative\"\n");
    let cfg = Config::parse(&text).unwrap();
    let set = load(data(), &cfg.select).unwrap();
    assert_eq!(set.normal_output, NormalOutput::Dissipative { exponent: 1.5 });
    let dir = scratch("training_dissipative");
    let out = dir.join("dissipative.gnn");
    train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
    let model = Model::load(&out).unwrap();
    assert_eq!(model.meta.normal_output, NormalOutput::Dissipative { exponent: 1.5 });
    assert_eq!((model.meta.arch.out, model.meta.outputs.last().map(String::as_str)), (4, Some(NORMAL_DAMPING_OUTPUT)));
    let g = &set.runs.iter().find(|r| r.seed == 14).unwrap().graphs[0].graph;
    let (a, b) = (model.forward_normalised(g), tch_forward(&model, g));
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() <= 1e-5 * scale), "native against tch");
    // the same contacts at rest along n, and at +-|v| of the largest approach speed of the graph
    let vmax = g.edge_x.column(1).iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(vmax > 0.0);
    let at = |v: f64| {
        let mut h = g.clone();
        h.edge_x.column_mut(1).fill(v);
        for f in &mut h.frames {
            f.vn_over_vs = v;
        }
        (model.forward_normalised(&h), model.predict(&h).fn_total)
    };
    let (raw0, f0) = at(0.0);
    for v in [vmax, -vmax, 1e-3 * vmax] {
        let (raw, f) = at(v);
        assert_eq!(raw, raw0, "the network does not read v_n/v_s (v = {v})");
        for (k, (fv, fz)) in f.iter().zip(&f0).enumerate() {
            assert!((fv - fz) * v < 0.0, "contact {k}: F_n(v = {v}) - F_n(0) = {} does not oppose v", fv - fz);
        }
    }
}

/// The elastic output in units of the elastic load and the tangential outputs in units of the
/// tangential load (`normal_output = "dissipative_load"`, `output_unit = "tangential_load"`):
/// the trainer's forces (tch, the loss's own computation) are the native ones, and at v_n = 0
/// the normal force is F_s y_el (delta/R)^(3/2) of the first output y_el.
#[test]
fn an_elastic_load_output_gives_the_trainers_forces_and_scales_with_the_overlap() {
    use lammps_gnn::model::features::{NormalOutput, OutputUnit};
    let _one_at_a_time = training_lock();
    let text = tiny_config(0, "epochs = 3\nbatch_graphs = 2\nlr = 3e-3\nseed = 5\nthreads = 1").replace("friction = true\n", "friction = true\nnormal_output = \"dissipative_load\"\noutput_unit = \"tangential_load\"\n");
    let cfg = Config::parse(&text).unwrap();
    let set = load(data(), &cfg.select).unwrap();
    assert_eq!((set.normal_output, set.output_unit), (NormalOutput::DissipativeLoad { exponent: 1.5 }, OutputUnit::TangentialLoad { exponent: 1.5 }));
    let dir = scratch("training_elastic_load");
    let out = dir.join("elastic_load.gnn");
    train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
    let model = Model::load(&out).unwrap();
    assert_eq!((model.meta.normal_output, model.meta.output_unit), (set.normal_output, set.output_unit));
    let lg = &set.runs.iter().find(|r| r.seed == 14).unwrap().graphs[0];
    let p = model.predict(&lg.graph);
    let (fn_t, ft_t) = tch_forces(&model, lg);
    let ft_t = ft_t.expect("a frictional model");
    let nmax = fn_t.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tmax = ft_t.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(nmax > 0.0 && tmax > 0.0);
    for k in 0..fn_t.len() {
        assert!((p.fn_total[k] - fn_t[k]).abs() <= 1e-5 * nmax, "contact {k}: F_n native {} against the trainer's {}", p.fn_total[k], fn_t[k]);
        for d in 0..3 {
            assert!((p.ft[k][d] - ft_t[k][d]).abs() <= 1e-5 * tmax, "contact {k}: F_t native {:?} against the trainer's {:?}", p.ft[k], ft_t[k]);
        }
    }
    // at rest along n: F_n = F_s y_el d^(3/2), y_el the first output de-normalised
    let mut h = lg.graph.clone();
    h.edge_x.column_mut(1).fill(0.0);
    for f in &mut h.frames {
        f.vn_over_vs = 0.0;
    }
    let (raw, rest) = (model.forward_normalised(&h), model.predict(&h));
    for (k, f) in h.frames.iter().enumerate() {
        let want = f.fs * (raw[[k, 0]] * model.out.scale[0] + model.out.shift[0]) * f.delta_over_r.powf(1.5);
        assert!((rest.fn_total[k] - want).abs() <= 1e-12 * want.abs() + 1e-300, "contact {k}: F_n at rest {} against F_s y_el d^1.5 = {want}", rest.fn_total[k]);
    }
}

/// The damping coefficient in units of the law's zeta(e) (`damping_unit =
/// "restitution_damping_ratio"`, with e as an input): the trainer's forces (tch) are the native
/// ones on runs of two e, and the learned normal force at v_n differs from the force at rest by
/// F_s softplus(z) s_z zeta(e) (v_n/v_s) d^(1/4) exactly.
#[test]
fn a_damping_in_units_of_the_damping_ratio_trains_and_is_proportional_to_it() {
    use lammps_gnn::model::features::{restitution_damping_ratio, softplus, DampingUnit};
    let _one_at_a_time = training_lock();
    let text = tiny_config(0, "epochs = 3\nbatch_graphs = 2\nlr = 3e-3\nseed = 5\nthreads = 1").replace("friction = true\n", "friction = true\nmaterial_inputs = [\"e\"]\nnormal_output = \"dissipative_load\"\ndamping_unit = \"restitution_damping_ratio\"\n");
    let cfg = Config::parse(&text).unwrap();
    let mut set = load(data(), &cfg.select).unwrap();
    let (z5, z7) = (restitution_damping_ratio(0.5), restitution_damping_ratio(0.7));
    assert!(set.runs.iter().all(|r| r.graphs.iter().all(|g| g.graph.frames.iter().all(|f| f.damping == z5))), "the frames carry the runs' zeta(0.5)");
    // one run of e = 0.7, as a sweep over e gives it
    for r in set.runs.iter_mut().filter(|r| r.seed == 14) {
        r.material = vec![z7];
        for g in &mut r.graphs {
            g.graph.edge_x.column_mut(6).fill(z7);
            g.graph.frames.iter_mut().for_each(|f| f.damping = z7);
        }
    }
    let dir = scratch("training_damping_unit");
    let out = dir.join("damping_unit.gnn");
    train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
    let model = Model::load(&out).unwrap();
    assert_eq!((model.meta.damping_unit, model.meta.damping_column()), (DampingUnit::RestitutionDampingRatio, Some(6)));
    for seed in [14, 11] {
        let lg = &set.runs.iter().find(|r| r.seed == seed).unwrap().graphs[0];
        let p = model.predict(&lg.graph);
        let (fn_t, _) = tch_forces(&model, lg);
        let nmax = fn_t.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..fn_t.len() {
            assert!((p.fn_total[k] - fn_t[k]).abs() <= 1e-5 * nmax, "seed {seed}, contact {k}: F_n native {} against the trainer's {}", p.fn_total[k], fn_t[k]);
        }
        // the viscous force: F_n(v) - F_n(0) = -F_s softplus(z) s_z zeta (v_n/v_s) d^(1/4)
        let vmax = lg.graph.edge_x.column(1).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let at = |v: f64| {
            let mut h = lg.graph.clone();
            h.edge_x.column_mut(1).fill(v);
            h.frames.iter_mut().for_each(|f| f.vn_over_vs = v);
            model.predict(&h).fn_total
        };
        let (f0, fv) = (at(0.0), at(vmax));
        let raw = model.forward_normalised(&lg.graph);
        let (zc, sz) = (raw.ncols() - 1, model.out.scale[raw.ncols() - 1]);
        let u = if seed == 14 { z7 } else { z5 };
        for (k, f) in lg.graph.frames.iter().enumerate() {
            let want = -f.fs * softplus(raw[[k, zc]]) * sz * u * vmax * f.delta_over_r.powf(0.25);
            assert!((fv[k] - f0[k] - want).abs() <= 1e-9 * want.abs() + 1e-300, "seed {seed}, contact {k}: the viscous force {} against {want}", fv[k] - f0[k]);
        }
    }
}

#[test]
fn training_is_reproducible_with_a_seed() {
    let _one_at_a_time = training_lock();
    let text = config().replace("epochs = 12", "epochs = 2");
    let cfg = Config::parse(&text).unwrap();
    let set = load(data(), &cfg.select).unwrap();
    let dir = scratch("training_seed");
    let run = |name: &str| {
        let p = dir.join(name);
        train(&set, &cfg, &text, &p, "test", None, &mut |_| {}).unwrap();
        let m = Model::load(&p).unwrap();
        let (g, _) = (split(&set, &cfg).unwrap().val[0].graph.clone(), ());
        m.forward_normalised(&g)
    };
    assert_eq!(run("a.gnn"), run("b.gnn"), "same seed, same weights");
}

#[test]
fn command_line_trains_and_evaluates_with_a_parity_plot() {
    let dir = scratch("training_cli");
    let cfg = dir.join("cfg.toml");
    std::fs::write(&cfg, config().replace("epochs = 12", "epochs = 3")).unwrap();
    // a configuration that extends it with test split = seed 11 leaves no training run: refused
    // with a message (the command line reads the extends chain)
    let child = dir.join("child.toml");
    std::fs::write(&child, "extends = \"cfg.toml\"\n[split]\ntest_seeds = [11]\n").unwrap();
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_gnn-train"));
    let o = Command::new(&bin).args(["train", "--data", data().to_str().unwrap(), "--config", child.to_str().unwrap(), "--out", dir.join("m.gnn").to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("the split leaves no training or no validation run"), "{}", String::from_utf8_lossy(&o.stderr));

    let model = dir.join("m.gnn");
    let o = Command::new(&bin).args(["train", "--data", data().to_str().unwrap(), "--config", cfg.to_str().unwrap(), "--out", model.to_str().unwrap()]).output().unwrap();
    let t = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("train: epoch   3") && t.contains("val_normal_rel_rmse"), "{t}");
    let m = Model::load(&model).unwrap();
    assert!(m.meta.metrics.contains_key("val_npmncf_pearson") && m.meta.metrics.contains_key("train_seconds"));

    let ev = dir.join("eval");
    let o = Command::new(&bin).args(["eval", "--model", model.to_str().unwrap(), "--data", data().to_str().unwrap(), "--split", "val", "--out", ev.to_str().unwrap()]).output().unwrap();
    let t = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{t}");
    assert!(ev.join("parity.png").exists() && ev.join("metrics.json").exists(), "{t}");
    let metrics: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(ev.join("metrics.json")).unwrap()).unwrap();
    let fig = |k: &str| metrics[k].as_f64().unwrap_or_else(|| panic!("{k}: {}", metrics[k]));
    // the figures are those of the model's forces in parity.csv, recomputed here from its columns
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(ev.join("parity.csv")).unwrap().lines().skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let (t, p): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (r[0], r[1])).unzip();
    assert_eq!(fig("contacts") as usize, rows.len(), "one parity row per validation contact");
    let mean = t.iter().map(|v| v.abs()).sum::<f64>() / t.len() as f64;
    let (num, den) = t.iter().zip(&p).filter(|(t, _)| t.abs() > 0.01 * mean).fold((0.0, 0.0), |(n, d), (t, p)| (n + (p - t).powi(2), d + t * t));
    let rmse = (num / den).sqrt();
    assert!((fig("normal_rel_rmse") - rmse).abs() <= 1e-4 * rmse, "normal_rel_rmse {} against {rmse} from parity.csv", fig("normal_rel_rmse"));
    let (mt, mp) = (t.iter().sum::<f64>() / t.len() as f64, p.iter().sum::<f64>() / p.len() as f64);
    let ss_res: f64 = t.iter().zip(&p).map(|(t, p)| (t - p).powi(2)).sum();
    let ss_tot: f64 = t.iter().map(|t| (t - mt).powi(2)).sum();
    let cov: f64 = t.iter().zip(&p).map(|(t, p)| (t - mt) * (p - mp)).sum();
    let pearson = cov / (ss_tot * p.iter().map(|p| (p - mp).powi(2)).sum::<f64>()).sqrt();
    assert!((fig("normal_r2") - (1.0 - ss_res / ss_tot)).abs() <= 1e-4, "normal_r2 {} against {}", fig("normal_r2"), 1.0 - ss_res / ss_tot);
    assert!((fig("normal_pearson") - pearson).abs() <= 1e-4, "normal_pearson {} against {pearson}", fig("normal_pearson"));
    assert!(fig("tangential_rel_rmse") > 0.0 && fig("npmncf_pearson") <= 1.0 && fig("npmncf_pearson") > 0.0, "{metrics}");
    // parity.csv has the tangential forces' magnitudes: |f_p - f_t| >= ||f_p| - |f_t||, so the
    // RMSE of the magnitudes (over the same contacts, those above 1% of the mean) bounds the
    // vector RMSE from below
    let (tt, pt): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (r[2], r[3])).unzip();
    let tmean = tt.iter().sum::<f64>() / tt.len() as f64;
    let (num, den) = tt.iter().zip(&pt).filter(|(t, _)| **t > 0.01 * tmean).fold((0.0, 0.0), |(n, d), (t, p)| (n + (p - t).powi(2), d + t * t));
    let magnitude_rmse = (num / den).sqrt();
    assert!(magnitude_rmse > 0.0 && fig("tangential_rel_rmse") >= magnitude_rmse * (1.0 - 1e-6), "tangential_rel_rmse {} below the RMSE of the magnitudes {magnitude_rmse}", fig("tangential_rel_rmse"));
    assert!(fig("native_vs_tch_max_rel") <= 1e-5, "native inference is the tch forward pass: {}", fig("native_vs_tch_max_rel"));
    // the command line's validation figures are the ones training stored in the model file
    assert_eq!(m.meta.metrics["val_normal_rel_rmse"], fig("normal_rel_rmse"), "train and eval compute the same figures");
}

/// The config of the rollout tests: M = 0, trained from positions alone (no force loss) with the
/// multi-step loss on the windows of the tiny runs.
fn rollout_config(unit: &str) -> String {
    let c = tiny_config(0, "epochs = 10\nbatch_graphs = 2\nlr = 3e-3\npatience = 50\nseed = 3\nthreads = 1\nforce_weight = 0.0\nrollout_steps = 3\nrollout_weight = 1.0\nrollout_decay = 0.5\nrollout_batch = 1");
    c.replacen("friction = true\n", &format!("friction = true\noutput_unit = \"{unit}\"\n"), 1)
}

#[test]
fn rollout_loss_from_positions_alone_falls_and_tch_rollout_equals_native() {
    let _one_at_a_time = training_lock();
    use lammps_gnn::eval::rollout::{rollout, window_errors};
    use lammps_gnn::train::fit::tch_rollout;
    // the outputs in the force scale, in the contact load and in the tangential load (whose
    // scales the differentiable rollout computes from its own positions and velocities)
    for unit in ["force_scale", "contact_load", "tangential_load"] {
        let text = rollout_config(unit);
        let cfg = Config::parse(&text).unwrap();
        let set = load(data(), &cfg.select).unwrap();
        let dir = scratch(&format!("training_rollout_{unit}"));
        let out = dir.join("rollout.gnn");
        let rep = train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
        assert!(rep.last_train_loss < 0.5 * rep.first_train_loss, "rollout loss fell: {:?}", rep.history);
        let model = Model::load(&out).unwrap();
        assert!(serde_json::to_string(&model.meta.output_unit).unwrap().contains(unit), "{:?}", model.meta.output_unit);
        let r = model.meta.rollout.expect("the file says the model was trained on rollouts");
        assert_eq!((r.steps, r.dt_min), (3, model.meta.dt), "K and the windows' timestep");
        assert!(model.meta.dt > 0.0 && model.meta.integrator.contains("Verlet"), "{} {}", model.meta.dt, model.meta.integrator);

        // the differentiable rollout of training and the native one follow the same trajectory:
        // with the trained f32 weights promoted to f64 (exactly), to f64 round-off; in f32, each
        // within f32 round-off of that exact trajectory (the two f32 rollouts sum in different
        // orders: torch's GEMM, the native FMA chains; their mutual distance depends on the CPU's
        // kernels, 5.5e-6 to 1.5e-5 of the displacement measured on one AVX2 machine, 2026-12-23,
        // each about 8e-6 from the exact one)
        let run = set.runs.iter().find(|r| r.seed == 14).unwrap();
        let (w, acc) = run.window.as_ref().unwrap();
        let fs = |r: f64| run.model.normal.force_scale(r);
        let k = 3;
        let exact = promoted_to_f64(Model::load(&out).unwrap());
        let reference: Vec<Vec<[f64; 3]>> = rollout(&exact, w, 1, k, &fs, &[]).into_iter().map(|st| st.x).collect();
        // the largest |f(step, atom, component)| over the k steps
        let largest = |f: &dyn Fn(usize, usize, usize) -> f64| (0..k).flat_map(|s| (0..w.radius.len()).flat_map(move |a| (0..3).map(move |d| (s, a, d)))).map(|(s, a, d)| f(s, a, d).abs()).fold(0.0, common::nan_max);
        let scale = largest(&|s, a, d| reference[s][a][d] - w.calls[1].x[a][d]);
        // the largest distance from the exact trajectory, over the displacement from the start
        // (not the absolute positions)
        let off = |x: &[Vec<[f64; 3]>]| largest(&|s, a, d| x[s][a][d] - reference[s][a][d]) / scale;
        let tch_exact = off(&tch_rollout(&exact, w, 1, k, &fs));
        let native = off(&rollout(&model, w, 1, k, &fs, &[]).into_iter().map(|st| st.x).collect::<Vec<_>>());
        let tch = off(&tch_rollout(&model, w, 1, k, &fs));
        eprintln!("rollout training ({unit}): loss {:.3e} -> {:.3e}; from the f64 rollout, of the displacement: tch f64 {tch_exact:.2e}, native f32 {native:.2e}, tch f32 {tch:.2e}", rep.first_train_loss, rep.last_train_loss);
        // positions of about 1e-2 m carry displacements of about 1e-7 m: f64 round-off of the
        // positions is about 1e-11 of the displacement per operation (1.0e-9 measured)
        assert!(scale > 0.0 && tch_exact < 1e-7, "{unit}: native vs tch rollout in f64: {tch_exact:e} of the displacement {scale:e}");
        assert!(native < 1e-4 && tch < 1e-4, "f32 rollouts off the exact one: native {native:e}, tch {tch:e} of the displacement {scale:e}");

        // the window figures: the one-step rollout error, scaled by dt^2 sigma_a, is the one-step
        // acceleration error (the k = 1 term of the loss is the acceleration loss)
        let e = window_errors(&model, w, acc, k, &fs, &[]);
        assert_eq!(e.rollout_steps, k);
        assert!(e.accel_rel_rmse > 0.0 && e.rollout_rel > 0.0 && e.rollout_max_diam > 0.0, "{e:?}");
        let e1 = window_errors(&model, w, acc, 1, &fs, &[]);
        assert!((e1.rollout_rel - e1.accel_rel_rmse).abs() <= 1e-6 * e1.accel_rel_rmse, "one-step rollout {} against acceleration error {}", e1.rollout_rel, e1.accel_rel_rmse);
    }
}

/// A copy of the tiny data set in a scratch folder, and the name of its run of `seed`.
fn data_copy(name: &str, seed: i64) -> (PathBuf, String) {
    let out = scratch(name);
    assert!(Command::new("cp").arg("-a").arg(format!("{}/.", data().display())).arg(&out).status().unwrap().success());
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let run = m["runs"].as_object().unwrap().iter().find(|(_, r)| r["params"]["seed"] == seed).map(|(k, _)| k.clone()).unwrap();
    (out, run)
}

/// `gnn-train train` on `data` with the training settings `train` (M = 1), in scratch folder
/// `name`; whether it succeeded, and stdout + stderr.
fn cli_train(name: &str, data: &std::path::Path, train: &str) -> (bool, String) {
    let dir = scratch(name);
    let cfg = dir.join("cfg.toml");
    std::fs::write(&cfg, tiny_config(1, train)).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_gnn-train"))
        .args(["train", "--data", data.to_str().unwrap(), "--config", cfg.to_str().unwrap(), "--out", dir.join("m.gnn").to_str().unwrap()])
        .output()
        .unwrap();
    let t = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(!t.contains("panicked"), "{t}");
    (o.status.success(), t)
}

const QUICK: &str = "epochs = 2\nbatch_graphs = 2\nlr = 3e-3\nseed = 3\nthreads = 1";

#[test]
fn gnn_train_refuses_a_run_file_that_does_not_match_the_manifest() {
    let (out, run) = data_copy("training_tampered", 11);
    let f = out.join("runs").join(&run).join("run.safetensors");
    let mut b = std::fs::read(&f).unwrap();
    let k = b.len() - 5;
    b[k] ^= 0x01; // one bit of a value: the file still reads, with another number in it
    std::fs::write(&f, &b).unwrap();
    let (ok, t) = cli_train("training_tampered_cli", &out, QUICK);
    assert!(!ok, "{t}");
    assert!(t.contains(&format!("run {run}: {} does not match the data set's manifest", f.display())), "{t}");
    assert!(!t.contains("train: epoch"), "refused before training: {t}");
}

/// Sets element 0 of tensor `name` of a run file to NaN and records the new file in the
/// manifest, as if the generator had written it so.
fn plant_nan(out: &std::path::Path, run: &str, name: &str) {
    use safetensors::tensor::{SafeTensors, TensorView};
    use sha2::{Digest, Sha256};
    let rel = format!("runs/{run}/run.safetensors");
    let f = out.join(&rel);
    let bytes = std::fs::read(&f).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let meta = SafeTensors::read_metadata(&bytes).unwrap().1.metadata().clone();
    let mut owned: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = st.tensors().into_iter().map(|(n, v)| (n, v.dtype(), v.shape().to_vec(), v.data().to_vec())).collect();
    let t = owned.iter_mut().find(|t| t.0 == name).unwrap();
    t.3[..8].copy_from_slice(&f64::NAN.to_le_bytes());
    let views: Vec<(String, TensorView)> = owned.iter().map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap())).collect();
    let new = safetensors::serialize(views, meta).unwrap();
    std::fs::write(&f, &new).unwrap();
    let mp = out.join("manifest.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&mp).unwrap()).unwrap();
    let sha: String = Sha256::digest(&new).iter().map(|b| format!("{b:02x}")).collect();
    m["runs"][run]["files"][&rel] = serde_json::json!({"sha256": sha, "bytes": new.len()});
    std::fs::write(&mp, serde_json::to_string(&m).unwrap()).unwrap();
}

#[test]
fn gnn_train_refuses_non_finite_data_naming_the_run() {
    let (out, run) = data_copy("training_nan", 11);
    plant_nan(&out, &run, "snap/force");
    let (ok, t) = cli_train("training_nan_cli", &out, QUICK);
    assert!(!ok, "{t}");
    assert!(t.contains(&format!("run {run}: ")) && t.contains("tensor snap/force holds a non-finite value NaN at index [0, 0, 0]"), "{t}");
    assert!(!t.contains("train: epoch"), "refused before training: {t}");
}

#[test]
fn gnn_train_stops_on_a_non_finite_loss_naming_the_epoch() {
    // a learning rate that blows the weights up: the loss turns non-finite within an epoch or two
    let (ok, t) = cli_train("training_nan_loss", data(), "epochs = 5\nbatch_graphs = 2\nlr = 1e30\nseed = 3\nthreads = 1");
    assert!(!ok, "{t}");
    let line = t.lines().find(|l| l.starts_with("gnn-train: ERROR: epoch ")).unwrap_or_else(|| panic!("no error naming the epoch: {t}"));
    assert!(line.contains(" loss ") && (line.contains(" is NaN") || line.contains(" is inf") || line.contains(" is -inf")) && line.contains("training stopped"), "{line}");
    assert!(!t.contains("cannot read model file"), "{t}");
}

#[test]
fn zero_epochs_is_a_configuration_error() {
    let (ok, t) = cli_train("training_zero_epochs", data(), &QUICK.replace("epochs = 2", "epochs = 0"));
    assert!(!ok, "{t}");
    assert!(t.contains("cfg.toml: train.epochs = 0: at least one epoch is needed"), "{t}");
    assert!(!t.contains("cannot read model file"), "{t}");
}

/// A coarse-step model (stride 20: one step spans 20 timesteps of the tiny runs) trained on the
/// strided trajectories with the rollout and stress losses: the file says what it is, `gnn-train
/// describe` prints it, and pair gnn runs it at its timestep only.
#[test]
fn coarse_model_trains_on_the_trajectories_and_runs_at_its_timestep_only() {
    let _one_at_a_time = training_lock();
    let text = tiny_config(0, "epochs = 3\nbatch_graphs = 2\nlr = 3e-3\npatience = 50\nseed = 5\nthreads = 1\nforce_weight = 0.1\nrollout_steps = 3\nrollout_weight = 1.0\nrollout_decay = 0.8\nrollout_batch = 2\nstress_weight = 1.0")
        .replace("friction = true\n", "friction = true\nstride = 20\n");
    let cfg = Config::parse(&text).unwrap();
    let set = load(data(), &cfg.select).unwrap();
    let dir = scratch("training_coarse");
    let out = dir.join("coarse.gnn");
    let mut lines = vec![];
    train(&set, &cfg, &text, &out, "test", None, &mut |l| lines.push(l.to_string())).unwrap();
    assert!(lines.iter().any(|l| l.contains("rollout loss: K = 3, stride 20")), "{lines:?}");
    assert!(lines.iter().any(|l| l.contains("coarse-step model: no accuracy floor")), "{lines:?}");
    let model = Model::load(&out).unwrap();
    let r = model.meta.rollout.unwrap();
    assert_eq!((model.meta.stride(), r.steps), (20, 3));
    assert!((r.dt_min - 20.0 * set.dt).abs() <= 1e-12 * r.dt_min && r.dt_max == r.dt_min, "the coarse timestep {} is 20 x {}", r.dt_min, set.dt);
    assert!(model.meta.accuracy_floor.is_none());
    for k in ["E", "nu", "e", "mu", "rmin", "rmax", "density", "rate", "delta_over_r"] {
        let [lo, hi] = model.meta.trained_ranges[k];
        assert!(lo <= hi && lo.is_finite(), "{k}: {lo} {hi}");
    }
    assert_eq!(model.meta.trained_ranges["mu"], [0.5, 0.5], "the tiny training run has mu 0.5");

    let bin = PathBuf::from(env!("CARGO_BIN_EXE_gnn-train"));
    let o = Command::new(&bin).args(["describe", "--model", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // issue 17's form, `describe MODEL --json`, prints the same; a second model is refused
    let bare = Command::new(&bin).args(["describe", out.to_str().unwrap(), "--json"]).output().unwrap();
    assert!(bare.status.success() && bare.stdout == o.stdout, "{}", String::from_utf8_lossy(&bare.stderr));
    let twice = Command::new(&bin).args(["describe", out.to_str().unwrap(), "--model", out.to_str().unwrap()]).output().unwrap();
    let msg = String::from_utf8_lossy(&twice.stderr);
    assert!(!twice.status.success() && msg.contains("--model given twice"), "{msg}");
    assert_eq!((d["coarse"].as_bool(), d["stride"].as_u64(), d["dimension"].as_u64()), (Some(true), Some(20), Some(3)));
    assert_eq!(d["timestep"]["min"].as_f64(), Some(r.dt_min));
    assert_eq!(d["edge_features"].as_array().unwrap().len(), model.meta.edge_features.len());
    assert!(d["feature_ranges"]["delta_over_r"][1].as_f64().unwrap() > 0.0 && d["trained_ranges"]["E"][0].as_f64() == Some(1e7));
    assert!(d["fallback_law"].as_str().unwrap().starts_with("hertz/material"));
    // its figures are those of its own steps on the coarse windows
    let o = Command::new(&bin).args(["eval", "--model", out.to_str().unwrap(), "--data", data().to_str().unwrap(), "--split", "val"]).output().unwrap();
    let t = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{t}{}", String::from_utf8_lossy(&o.stderr));
    let ev: serde_json::Value = serde_json::from_str(&t[t.find('{').unwrap()..]).unwrap();
    let e3 = ev["coarse_rollout3_max_error_diameters"].as_f64().unwrap_or_else(|| panic!("{t}"));
    assert!(e3 > 0.0 && e3.is_finite() && ev.get("rollout4_rel").is_none(), "{t}");

    // the training rollout caps the tangential force as pair gnn does at the coarse timestep:
    // a bound far above changes nothing, mu = 0 removes the tangential forces
    {
        use lammps_gnn::train::fit::tch_net_of;
        use lammps_gnn::train::rollout::{rollout, RolloutBatch};
        use lammps_gnn::train::stats::Stats;
        let run = set.runs.iter().find(|r| r.seed == 11).unwrap();
        let w = &run.coarse[1].0;
        let fs = |_: usize, reff: f64| run.model.normal.force_scale(reff);
        let (_vs, net, kind) = tch_net_of(&model);
        let st = Stats::of_model(&model);
        let go = |cap: Option<f64>| -> Vec<f64> {
            let b = RolloutBatch::new(&[(w, 1)], 3, 1.0, &fs, &[0]);
            let b = match cap { Some(mu) => b.with_coulomb_cap(&[mu], 0.0), None => b };
            let xs = tch::no_grad(|| rollout(&net, &b, &st, true, kind));
            Vec::<f64>::try_from(&xs[2].flatten(0, -1)).unwrap()
        };
        let (free, loose, none) = (go(None), go(Some(1e12)), go(Some(0.0)));
        assert_eq!(free, loose, "a bound no force reaches changes nothing");
        let moved = free.iter().zip(&none).map(|(a, b)| (a - b).abs()).fold(0.0, common::nan_max);
        assert!(moved > 0.0, "mu = 0 removes the tangential forces, which moved the particles");
    }

    // pair gnn: refused at the runs' own timestep (0.1 T_R), runs at 20 times it
    let runs = data().join("runs");
    let packing = std::fs::read_dir(&runs).unwrap().map(|e| e.unwrap().path()).find(|p| {
        let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p.join("result.json")).unwrap()).unwrap();
        r["params"]["seed"] == 11
    }).unwrap().join("packing.data");
    let decks = root().join("lammps-inputs/uniaxial");
    let vars = |frac: &str, strain: &str| -> Vec<(String, String)> {
        [("packing", packing.to_str().unwrap()), ("decks", decks.to_str().unwrap()), ("dtfrac", frac), ("strain", strain), ("K", "1000000000"),
         ("n0", "0"), ("pstyle", "gnn"), ("gnnmodel", out.to_str().unwrap()), ("gnnstats", "1"), ("out", "c")]
            .iter().map(|(a, b)| (a.to_string(), b.to_string())).collect()
    };
    let call = |v: Vec<(String, String)>| {
        let refs: Vec<(&str, &str)> = v.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        run_lammps(&dir, &decks.join("compress.in"), &refs)
    };
    let fine = call(vars("0.1", "1e-4"));
    assert!(!fine.ok, "{}", fine.output);
    let e = error_line(&fine.output).unwrap();
    assert!(e.contains("coarse-step model of stride 20") && e.contains(&format!("{}", r.dt_min).chars().take(6).collect::<String>()), "{e}");
    // 30 coarse steps at 2 T_R (strain = steps x rate x dt)
    let strain = format!("{:e}", 30.0 * r.dt_min);
    let coarse = call(vars("2.0", &strain));
    assert!(coarse.ok, "{}", coarse.output);
    assert!(coarse.output.contains("compress: 30 steps"), "{}", coarse.output);
    let stats = read_rows(&dir.join("c.gnnstats"));
    let last = stats.last().unwrap();
    assert!(last[1] > 0.0 && last[2] <= last[1], "contacts {} and fallback {} counted", last[1], last[2]);

    // a closed periodic box at the coarse timestep, particles given random velocities: one
    // force per contact (+f on i, -f on j, clamped or capped included) keeps the total momentum
    let deck = format!(
        "units si\ndimension 3\nboundary p p p\natom_style sphere\natom_modify map array\ncomm_modify vel yes\nnewton on\nread_data {}\n\
         pair_style gnn {}\ntimestep {:.17e}\nneighbor 0.4e-3 bin\nneigh_modify delay 0 every 1 check yes\n\
         velocity all create 1e12 4 loop geom\nfix nve all nve/sphere\n\
         variable mvx atom mass*vx\nvariable mvy atom mass*vy\nvariable mvz atom mass*vz\nvariable am atom mass*sqrt(vx*vx+vy*vy+vz*vz)\n\
         compute p all reduce sum v_mvx v_mvy v_mvz v_am\ncompute pg all pair gnn\n\
         thermo_style custom step c_p[1] c_p[2] c_p[3] c_p[4] c_pg[1] c_pg[2]\nthermo_modify format float %.17g\nthermo 50\nrun 200\n",
        packing.display(), out.display(), r.dt_min
    );
    let free = run_deck_text(&dir, &deck, &[]);
    assert!(free.ok, "{}", free.output);
    let (cols, rows) = thermo(&free.output);
    assert_eq!(cols[1], "c_p[1]", "{cols:?}");
    let (first, lastrow) = (&rows[0], rows.last().unwrap());
    assert!(lastrow[5] > 0.0, "contacts in the free run: {lastrow:?}");
    for k in 1..4 {
        let drift = (lastrow[k] - first[k]).abs();
        assert!(drift <= 1e-12 * first[4], "momentum component {k}: drift {drift:e} of sum m|v| = {:e} over 200 coarse steps", first[4]);
    }
}

/// The f32 model `m` with its weights promoted to f64 (exactly) and inference in f64.
fn promoted_to_f64(mut m: Model) -> Model {
    use lammps_gnn::model::file::Weights;
    use lammps_gnn::model::network::{Linear, Mlp, Network};
    let Weights::F32(n) = &m.net else { panic!("an f32 model") };
    let mlps = n.mlps.iter().map(|p| Mlp { layers: p.layers.iter().map(|l| Linear::new(l.w.mapv(f64::from), l.b.mapv(f64::from))).collect(), norm: p.norm.as_ref().map(|(g, b)| (g.mapv(f64::from), b.mapv(f64::from))) }).collect();
    m.net = Weights::F64(Network { arch: n.arch, mlps });
    m.meta.dtype = "f64".into();
    m
}
