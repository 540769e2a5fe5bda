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
//!
//! `gnn-train --help` prints the usage made from [`COMMANDS`], which also drives the argument
//! checks: every option is checked (known, given once, with a value, the value usable) before any
//! work starts; a bad argument exits with code 2 and a message naming it.

use lammps_gnn::dataset::graph::{batch_labelled, LabelledGraph};
use lammps_gnn::eval::accuracy::{measure_floor_in_bins, LOAD_FLOOR_BINS, LOAD_FLOOR_TOL};
use lammps_gnn::eval::metrics::evaluate;
use lammps_gnn::eval::rollout::window_errors;
use lammps_gnn::train::fit::rollout_windows;
use lammps_gnn::model::file::store_accuracy_floor;
use lammps_gnn::model::file::Weights;
use lammps_gnn::model::kernels::gemm_probe;
use lammps_gnn::model::network::{EdgePassBuffers, GraphPassBuffers, Network, Real, CHUNK};
use lammps_gnn::model::Model;
use lammps_gnn::train::data::{load, load_run, DataSet};
use lammps_gnn::train::fit::{split, tch_forward, train};
use lammps_gnn::train::Config;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What an option's value must be; checked before any work starts.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// An existing data set folder (with manifest.json).
    DataSet,
    /// An existing readable file.
    File,
    /// A model file to write: not a folder, its folder made if missing.
    NewFile,
    /// A folder to write into: not a file, made if missing.
    OutDir,
    /// One of the listed words.
    Word(&'static [&'static str]),
    /// A whole number >= 1.
    Count,
    /// A finite number > 0.
    Positive,
    /// A finite number >= 0.
    NonNegative,
    /// A whole number >= 0 (a timestep).
    Step,
}

struct Opt {
    flag: &'static str,
    value: &'static str,
    kind: Kind,
    required: bool,
    help: &'static str,
}

struct Cmd {
    name: &'static str,
    help: &'static str,
    opts: &'static [Opt],
}

const fn opt(flag: &'static str, value: &'static str, kind: Kind, required: bool, help: &'static str) -> Opt {
    Opt { flag, value, kind, required, help }
}

const SPLITS: &[&str] = &["test", "val", "train"];

