//! gnn-train: train the GNN contact model on a `scripts/generate` data set, evaluate it, and
//! benchmark native inference.
//!
//!   gnn-train train --data DIR --config FILE --out MODEL.gnn [--init MODEL.gnn (start from its weights)]
//!   gnn-train eval  --model MODEL.gnn --data DIR [--split test|val|train] [--out DIR]
//!   gnn-train eval  --model MODEL.gnn --run RUN.safetensors [--out DIR]   (every snapshot of one run)
//!   gnn-train calibrate --model MODEL.gnn --data DIR [--tol 0.1]   (the accuracy floor of
//!                   lammps_gnn::eval::accuracy on the val split, written into the model file;
//!                   `train` does this itself)
//!   gnn-train bench --model MODEL.gnn --data DIR [--runs 5]

use lammps_gnn::dataset::graph::{batch_labelled, LabelledGraph};
use lammps_gnn::eval::accuracy::{measure_floor, LOAD_FLOOR_TOL};
use lammps_gnn::eval::metrics::evaluate;
use lammps_gnn::eval::rollout::window_errors;
use lammps_gnn::model::file::store_accuracy_floor;
use lammps_gnn::model::file::Weights;
use lammps_gnn::model::kernels::gemm_probe;
use lammps_gnn::model::network::{EdgePassBuffers, Network, Real, CHUNK};
use lammps_gnn::model::Model;
use lammps_gnn::train::data::{load, load_run, DataSet};
use lammps_gnn::train::fit::{split, tch_forward, train};
use lammps_gnn::train::Config;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn arg(args: &[String], key: &str) -> Option<String> {
    args.iter().position(|a| a == key).and_then(|k| args.get(k + 1).cloned())
}

fn need(args: &[String], key: &str) -> Result<String, String> {
    arg(args, key).ok_or_else(|| format!("missing {key}"))
}

fn code_version() -> String {
    std::process::Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "describe", "--always", "--dirty"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| env!("CARGO_PKG_VERSION").to_string())
}

/// Steps of the rollouts that `eval` reports on the windows of a split.
const EVAL_ROLLOUT_STEPS: usize = 4;

/// Figures of a model on a split: accuracy, native against tch forward passes, and on the split's
/// windows the one-step acceleration error and the K-step rollout error (positions alone).
fn figures(model: &Model, graphs: &[&LabelledGraph], data: &DataSet, windows: &[usize]) -> BTreeMap<String, f64> {
    let preds: Vec<_> = graphs.iter().map(|g| model.predict(&g.graph)).collect();
    let mut m = evaluate(graphs, &preds);
    // native inference against the tch forward pass of the same weights
    let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
    for g in graphs.iter().map(|g| &g.graph) {
        let a = model.forward_normalised(g);
        let b = tch_forward(model, g);
        for (x, y) in a.iter().zip(b.iter()) {
            worst = worst.max((x - y).abs());
            scale = scale.max(y.abs());
        }
    }
    m.insert("native_vs_tch_max_rel".into(), worst / scale);
    let inside: usize = graphs.iter().map(|g| model.inside_envelope(&g.graph, 0.0).iter().filter(|&&b| b).count()).sum();
    m.insert("inside_envelope_fraction".into(), inside as f64 / m["contacts"]);
    if !windows.is_empty() {
        let (mut acc, mut worst, mut rel) = (0.0f64, 0.0f64, 0.0f64);
        for &r in windows {
            let run = &data.runs[r];
            let (w, a) = run.window.as_ref().unwrap();
            let e = window_errors(model, w, a, EVAL_ROLLOUT_STEPS, &|reff| run.model.normal.force_scale(reff));
            acc = acc.max(e.accel_rel_rmse);
            worst = worst.max(e.rollout_max_diam);
            rel = rel.max(e.rollout_rel);
        }
        m.insert("window_accel_rel_rmse".into(), acc);
        m.insert(format!("rollout{EVAL_ROLLOUT_STEPS}_max_error_diameters"), worst);
        m.insert(format!("rollout{EVAL_ROLLOUT_STEPS}_rel"), rel);
    }
    m
}

fn write_parity(dir: &Path, model: &Model, graphs: &[&LabelledGraph]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let mut csv = String::from("fn_true,fn_pred,ft_true,ft_pred\n");
    for g in graphs {
        let p = model.predict(&g.graph);
        let t = &g.target_fn;
        for k in 0..t.len() {
            let (tt, pt) = match &g.target_ft {
                Some(ft) => ((0..3).map(|d| ft[[k, d]].powi(2)).sum::<f64>().sqrt(), p.ft[k].iter().map(|v| v * v).sum::<f64>().sqrt()),
                None => (0.0, 0.0),
            };
            csv += &format!("{:e},{:e},{:e},{:e}\n", t[k], p.fn_total[k], tt, pt);
        }
    }
    std::fs::write(dir.join("parity.csv"), csv).map_err(|e| e.to_string())
}