/// The subcommands and their options: the usage text and the argument checks are made from it.
const COMMANDS: &[Cmd] = &[
    Cmd {
        name: "train",
        help: "train a model on a scripts/generate data set (the best by validation loss is written, with its accuracy floor)",
        opts: &[
            opt("--data", "DIR", Kind::DataSet, true, "data set folder (scripts/generate --out)"),
            opt("--config", "FILE", Kind::File, true, "training configuration (TOML, scripts/configs/*.toml; extends = \"other.toml\" starts it from another)"),
            opt("--out", "MODEL.gnn", Kind::NewFile, true, "model file to write"),
            opt("--init", "MODEL.gnn", Kind::File, false, "start from this model's weights and normalisation"),
        ],
    },
    Cmd {
        name: "eval",
        help: "a model's figures on a split of a data set, or on every snapshot of one run file",
        opts: &[
            opt("--model", "MODEL.gnn", Kind::File, true, "model file"),
            opt("--data", "DIR", Kind::DataSet, false, "data set folder (or --run)"),
            opt("--run", "RUN.safetensors", Kind::File, false, "one converted run (or --data)"),
            opt("--split", "test|val|train", Kind::Word(SPLITS), false, "split of --data (default test)"),
            opt("--out", "DIR", Kind::OutDir, false, "write parity.csv, parity.png and metrics.json there (a kinematic model: kinematic.csv and metrics.json)"),
            opt("--noise", "X", Kind::NonNegative, false, "a kinematic model: position noise, a fraction of the radius (default: the model's training noise)"),
        ],
    },
    Cmd {
        name: "predict",
        help: "contact forces and NPMNCF of a snapshot from kinematics alone (a kinematic model): reads LAMMPS or LIGGGHTS text dumps, writes contacts.csv, particles.csv and the dumps particles.dump (per atom) and contacts.dump (dump local)",
        opts: &[
            opt("--model", "MODEL.gnn", Kind::File, true, "a kinematic model (trained with [select.kinematic])"),
            opt("--atoms", "DUMP", Kind::File, true, "per-atom dump with id, type, x y z (or xu, xs), radius (or diameter)"),
            opt("--step", "N", Kind::Step, false, "the frame of --atoms (default: its last)"),
            opt("--previous", "DUMP", Kind::File, false, "the previous snapshot (default: the frame before --step in --atoms)"),
            opt("--previous-step", "N", Kind::Step, false, "the frame of --previous (default: its last before --step)"),
            opt("--contacts", "LOCALDUMP", Kind::File, false, "the contact network as a dump local of atom ids (default: detected at the model's gap tolerance)"),
            opt("--gap", "X", Kind::NonNegative, false, "gap tolerance of the detected network, a fraction of a pair's mean radius (default: the model's)"),
            opt("--pressure", "P", Kind::Positive, false, "mean stress of the snapshot (compression > 0): forces in force units; without it, in multiples of the mean normal force"),
            opt("--units", "STYLE", Kind::Word(&["si", "lj", "real", "metal", "cgs", "electron", "micro", "nano"]), false, "LAMMPS units of the dumps (default si; must be the model's)"),
            opt("--out", "DIR", Kind::OutDir, true, "folder for the outputs"),
        ],
    },
    Cmd {
        name: "calibrate",
        help: "measure a model's accuracy floor on the val split and store it in the model file (train does this itself)",
        opts: &[
            opt("--model", "MODEL.gnn", Kind::File, true, "model file (rewritten with the floor)"),
            opt("--data", "DIR", Kind::DataSet, true, "data set folder"),
            opt("--tol", "X", Kind::Positive, false, "relative force error of the floor's bins (default 0.1)"),
            opt("--bins", "N", Kind::Count, false, "equal-count bins of delta/R over the val contacts (default 20)"),
        ],
    },
    Cmd {
        name: "describe",
        help: "what a model needs and knows, as JSON: dimension, units, timestep and coarse stride, features and their trained ranges, material and scene ranges, fallback law, training configuration, test figures",
        opts: &[
            opt("--model", "MODEL.gnn", Kind::File, true, "model file (or the bare word: describe MODEL.gnn [--json]; the output is JSON either way)"),
            opt("--card", "CARD.json", Kind::NewFile, false, "also write it as the model's card (the file named without its folder), atomically"),
        ],
    },
    Cmd {
        name: "bench",
        help: "native inference speed: FLOPs, GFLOP/s with 1 and 2 threads, a GEMM probe of the same shapes",
        opts: &[
            opt("--model", "MODEL.gnn", Kind::File, true, "model file"),
            opt("--data", "DIR", Kind::DataSet, true, "data set folder (its first 8 snapshots are the batch)"),
            opt("--runs", "N", Kind::Count, false, "timed repetitions (default 5)"),
        ],
    },
];

fn usage() -> String {
    let mut u = String::from("usage: gnn-train COMMAND [OPTIONS]   (gnn-train --help: this text)\n\ncommands:\n");
    for c in COMMANDS {
        let line: Vec<String> = c.opts.iter().map(|o| if o.required { format!("{} {}", o.flag, o.value) } else { format!("[{} {}]", o.flag, o.value) }).collect();
        u += &format!("\n  gnn-train {} {}\n      {}\n", c.name, line.join(" "), c.help);
        for o in c.opts {
            u += &format!("      {:<28} {}{}\n", format!("{} {}", o.flag, o.value), o.help, if o.required { " (required)" } else { "" });
        }
    }
    u
}

/// A command line that cannot be used: the message names the argument.
struct Usage(String);

/// `describe MODEL [--json]` in the options' form: a bare word (not an option's value) is the
/// model, `--model MODEL`; `--json` is accepted and changes nothing, since JSON is describe's
/// only output. Twice a model (a bare word and `--model`, or two words) is refused by `parse`.
fn describe_args(args: &[String]) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len() + 1);
    let mut k = 0;
    while k < args.len() {
        let a = &args[k];
        if a == "--json" {
            k += 1;
        } else if a.starts_with('-') {
            out.extend(args[k..(k + 2).min(args.len())].iter().cloned());
            k += 2;
        } else {
            out.extend(["--model".to_string(), a.clone()]);
            k += 1;
        }
    }
    out
}