/// The graphs of one split and its runs with a window.
fn selected<'a>(which: &str, s: &lammps_gnn::train::fit::Splits<'a>) -> (Vec<&'a LabelledGraph>, Vec<usize>) {
    match which {
        "train" => (s.train.clone(), s.train_windows.clone()),
        "val" => (s.val.clone(), s.val_windows.clone()),
        _ => (s.test.clone(), s.test_windows.clone()),
    }
}

/// The median of `runs` timings of `f` [s].
fn median_seconds(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// `bench`: the network's FLOPs counted from its architecture, its rate on a batch of data-set
/// graphs with 1 and 2 threads, a plain GEMM of the same layer shapes measured in the same run
/// (one thread), and the whole prediction (features to forces).
fn bench<T: Real>(model: &Model, net: &Network<T>, g: &lammps_gnn::model::Graph, runs: usize) -> Result<(), String> {
    let a = &model.meta.arch;
    let (ne, nn) = (g.edge_i.len(), if a.message_passing > 0 { g.n_nodes } else { 0 });
    let (me, mn) = a.macs();
    let flops = 2.0 * (ne * me + nn * mn) as f64;
    println!(
        "bench: M = {}, H = {}, depth {}, {}: {} FLOP per contact, {} per node (linear layers); {ne} contacts, {nn} nodes: {:.3e} FLOP per pass",
        a.message_passing, a.latent, a.depth, model.meta.dtype, 2 * me, 2 * mn, flops
    );
    let ex = model.edge_norm.apply(g.edge_x.view()).mapv(|v| T::from(v).unwrap());
    let nx = model.node_norm.apply(g.node_x.view()).mapv(|v| T::from(v).unwrap());
    let probe: f64 = a.pass_layers().iter().map(|&(edge, k, n)| gemm_probe::<T>(if edge { ne } else { nn }, k, n, CHUNK, runs)).sum();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
        // a per-contact network as pair gnn runs it: buffers kept from pass to pass, on the
        // calling thread for one thread
        let mut bufs = EdgePassBuffers::default();
        let xs = ex.as_standard_layout();
        let t_net = median_seconds(runs, || {
            if a.message_passing == 0 {
                pool.install(|| net.forward_edges_into(xs.as_slice().expect("standard layout"), ne, &mut bufs, threads > 1));
                std::hint::black_box(&bufs.out);
            } else {
                pool.install(|| std::hint::black_box(net.forward(ex.view(), nx.view(), &g.edge_i, &g.edge_j, g.agg.as_deref())));
            }
        });
        let t_pred = median_seconds(runs, || {
            pool.install(|| std::hint::black_box(model.predict(g)));
        });
        let rate = flops / t_net / 1e9;
        let probe_note = if threads == 1 {
            format!("; GEMM probe of the same shapes {probe:.4} s = {:.1} GFLOP/s, network / probe {:.2}", flops / probe / 1e9, probe / t_net)
        } else {
            String::new()
        };
        println!(
            "bench: {threads} thread(s): network {t_net:.4} s = {rate:.1} GFLOP/s{probe_note}; prediction (normalisation to forces) {t_pred:.4} s = {:.3e} contacts/s (medians of {runs})",
            ne as f64 / t_pred
        );
    }
    Ok(())
}

fn run(args: &[String]) -> Result<(), String> {
    let cmd = args.first().map(String::as_str).unwrap_or("");
    match cmd {
        "train" => {
            let data_dir = PathBuf::from(need(args, "--data")?);
            let cfg_path = need(args, "--config")?;
            let out = PathBuf::from(need(args, "--out")?);
            let text = std::fs::read_to_string(&cfg_path).map_err(|e| format!("{cfg_path}: {e}"))?;
            let cfg = Config::parse(&text).map_err(|e| format!("{cfg_path}: {e}"))?;
            let t0 = Instant::now();
            let data = load(&data_dir, &cfg.select)?;
            let sp = split(&data, &cfg)?;
            println!(
                "train: {} runs ({} train / {} val / {} test snapshots), {} contacts in training, model M = {} H = {} depth {}",
                data.runs.len(),
                sp.train.len(),
                sp.val.len(),
                sp.test.len(),
                sp.train.iter().map(|g| g.graph.edge_i.len()).sum::<usize>(),
                cfg.model.message_passing,
                cfg.model.latent,
                cfg.model.depth
            );
            let init = match arg(args, "--init") {
                Some(p) => Some(Model::load(Path::new(&p)).map_err(|e| e.to_string())?),
                None => None,
            };
            let rep = train(&data, &cfg, &text, &out, &code_version(), init.as_ref(), &mut |l| println!("train: {l}"))?;
            let model = Model::load(&out).map_err(|e| e.to_string())?;
            let mut m = BTreeMap::new();
            m.insert("train_seconds".to_string(), rep.seconds);
            m.insert("epochs".to_string(), rep.epochs as f64);
            m.insert("first_train_loss".to_string(), rep.first_train_loss);
            m.insert("last_train_loss".to_string(), rep.last_train_loss);
            for (name, gs, ws) in [("val", &sp.val, &sp.val_windows), ("test", &sp.test, &sp.test_windows)] {
                if gs.is_empty() {
                    continue;
                }
                for (k, v) in figures(&model, gs, &data, ws) {
                    m.insert(format!("{name}_{k}"), v);
                }
            }
            lammps_gnn::model::file::update_metrics(&out, &m).map_err(|e| e.to_string())?;
            println!("train: wrote {} after {:.0} s (best epoch {} of {})", out.display(), t0.elapsed().as_secs_f64(), rep.best_epoch, rep.epochs);
            println!("{}", serde_json::to_string_pretty(&m).unwrap());
            Ok(())
        }
        "eval" => {
            let model_path = PathBuf::from(need(args, "--model")?);
            let model = Model::load(&model_path).map_err(|e| e.to_string())?;
            let cfg = Config::parse(&model.meta.train_config)?;
            // one converted run (all its snapshots and its window), or a split of a data set
            let run = arg(args, "--run");
            let data = match &run {
                Some(r) => load_run(Path::new(r), &cfg.select)?,
                None => load(&PathBuf::from(need(args, "--data")?), &cfg.select)?,
            };
            let sp;
            let (gs, ws) = if run.is_some() {
                (data.runs[0].graphs.iter().collect(), if data.runs[0].window.is_some() { vec![0] } else { vec![] })
            } else {
                sp = split(&data, &cfg)?;
                let which = arg(args, "--split").unwrap_or_else(|| "test".into());
                let (gs, ws) = selected(&which, &sp);
                if gs.is_empty() {
                    return Err(format!("the {which} split is empty"));
                }
                (gs, ws)
            };
            let m = figures(&model, &gs, &data, &ws);
            if let Some(dir) = arg(args, "--out") {
                let dir = PathBuf::from(dir);
                write_parity(&dir, &model, &gs)?;
                std::fs::write(dir.join("metrics.json"), serde_json::to_string_pretty(&m).unwrap()).map_err(|e| e.to_string())?;
                let py = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
                let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/plot_parity.py");
                let st = std::process::Command::new(py).arg(script).arg(dir.join("parity.csv")).arg(dir.join("parity.png")).status();
                if !matches!(st, Ok(s) if s.success()) {
                    eprintln!("eval: parity plot not made (python/matplotlib missing?)");
                }
            }
            println!("{}", serde_json::to_string_pretty(&m).unwrap());
            Ok(())
        }
        "calibrate" => {
            // the accuracy floor of an existing model on its validation split, written into it
            let model_path = PathBuf::from(need(args, "--model")?);
            let model = Model::load(&model_path).map_err(|e| e.to_string())?;
            let cfg = Config::parse(&model.meta.train_config)?;
            let data = load(&PathBuf::from(need(args, "--data")?), &cfg.select)?;
            let sp = split(&data, &cfg)?;
            if sp.val.is_empty() {
                return Err("the val split is empty".into());
            }
            let tol = match arg(args, "--tol") {
                Some(t) => t.parse::<f64>().map_err(|_| format!("--tol {t}: not a number"))?,
                None => LOAD_FLOOR_TOL,
            };
            let f = measure_floor(&model, &sp.val, tol);
            store_accuracy_floor(&model_path, f).map_err(|e| e.to_string())?;
            println!("calibrate: {}: {}", model_path.display(), serde_json::to_string(&f).unwrap());
            Ok(())
        }
        "bench" => {
            let model = Model::load(&PathBuf::from(need(args, "--model")?)).map_err(|e| e.to_string())?;
            let cfg = Config::parse(&model.meta.train_config)?;
            let data = load(&PathBuf::from(need(args, "--data")?), &cfg.select)?;
            let runs: usize = arg(args, "--runs").and_then(|s| s.parse().ok()).unwrap_or(5);
            let all: Vec<&LabelledGraph> = data.runs.iter().flat_map(|r| r.graphs.iter()).take(8).collect();
            let g = batch_labelled(&all).graph;
            match &model.net {
                Weights::F32(net) => bench(&model, net, &g, runs),
                Weights::F64(net) => bench(&model, net, &g, runs),
            }
        }
        _ => Err("usage: gnn-train train|eval|calibrate|bench ... (see the source header)".into()),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = run(&args) {
        eprintln!("gnn-train: ERROR: {e}");
        std::process::exit(1);
    }
}