/// The options of `args` (after the command) for `cmd`, every value checked: unknown, repeated
/// or value-less options, stray words and bad values are refused before any work starts.
fn parse(cmd: &Cmd, args: &[String]) -> Result<BTreeMap<&'static str, String>, Usage> {
    let bad = |m: String| Usage(format!("{}: {m}", cmd.name));
    let mut got: BTreeMap<&'static str, String> = BTreeMap::new();
    let describe_form;
    let args = if cmd.name == "describe" {
        describe_form = describe_args(args);
        &describe_form[..]
    } else {
        args
    };
    let mut k = 0;
    while k < args.len() {
        let a = &args[k];
        let Some(o) = cmd.opts.iter().find(|o| o.flag == a.as_str()) else {
            let known: Vec<&str> = cmd.opts.iter().map(|o| o.flag).collect();
            return Err(bad(if a.starts_with('-') { format!("unknown option {a:?} (options: {})", known.join(" ")) } else { format!("unexpected argument {a:?} (options: {})", known.join(" ")) }));
        };
        let v = match args.get(k + 1) {
            Some(v) if !v.starts_with("--") && !v.is_empty() => v.clone(),
            _ => return Err(bad(format!("{} needs a value ({})", o.flag, o.value))),
        };
        if got.insert(o.flag, v).is_some() {
            return Err(bad(format!("{} given twice", o.flag)));
        }
        k += 2;
    }
    // the values given first (the user's own words, as argparse does), then what is missing
    for o in cmd.opts {
        if let Some(v) = got.get(o.flag) {
            check_value(o, v).map_err(|m| bad(format!("{} {v}: {m}", o.flag)))?;
        }
    }
    for o in cmd.opts {
        if o.required && !got.contains_key(o.flag) {
            return Err(bad(format!("missing {} {}", o.flag, o.value)));
        }
    }
    if cmd.name == "eval" {
        if got.contains_key("--run") == got.contains_key("--data") {
            return Err(bad("give either --data DIR or --run RUN.safetensors".into()));
        }
        if got.contains_key("--run") && got.contains_key("--split") {
            return Err(bad("--split goes with --data, not with --run".into()));
        }
    }
    Ok(got)
}

fn check_value(o: &Opt, v: &str) -> Result<(), String> {
    let p = Path::new(v);
    match o.kind {
        Kind::DataSet => {
            if !p.is_dir() {
                return Err(if p.exists() { "not a folder".into() } else { "no such folder".into() });
            }
            if !p.join("manifest.json").is_file() {
                return Err("no manifest.json: not a scripts/generate data set".into());
            }
        }
        Kind::File => {
            if !p.exists() {
                return Err("no such file".into());
            }
            if !p.is_file() {
                return Err("not a regular file".into());
            }
            std::fs::File::open(p).map_err(|e| format!("cannot read: {e}"))?;
        }
        Kind::NewFile => {
            if p.is_dir() {
                return Err("is a folder, not a file name".into());
            }
            let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            writable_dir(dir)?;
        }
        Kind::OutDir => {
            if p.exists() && !p.is_dir() {
                return Err("exists and is not a folder".into());
            }
            writable_dir(p)?;
        }
        Kind::Word(words) => {
            if !words.contains(&v) {
                return Err(format!("must be one of {}", words.join(", ")));
            }
        }
        Kind::Count => {
            if !matches!(v.parse::<usize>(), Ok(n) if n >= 1) {
                return Err("not a whole number >= 1".into());
            }
        }
        Kind::Positive => {
            if !matches!(v.parse::<f64>(), Ok(x) if x > 0.0 && x.is_finite()) {
                return Err("not a finite number > 0".into());
            }
        }
        Kind::NonNegative => {
            if !matches!(v.parse::<f64>(), Ok(x) if x >= 0.0 && x.is_finite()) {
                return Err("not a finite number >= 0".into());
            }
        }
        Kind::Step => {
            if !matches!(v.parse::<i64>(), Ok(n) if n >= 0) {
                return Err("not a timestep (a whole number >= 0)".into());
            }
        }
    }
    Ok(())
}

/// Makes `dir` (and its parents) if missing and checks that a file can be written in it.
fn writable_dir(dir: &Path) -> Result<(), String> {
    if dir.exists() && !dir.is_dir() {
        return Err(format!("{} is not a folder", dir.display()));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot make the folder {}: {e}", dir.display()))?;
    let probe = dir.join(format!(".gnn-train-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| format!("cannot write in {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// A checked option's value.
fn arg(o: &BTreeMap<&'static str, String>, key: &str) -> Option<String> {
    o.get(key).cloned()
}

fn need(o: &BTreeMap<&'static str, String>, key: &str) -> Result<String, String> {
    arg(o, key).ok_or_else(|| format!("missing {key}"))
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
    // a coarse model on its coarse windows, K of its own steps; else the dense window, 4 steps
    let stride = model.meta.stride();
    let (prefix, k) = if model.meta.is_coarse() { ("coarse_", model.meta.rollout.map_or(EVAL_ROLLOUT_STEPS, |r| r.steps)) } else { ("", EVAL_ROLLOUT_STEPS) };
    let mut any = false;
    let (mut acc, mut worst, mut rel) = (0.0f64, 0.0f64, 0.0f64);
    for &r in windows {
        let run = &data.runs[r];
        for (w, a) in rollout_windows(run, stride) {
            let e = window_errors(model, w, a, k, &|reff| run.model.normal.force_scale(reff), &run.material);
            acc = acc.max(e.accel_rel_rmse);
            worst = worst.max(e.rollout_max_diam);
            rel = rel.max(e.rollout_rel);
            any = true;
        }
    }
    if any {
        m.insert(format!("{prefix}window_accel_rel_rmse"), acc);
        m.insert(format!("{prefix}rollout{k}_max_error_diameters"), worst);
        m.insert(format!("{prefix}rollout{k}_rel"), rel);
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
        // a message-passing network as pair gnn runs it: the graph pass in kept buffers, every
        // contact decoded (the whole graph is the receptive field)
        let mut gbufs = GraphPassBuffers::default();
        let nxs = nx.as_standard_layout();
        let senders: Vec<bool> = g.agg.clone().unwrap_or_else(|| vec![true; ne]);
        let t_net = median_seconds(runs, || {
            if a.message_passing == 0 {
                pool.install(|| net.forward_edges_into(xs.as_slice().expect("standard layout"), ne, &mut bufs, threads > 1));
                std::hint::black_box(&bufs.out);
            } else {
                let (xe, xn) = (xs.as_slice().expect("standard layout"), nxs.as_slice().expect("standard layout"));
                pool.install(|| net.forward_graph_into(xe, ne, xn, nn, &g.edge_i, &g.edge_j, &senders, None, &mut gbufs, threads > 1, None));
                std::hint::black_box(&gbufs.out);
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

fn run(cmd: &str, args: &BTreeMap<&'static str, String>) -> Result<(), String> {
    match cmd {
        "train" => {
            let data_dir = PathBuf::from(need(args, "--data")?);
            let cfg_path = need(args, "--config")?;
            let out = PathBuf::from(need(args, "--out")?);
            let (cfg, text) = Config::load(Path::new(&cfg_path))?;
            let init = match arg(args, "--init") {
                Some(p) => Some(Model::load(Path::new(&p)).map_err(|e| format!("--init {p}: {e}"))?),
                None => None,
            };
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
            if model.meta.kinematic.is_some() {
                return kinematic_eval(&model, &cfg, args);
            }
            if args.contains_key("--noise") {
                return Err("--noise goes with a kinematic model".into());
            }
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
        "predict" => predict_command(args),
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
            let bins = match arg(args, "--bins") {
                Some(b) => b.parse::<usize>().ok().filter(|&b| b >= 2).ok_or_else(|| format!("--bins {b}: not a whole number of at least 2"))?,
                None => LOAD_FLOOR_BINS,
            };
            let f = measure_floor_in_bins(&model, &sp.val, tol, bins);
            store_accuracy_floor(&model_path, f).map_err(|e| e.to_string())?;
            println!("calibrate: {}: {}", model_path.display(), serde_json::to_string(&f).unwrap());
            Ok(())
        }
        "describe" => {
            let path = PathBuf::from(need(args, "--model")?);
            let model = Model::load(&path).map_err(|e| e.to_string())?;
            let d = describe(&path, &model)?;
            if let Some(card) = arg(args, "--card") {
                // a card travels with its model: the file by name, not by this machine's path
                let mut c = d.clone();
                c["file"] = serde_json::json!(path.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned()));
                write_text_atomic(Path::new(&card), &(serde_json::to_string_pretty(&c).unwrap() + "\n"))?;
            }
            // a closed pipe (describe | head) ends the output, not the program with a panic
            use std::io::Write;
            let _ = writeln!(std::io::stdout().lock(), "{}", serde_json::to_string_pretty(&d).unwrap());
            Ok(())
        }
        "bench" => {
            let model = Model::load(&PathBuf::from(need(args, "--model")?)).map_err(|e| e.to_string())?;
            let cfg = Config::parse(&model.meta.train_config)?;
            let data = load(&PathBuf::from(need(args, "--data")?), &cfg.select)?;
            let runs: usize = arg(args, "--runs").map_or(Ok(5), |s| s.parse().map_err(|_| format!("--runs {s}: not a whole number")))?;
            let all: Vec<&LabelledGraph> = data.runs.iter().flat_map(|r| r.graphs.iter()).take(8).collect();
            let g = batch_labelled(&all).graph;
            match &model.net {
                Weights::F32(net) => bench(&model, net, &g, runs),
                Weights::F64(net) => bench(&model, net, &g, runs),
            }
        }
        other => unreachable!("command {other} parsed"),
    }
}

/// `eval` of a kinematic model: figures of every snapshot of the split's runs, at the model's
/// training noise or --noise.
fn kinematic_eval(model: &Model, cfg: &Config, args: &BTreeMap<&'static str, String>) -> Result<(), String> {
    use lammps_gnn::eval::kinematic::{evaluate_run, figures_csv};
    let which = arg(args, "--split").unwrap_or_else(|| "test".into());
    let seeds = match which.as_str() {
        "test" => cfg.split.test_seeds.clone(),
        "val" => cfg.split.val_seeds.clone(),
        _ => vec![],
    };
    let noise = match arg(args, "--noise") {
        Some(v) => v.parse::<f64>().map_err(|_| format!("--noise {v}: not a number"))?,
        None => model.meta.kinematic.map_or(0.0, |k| k.position_noise),
    };
    let data = match arg(args, "--data") {
        Some(d) => PathBuf::from(d),
        None => return Err("a kinematic model is evaluated on a data set: give --data DIR".into()),
    };
    // the split's runs, read on their own (the noise is drawn here, not at training)
    let man: serde_json::Value = serde_json::from_slice(&std::fs::read(data.join("manifest.json")).map_err(|e| e.to_string())?).map_err(|e| format!("{}: {e}", data.display()))?;
    let runs = man["runs"].as_object().ok_or("manifest has no runs")?;
    let mut rows = vec![];
    for (name, rec) in runs {
        let p = &rec["params"];
        let seed = p["seed"].as_i64().unwrap_or(-1);
        let held = cfg.split.test_seeds.contains(&seed) || cfg.split.val_seeds.contains(&seed);
        let take = if which == "train" { !held } else { seeds.contains(&seed) };
        if !take {
            continue;
        }
        let set = lammps_gnn::train::data::load_one(&data, name, rec, &cfg.select)?;
        if let Some(run) = set {
            rows.extend(evaluate_run(model, name, &run, noise, seed as u64)?);
            eprintln!("eval: run {name} (seed {seed}): {} snapshots", run.snapshots() - 1);
        }
    }
    if rows.is_empty() {
        return Err(format!("the {which} split of {} holds no run of this model's selection", data.display()));
    }
    type Pick = dyn Fn(&lammps_gnn::eval::kinematic::SnapshotFigures) -> f64;
    // a NaN figure (a constant prediction has no Pearson) makes the minimum NaN, not better
    let worst = |f: &Pick| rows.iter().map(f).fold(f64::INFINITY, |a, b| if a.is_nan() || b.is_nan() { f64::NAN } else { a.min(b) });
    let mean = |f: &Pick| rows.iter().map(f).sum::<f64>() / rows.len() as f64;
    let mut m = BTreeMap::new();
    m.insert("noise".to_string(), noise);
    m.insert("snapshots".to_string(), rows.len() as f64);
    m.insert("npmncf_pearson_min".to_string(), worst(&|r| r.agreement.pearson));
    m.insert("npmncf_pearson_mean".to_string(), mean(&|r| r.agreement.pearson));
    m.insert("npmncf_r2_min".to_string(), worst(&|r| r.agreement.r2));
    m.insert("chain_overlap_min".to_string(), worst(&|r| r.agreement.chain_overlap));
    m.insert("chain_overlap_mean".to_string(), mean(&|r| r.agreement.chain_overlap));
    m.insert("force_rel_error_mean".to_string(), mean(&|r| r.agreement.force_rel_error));
    m.insert("force_rel_error_max".to_string(), -worst(&|r| -r.agreement.force_rel_error));
    m.insert("balanced_npmncf_pearson_min".to_string(), worst(&|r| r.balanced.pearson));
    m.insert("balanced_npmncf_pearson_mean".to_string(), mean(&|r| r.balanced.pearson));
    m.insert("balanced_npmncf_r2_min".to_string(), worst(&|r| r.balanced.r2));
    m.insert("balanced_chain_overlap_min".to_string(), worst(&|r| r.balanced.chain_overlap));
    m.insert("balanced_force_rel_error_mean".to_string(), mean(&|r| r.balanced.force_rel_error));
    if let Some(dir) = arg(args, "--out") {
        let dir = PathBuf::from(dir);
        write_text_atomic(&dir.join("kinematic.csv"), &figures_csv(&rows))?;
        write_text_atomic(&dir.join("metrics.json"), &(serde_json::to_string_pretty(&m).unwrap() + "\n"))?;
    }
    print!("{}", figures_csv(&rows));
    println!("{}", serde_json::to_string_pretty(&m).unwrap());
    Ok(())
}

/// `predict`: the contact forces of one snapshot from a kinematic model.
fn predict_command(args: &BTreeMap<&'static str, String>) -> Result<(), String> {
    use lammps_gnn::snapshot::{dump, predict, write};
    let t0 = Instant::now();
    let model_path = need(args, "--model")?;
    let model = Model::load(Path::new(&model_path)).map_err(|e| e.to_string())?;
    if model.meta.kinematic.is_none() {
        return Err(format!("--model {model_path}: a contact model (for pair gnn), not a kinematic model: predict needs a model trained with [select.kinematic]"));
    }
    if let Some(u) = arg(args, "--units") {
        if u != model.meta.units {
            return Err(format!("--units {u}: the model {model_path} was trained in units {}: convert the dumps", model.meta.units));
        }
    }
    let step = |k: &str| arg(args, k).map(|v| v.parse::<i64>().expect("checked"));
    let atoms = PathBuf::from(need(args, "--atoms")?);
    let cur = dump::read_atoms(&atoms, step("--step"))?;
    eprintln!("predict: read {} atoms of {} ({:.1} s)", cur.len(), cur.source, t0.elapsed().as_secs_f64());
    // the previous snapshot: --previous (its frame --previous-step, or its last frame before
    // --step), else the frame before --step in --atoms
    let prev_file = arg(args, "--previous").map(PathBuf::from).unwrap_or_else(|| atoms.clone());
    let prev_step = match step("--previous-step") {
        Some(s) => Some(s),
        None => dump::timesteps(&prev_file)?.into_iter().filter(|&s| s < cur.step).last(),
    };
    let prev = match (prev_step, args.contains_key("--previous")) {
        (Some(s), _) => dump::read_atoms(&prev_file, Some(s))?,
        (None, true) => dump::read_atoms(&prev_file, None)?,
        (None, false) => {
            return Err(format!(
                "--atoms {}: the model needs the previous snapshot (the incremental displacements): give --previous DUMP, or a dump with a frame before timestep {}",
                atoms.display(),
                cur.step
            ))
        }
    };
    if prev.step == cur.step && prev.pos == cur.pos {
        return Err(format!("{} and {} are the same snapshot: the previous one must come before it", prev.source, cur.source));
    }
    eprintln!("predict: previous snapshot {} ({:.1} s)", prev.source, t0.elapsed().as_secs_f64());
    let contacts = match arg(args, "--contacts") {
        Some(c) => Some(dump::read_contacts(Path::new(&c), Some(cur.step), &cur)?),
        None => None,
    };
    let pressure = arg(args, "--pressure").map(|v| v.parse::<f64>().expect("checked"));
    let gap = arg(args, "--gap").map(|v| v.parse::<f64>().expect("checked"));
    let p = predict::predict(&model, &cur, &prev, contacts.as_deref(), pressure, gap, &mut |l| eprintln!("predict: {l}"))?;
    if p.outside_envelope > 0 {
        eprintln!("predict: WARNING: {} of {} contacts have features outside the model's trained ranges (gnn-train describe lists them)", p.outside_envelope, p.edges.len());
    }
    let out = PathBuf::from(need(args, "--out")?);
    let files = write::write_prediction(&out, &cur, &p)?;
    let chains = p.npmncf.iter().filter(|v| v.is_some_and(|x| x > 1.0)).count();
    eprintln!("predict: wrote {} in {} ({:.1} s)", files.join(", "), out.display(), t0.elapsed().as_secs_f64());
    println!("predict: {} contacts, {} particles with NPMNCF > 1, forces in {}", p.edges.len(), chains, match p.units { predict::ForceUnits::Absolute => "force units", predict::ForceUnits::RelativeToMean => "multiples of the mean normal force" });
    Ok(())
}

/// Writes `text` to `path` atomically (`lammps_gnn::atomic_write`): never half a file.
fn write_text_atomic(path: &Path, text: &str) -> Result<(), String> {
    lammps_gnn::atomic_write::write_atomic(path, text.as_bytes()).map_err(|m| format!("{}: {m}", path.display()))
}

/// The JSON of `gnn-train describe` (with the sha256 of the model file's bytes, which ties a
/// card to its model).
fn describe(path: &Path, model: &Model) -> Result<serde_json::Value, String> {
    use serde_json::json;
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let file_sha256: String = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
    let m = &model.meta;
    let ranges = |names: &[String], min: &ndarray::Array1<f64>, max: &ndarray::Array1<f64>| -> serde_json::Map<String, serde_json::Value> {
        names.iter().enumerate().map(|(k, n)| (n.clone(), json!([min[k], max[k]]))).collect()
    };
    let (dt_min, dt_max) = m.rollout.map_or((m.dt, m.dt), |r| (r.dt_min, r.dt_max));
    let tests: serde_json::Map<String, serde_json::Value> = m.metrics.iter().filter(|(k, _)| k.starts_with("test_") || k.starts_with("val_")).map(|(k, v)| (k.clone(), json!(v))).collect();
    Ok(json!({
        "file": path.display().to_string(),
        "model_file_sha256": file_sha256,
        "dimension": m.dim,
        "units": m.units,
        "dtype": m.dtype,
        "architecture": {"latent": m.arch.latent, "depth": m.arch.depth, "message_passing": m.arch.message_passing},
        "friction": m.friction,
        "timestep": {
            "min": dt_min, "max": dt_max,
            "note": if m.is_coarse() { "pair gnn refuses any other timestep" } else if m.rollout.is_some() { "trained with rollouts: pair gnn refuses any other timestep" } else { "the training runs' timestep; other timesteps run (the model sees positions and velocities, not the step)" },
        },
        "stride": m.stride(),
        "coarse": m.is_coarse(),
        "training_data_timestep": m.dt,
        "integrator": m.integrator,
        "edge_features": m.edge_features,
        "node_features": m.node_features,
        "outputs": m.outputs,
        // a kinematic model's outputs are forces over the snapshot's mean ("kinematic" below)
        "output_unit": if m.kinematic.is_some() { serde_json::Value::Null } else { match m.output_unit {
            lammps_gnn::model::features::OutputUnit::ForceScale => json!({ "kind": "force_scale", "force_of_an_output_of_1": "F_s (the contact's force scale)" }),
            lammps_gnn::model::features::OutputUnit::ContactLoad { exponent } => json!({ "kind": "contact_load", "exponent": exponent, "force_of_an_output_of_1": format!("normal: F_s (d^{exponent} + |v_n/v_s| d^{q}); tangential: F_s (d^{} |xi/R| + |v_t/v_s| d^{q}); d = delta/R_eff", exponent - 1.0, q = 0.5 * (exponent - 1.0)) }),
            lammps_gnn::model::features::OutputUnit::TangentialLoad { exponent } => json!({ "kind": "tangential_load", "exponent": exponent, "force_of_an_output_of_1": format!("normal: F_s; tangential: F_s (d^{} |xi/R| + |v_t/v_s| d^{q}); d = delta/R_eff", exponent - 1.0, q = 0.5 * (exponent - 1.0)) }),
        } },
        "normal_output": if m.kinematic.is_some() { serde_json::Value::Null } else { match m.normal_output {
            lammps_gnn::model::features::NormalOutput::Total => json!({ "kind": "total", "normal_output": "the first output" }),
            lammps_gnn::model::features::NormalOutput::Dissipative { exponent } => json!({ "kind": "dissipative", "exponent": exponent, "normal_output": format!("y_el - softplus(z) s_z (v_n/v_s) d^{}, the network blind to v_n/v_s (z: the last output)", 0.5 * (exponent - 1.0)) }),
            lammps_gnn::model::features::NormalOutput::DissipativeLoad { exponent } => json!({ "kind": "dissipative_load", "exponent": exponent, "normal_output": format!("y_el d^{exponent} - softplus(z) s_z (v_n/v_s) d^{}, the network blind to v_n/v_s (z: the last output)", 0.5 * (exponent - 1.0)) }),
        } },
        // what the damping coefficient softplus(z) s_z is in units of (u in u (v_n/v_s) d^q)
        "damping_unit": if !m.normal_output.is_dissipative() { serde_json::Value::Null } else { match m.damping_unit {
            lammps_gnn::model::features::DampingUnit::One => json!({ "kind": "one", "u": "1" }),
            lammps_gnn::model::features::DampingUnit::RestitutionDampingRatio => json!({ "kind": "restitution_damping_ratio", "u": "zeta(e) = -ln e / sqrt(pi^2 + ln^2 e) of the contact's law (the feature restitution_damping_ratio)" }),
        } },
        // the law's coefficients the network takes as inputs (after the geometric features);
        // the others must lie in trained_ranges
        "material_inputs": m.material_inputs.iter().map(|i| json!({ "coefficient": i.coefficient(), "feature": i.feature_name() })).collect::<Vec<_>>(),
        "feature_ranges": ranges(&m.edge_features, &model.envelope.min, &model.envelope.max),
        "trained_ranges": m.trained_ranges,
        "fallback_law": if m.kinematic.is_some() { serde_json::Value::Null } else { json!(m.analytic) },
        "kinematic": m.kinematic.map(|k| json!({
            "use": "gnn-train predict (contact forces from snapshots); pair gnn refuses it",
            "position_noise_over_radius": k.position_noise,
            "gap_tolerance_over_mean_radius": k.gap_tolerance,
            "gap_feature": k.gap_feature,
            "outputs": "F_n / F_ref, F_ref the l-weighted mean normal force of the snapshot (with --pressure: sum F_n l = dim p V)",
            "training_data_law": m.analytic,
        })),
        "fallback": if m.kinematic.is_some() { "none: not a contact law" } else if m.is_coarse() { "none at this timestep: untrusted contacts take the network's force clamped into the envelope (see pair gnn's doc)" } else { "the analytic law (pair granular's forces)" },
        "accuracy_floor": m.accuracy_floor,
        "input_noise": m.noise,
        "dataset_manifest_sha256": m.dataset_manifest_sha256,
        "code_version": m.code_version,
        "training_config": m.train_config,
        "figures": tests,
    }))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let first = args.first().map(String::as_str);
    if matches!(first, Some("-h" | "--help" | "help")) {
        print!("{}", usage());
        return;
    }
    let fail = |msg: String, code: i32| -> ! {
        eprintln!("gnn-train: ERROR: {msg}");
        std::process::exit(code)
    };
    let Some(cmd) = COMMANDS.iter().find(|c| Some(c.name) == first) else {
        let what = match first {
            None => "no command given".to_string(),
            Some(c) => format!("unknown command {c:?}"),
        };
        eprint!("gnn-train: ERROR: {what}\n\n{}", usage());
        std::process::exit(2);
    };
    if args[1..].iter().any(|a| a == "-h" || a == "--help") {
        print!("{}", usage());
        return;
    }
    let opts = match parse(cmd, &args[1..]) {
        Ok(o) => o,
        Err(Usage(m)) => fail(format!("{m} (gnn-train --help: the usage)"), 2),
    };
    if let Err(e) = run(cmd.name, &opts) {
        fail(e, 1);
    }
}
