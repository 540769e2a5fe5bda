//! Training: Adam on the one-step contact-force loss with input-noise injection, normalisation
//! from the training split, early stopping on the validation split, checkpoints (the best model
//! so far is always on disk), a seed for reproducibility.
//!
//! Loss of a batch (normalised so that both parts are of order 1):
//!   L = mean_e ((y0_e - F_n,e / F_s,e) / s_n)^2 + w_t mean_e |F_t,pred - F_t,e|^2 / (F_s,e s_t)^2
//! with s_n, s_t the spreads of F_n/F_s and |F_t|/F_s over the training contacts.

use super::config::{Config, TrainCfg};
use super::data::DataSet;
use super::net::{index_tensor, tensor1, tensor2, TchNet};
use super::rollout::{rollout_loss, sigma_a, RolloutBatch};
use super::stats::{stats, Stats};
use crate::dataset::graph::{batch_labelled, LabelledGraph};
use crate::dataset::window::Window;
use crate::eval::accuracy::{measure_floor_in_bins, LOAD_FLOOR_TOL, NOTHING_TRUSTED};
use crate::model::features::{model_edge_feature_names, model_output_names, tangential_basis, NormalOutput, OutputUnit, EDGE_DELTA_OVER_R, NODE_FEATURES};
use crate::model::file::{save_model, store_accuracy_floor, ModelMeta, ModelParts, RolloutTraining};
use crate::model::network::Architecture;
use crate::model::Model;
use crate::pair::learned::TrustSettings;
use ndarray::Array2;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;
use tch::{nn, nn::OptimizerConfig, Device, Kind, Tensor};

/// Graphs of the three splits.
pub struct Splits<'a> {
    pub train: Vec<&'a LabelledGraph>,
    pub val: Vec<&'a LabelledGraph>,
    pub test: Vec<&'a LabelledGraph>,
    /// Runs (indices into `DataSet::runs`) with a window, per split.
    pub train_windows: Vec<usize>,
    pub val_windows: Vec<usize>,
    pub test_windows: Vec<usize>,
}

pub fn split<'a>(data: &'a DataSet, cfg: &Config) -> Result<Splits<'a>, String> {
    let mut s = Splits { train: vec![], val: vec![], test: vec![], train_windows: vec![], val_windows: vec![], test_windows: vec![] };
    for (k, r) in data.runs.iter().enumerate() {
        let (dst, wdst) = if cfg.split.test_seeds.contains(&r.seed) {
            (&mut s.test, &mut s.test_windows)
        } else if cfg.split.val_seeds.contains(&r.seed) {
            (&mut s.val, &mut s.val_windows)
        } else {
            (&mut s.train, &mut s.train_windows)
        };
        dst.extend(r.graphs.iter());
        if !rollout_windows(r, cfg.select.stride).is_empty() {
            wdst.push(k);
        }
    }
    if s.train.is_empty() || s.val.is_empty() {
        return Err("the split leaves no training or no validation run (see [split] val_seeds / test_seeds)".into());
    }
    Ok(s)
}

/// A batch as tensors.
struct Batch {
    ex: Tensor,
    nx: Tensor,
    ei: Tensor,
    ej: Tensor,
    tn: Tensor,
    tt: Tensor,
    xi: Tensor,
    vt: Tensor,
    /// u (v_n/v_s) d^((p-1)/2) per edge ([`NormalOutput::viscous_load`] times the frame's damping
    /// unit u; 0 for a total normal output).
    vl: Tensor,
    /// What the elastic output multiplies per edge ([`NormalOutput::elastic_load`]: d^p or 1).
    el: Tensor,
}

fn make_batch(graphs: &[&LabelledGraph], st: &Stats, kind: Kind) -> Batch {
    let lg = batch_labelled(graphs);
    let g = &lg.graph;
    let ex = st.edge.apply(g.edge_x.view());
    let nx = st.node.apply(g.node_x.view());
    let tn: Vec<f64> = g.frames.iter().zip(lg.target_fn.iter()).map(|(f, v)| v / f.fs).collect();
    let vl: Vec<f64> = g.frames.iter().map(|f| st.normal.viscous_load(f.delta_over_r, f.vn_over_vs) * f.damping).collect();
    let el: Vec<f64> = g.frames.iter().map(|f| st.normal.elastic_load(f.delta_over_r)).collect();
    let ne = g.frames.len();
    let (mut tt, mut xi, mut vt) = (Array2::zeros((ne, 3)), Array2::zeros((ne, 3)), Array2::zeros((ne, 3)));
    for (k, f) in g.frames.iter().enumerate() {
        let (bx, bv) = tangential_basis(f, st.basis_eps);
        for d in 0..3 {
            if let Some(ft) = &lg.target_ft {
                tt[[k, d]] = ft[[k, d]] / f.fst;
            }
            xi[[k, d]] = bx[d];
            vt[[k, d]] = bv[d];
        }
    }
    Batch {
        ex: tensor2(&ex, kind),
        nx: tensor2(&nx, kind),
        ei: index_tensor(&g.edge_i),
        ej: index_tensor(&g.edge_j),
        tn: tensor1(&tn, kind),
        tt: tensor2(&tt, kind),
        xi: tensor2(&xi, kind),
        vt: tensor2(&vt, kind),
        vl: tensor1(&vl, kind),
        el: tensor1(&el, kind),
    }
}

/// The normalised edge features a network of normal output `normal` reads: with
/// [`NormalOutput::Dissipative`], v_n/v_s (the column after delta/R) is zeroed, so that the
/// network is blind to it (its first layer's weights on it start at 0 and get no gradient).
fn network_inputs(ex: Tensor, normal: NormalOutput) -> Tensor {
    if !normal.is_dissipative() {
        return ex;
    }
    let f = ex.size()[1];
    let mask: Vec<f64> = (0..f).map(|k| if k as usize == EDGE_DELTA_OVER_R + 1 { 0.0 } else { 1.0 }).collect();
    let kind = ex.kind();
    ex * tensor1(&mask, kind)
}

/// y0 = F_ntot / F_o of the network's outputs `o` [E, out] (`OutputScale::outputs`): the first
/// output de-normalised (times the elastic loads `el` for [`NormalOutput::DissipativeLoad`]),
/// minus softplus(z) s_z times the viscous loads `vl` for a dissipative normal output (z the
/// last output).
fn normal_output(o: &Tensor, st: &Stats, vl: &Tensor, el: &Tensor) -> Tensor {
    let (s0, m0) = (st.out.scale[0], st.out.shift[0]);
    let mut y0 = o.select(1, 0) * s0 + m0;
    if let NormalOutput::DissipativeLoad { .. } = st.normal {
        y0 = y0 * el;
    }
    if !st.normal.is_dissipative() {
        return y0;
    }
    let last = o.size()[1] - 1;
    let z = o.select(1, last);
    // softplus as features::softplus computes it: max(z, 0) + ln(1 + e^-|z|)
    let c = (z.clamp_min(0.0) + (-z.abs()).exp().log1p()) * st.out.scale[last as usize];
    y0 - c * vl
}

/// (normal, tangential) loss of a batch.
fn losses(net: &TchNet, b: &Batch, st: &Stats, noise: f64, friction: bool) -> (Tensor, Option<Tensor>) {
    let ex = if noise > 0.0 { &b.ex + b.ex.randn_like() * noise } else { b.ex.shallow_clone() };
    let ex = network_inputs(ex, st.normal);
    let o = net.forward(&ex, &b.nx, &b.ei, &b.ej);
    let s0 = st.normal_loss_scale;
    let (y0, ft) = outputs_of(&o, st, b, friction);
    let ln = ((y0 - &b.tn) / s0).square().mean(Kind::Float);
    let Some(ft) = ft else { return (ln, None) };
    let s1 = st.out.scale[1];
    // s_t (= out scale 1): the RMS of |F_t|/F_ot over the training contacts
    let lt = (ft - &b.tt).square().sum_dim_intlist(1, false, Kind::Float).mean(Kind::Float) / (s1 * s1).max(1e-300);
    (ln, Some(lt))
}

/// The trainer's dimensionless outputs of the network outputs `o` of batch `b`: y0 = F_ntot /
/// F_o [E] and, with friction, F_t / F_ot [E, 3] (what the loss compares with the targets).
fn outputs_of(o: &Tensor, st: &Stats, b: &Batch, friction: bool) -> (Tensor, Option<Tensor>) {
    let y0 = normal_output(o, st, &b.vl, &b.el);
    if !friction {
        return (y0, None);
    }
    let (s1, s2) = (st.out.scale[1], st.out.scale[2]);
    let c1 = (o.select(1, 1) * s1).unsqueeze(1);
    let c2 = (o.select(1, 2) * s2).unsqueeze(1);
    (y0, Some(&b.xi * c1 + &b.vt * c2))
}

/// The forces that training gives a saved model on a labelled graph (tch, f64 outputs): F_ntot
/// [force] per contact and, with friction, F_t [force] per contact, to check native inference
/// (`Model::predict`) against the loss's own computation.
pub fn tch_forces(model: &Model, g: &LabelledGraph) -> (Vec<f64>, Option<Vec<[f64; 3]>>) {
    let (_vs, net, kind) = tch_net_of(model);
    let st = Stats::of_model(model);
    let b = make_batch(&[g], &st, kind);
    let o = tch::no_grad(|| net.forward(&network_inputs(b.ex.shallow_clone(), st.normal), &b.nx, &b.ei, &b.ej)).to_kind(Kind::Double);
    let (y0, ft) = outputs_of(&o, &st, &b, model.meta.friction);
    let y0: Vec<f64> = Vec::<f64>::try_from(&y0.to_kind(Kind::Double)).unwrap();
    let fr = &g.graph.frames;
    let fnl = y0.iter().zip(fr).map(|(y, f)| y * f.fs).collect();
    let ft = ft.map(|t| {
        let v: Vec<f64> = Vec::<f64>::try_from(&t.to_kind(Kind::Double).flatten(0, -1)).unwrap();
        v.chunks(3).zip(fr).map(|(c, f)| [c[0] * f.fst, c[1] * f.fst, c[2] * f.fst]).collect()
    });
    (fnl, ft)
}

/// Seeded Fisher-Yates shuffle with a xorshift generator whose state `rng` carries on between
/// calls (so that each epoch gets a new order).
fn shuffle<T>(v: &mut [T], rng: &mut u64) {
    for i in (1..v.len()).rev() {
        *rng ^= *rng << 13;
        *rng ^= *rng >> 7;
        *rng ^= *rng << 17;
        v.swap(i, (*rng % (i as u64 + 1)) as usize);
    }
}

/// The windows the rollout loss of a run uses: with `stride` 1 its dense window, with a
/// coarse stride its strided trajectories (`RunGraphs::coarse`); each with its second
/// differences of positions.
pub fn rollout_windows(r: &super::data::RunGraphs, stride: usize) -> Vec<&(Window, Vec<Vec<[f64; 3]>>)> {
    if stride > 1 {
        r.coarse.iter().collect()
    } else {
        r.window.iter().collect()
    }
}

/// The rollout batches of the windows of `runs`: every start call n0 >= 1 with n0 + k inside a
/// window, `per_batch` samples per batch, in a seeded shuffled order.
pub fn rollout_batches(data: &DataSet, runs: &[usize], stride: usize, k: usize, per_batch: usize, sig: f64, seed: u64) -> Vec<RolloutBatch> {
    let mut samples: Vec<(usize, &Window, usize)> = vec![];
    for &r in runs {
        for (w, _) in rollout_windows(&data.runs[r], stride) {
            samples.extend((1..w.frames().saturating_sub(k)).map(|n0| (r, w, n0)));
        }
    }
    let mut rng = seed ^ 0xD1B5_4A32_D192_ED03;
    shuffle(&mut samples, &mut rng);
    let fs = |r: usize, reff: f64| data.runs[r].model.normal.force_scale(reff);
    samples
        .chunks(per_batch)
        .map(|c| {
            let s: Vec<_> = c.iter().map(|&(_, w, n0)| (w, n0)).collect();
            let ids: Vec<usize> = c.iter().map(|&(r, _, _)| r).collect();
            let b = RolloutBatch::new(&s, k, sig, &fs, &ids);
            if stride > 1 {
                // a coarse model's tangential force is capped in LAMMPS: roll out the same
                let mu: Vec<f64> = ids.iter().map(|&r| data.runs[r].model.tangential.mu()).collect();
                b.with_coulomb_cap(&mu, TrustSettings::default().coulomb_tol)
            } else {
                b
            }
        })
        .collect()
}

/// What training produced.
pub struct Report {
    pub epochs: usize,
    pub best_epoch: usize,
    pub best_val: f64,
    pub first_train_loss: f64,
    pub last_train_loss: f64,
    pub seconds: f64,
    pub history: Vec<(f64, f64)>,
}

fn weights_of(vs: &nn::VarStore, arch: &Architecture) -> Vec<(String, Vec<usize>, Vec<f64>)> {
    let vars = vs.variables();
    arch.weight_shapes()
        .into_iter()
        .map(|(name, shape)| {
            let t = vars.get(&name).unwrap_or_else(|| panic!("variable {name}")).to_kind(Kind::Double).flatten(0, -1);
            let v: Vec<f64> = Vec::<f64>::try_from(&t).expect("tensor to vec");
            (name, shape, v)
        })
        .collect()
}

/// Validation rollout batches evaluated per epoch (a coarse trajectory gives about a hundred).
const MAX_VAL_ROLLOUT_BATCHES: usize = 16;

/// The rollout loss's batches, when `train.rollout_steps` > 0.
struct Rollouts {
    train: Vec<RolloutBatch>,
    val: Vec<RolloutBatch>,
    sigma_a: f64,
    /// The timesteps of the training windows (runs of other radii have others) [time].
    dt_range: (f64, f64),
}

impl Rollouts {
    fn prepare(data: &DataSet, sp: &Splits, tc: &TrainCfg, stride: usize, log: &mut dyn FnMut(&str)) -> Result<Option<Rollouts>, String> {
        let rk = tc.rollout_steps;
        if rk == 0 {
            return Ok(None);
        }
        if sp.train_windows.is_empty() || sp.val_windows.is_empty() {
            return Err(if stride > 1 {
                format!("select.stride = {stride} needs runs with strided trajectories (tlen > 0 in the sweep) in the training and in the validation split")
            } else {
                "train.rollout_steps > 0 needs runs with a window (wlen > 0) in the training and in the validation split".into()
            });
        }
        let windows = |r: usize| rollout_windows(&data.runs[r], stride);
        let accels: Vec<_> = sp.train_windows.iter().flat_map(|&r| windows(r)).map(|w| &w.1).collect();
        let sig = sigma_a(&accels);
        let train = rollout_batches(data, &sp.train_windows, stride, rk, tc.rollout_batch, sig, tc.seed as u64);
        let mut val = rollout_batches(data, &sp.val_windows, stride, rk, tc.rollout_batch, sig, tc.seed as u64);
        // the validation loss of every epoch evaluates at most this many (shuffled) batches
        val.truncate(MAX_VAL_ROLLOUT_BATCHES);
        if train.is_empty() || val.is_empty() {
            return Err(if stride > 1 {
                format!("train.rollout_steps = {rk} coarse steps of stride {stride} do not fit in the trajectories (tlen too short)")
            } else {
                format!("train.rollout_steps = {rk} does not fit in the windows (wlen too short)")
            });
        }
        log(&format!("rollout loss: K = {rk}, stride {stride}, {} training and {} validation batches, sigma_a = {sig:.4e} m/s^2", train.len(), val.len()));
        let dts: Vec<f64> = sp.train_windows.iter().flat_map(|&r| windows(r)).map(|w| w.0.dt).collect();
        let dt_range = (dts.iter().copied().fold(f64::INFINITY, f64::min), dts.iter().copied().fold(0.0, f64::max));
        Ok(Some(Rollouts { train, val, sigma_a: sig, dt_range }))
    }
}

/// The loss weights of a configuration: (force, rollout, rollout steps K, rollout decay).
fn loss_weights(tc: &TrainCfg) -> (f64, f64, usize, f64) {
    (tc.force_weight, if tc.rollout_steps > 0 { tc.rollout_weight } else { 0.0 }, tc.rollout_steps, tc.rollout_decay)
}

/// The network sizes of a configuration.
fn architecture(cfg: &Config) -> Architecture {
    // the output names depend on the unit, their number does not
    let (e, n, o) = feature_names(cfg, OutputUnit::ForceScale, cfg.select.normal_output.is_dissipative());
    Architecture { latent: cfg.model.latent, depth: cfg.model.depth, message_passing: cfg.model.message_passing, edge_in: e.len(), node_in: n.len(), out: o.len() }
}

/// The edge features, node features and outputs of the model a configuration trains, with
/// output unit `unit` and, if `dissipative`, the damping output of a dissipative normal output.
fn feature_names(cfg: &Config, unit: OutputUnit, dissipative: bool) -> (Vec<&'static str>, Vec<&'static str>, Vec<&'static str>) {
    use crate::snapshot::features::{kinematic_edge_feature_names, KINEMATIC_NODE_FEATURES, KINEMATIC_OUTPUTS};
    match &cfg.select.kinematic {
        None => {
            let friction = cfg.select.friction;
            (model_edge_feature_names(friction, &cfg.select.material_inputs()), NODE_FEATURES.to_vec(), model_output_names(friction, unit, dissipative))
        }
        Some(k) => (kinematic_edge_feature_names(k.gap_feature), KINEMATIC_NODE_FEATURES.to_vec(), KINEMATIC_OUTPUTS.to_vec()),
    }
}

/// Sweep parameters whose range over the training runs a model records.
pub const RANGE_PARAMS: [&str; 10] = ["E", "nu", "e", "mu", "rmin", "rmax", "density", "rate", "strain", "pE"];

/// The ranges of [`RANGE_PARAMS`] over the training runs (not the validation or test seeds)
/// and delta/R over the training contacts' envelope.
fn trained_ranges(cfg: &Config, data: &DataSet, st: &Stats) -> BTreeMap<String, [f64; 2]> {
    let mut out = BTreeMap::new();
    let held = |seed: i64| cfg.split.val_seeds.contains(&seed) || cfg.split.test_seeds.contains(&seed);
    for key in RANGE_PARAMS {
        let vals: Vec<f64> = data.runs.iter().filter(|r| !held(r.seed)).filter_map(|r| r.params[key].as_f64()).collect();
        if !vals.is_empty() {
            out.insert(key.to_string(), [vals.iter().copied().fold(f64::INFINITY, f64::min), vals.iter().copied().fold(f64::NEG_INFINITY, f64::max)]);
        }
    }
    if cfg.select.kinematic.is_some() {
        // a kinematic model's envelope: the range of each of its features
        for (k, name) in feature_names(cfg, data.output_unit, data.normal_output.is_dissipative()).0.iter().enumerate() {
            out.insert(name.to_string(), [st.envelope.min[k], st.envelope.max[k]]);
        }
    } else {
        out.insert("delta_over_r".into(), [st.envelope.min[crate::model::features::EDGE_DELTA_OVER_R], st.envelope.max[crate::model::features::EDGE_DELTA_OVER_R]]);
    }
    out
}

/// Everything a model file says about itself besides its weights and statistics.
fn model_meta(cfg: &Config, cfg_text: &str, data: &DataSet, st: &Stats, rollout: Option<RolloutTraining>, code_version: &str, metrics: BTreeMap<String, f64>) -> ModelMeta {
    let friction = cfg.select.tangential();
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
    let (e, n, o) = feature_names(cfg, data.output_unit, data.normal_output.is_dissipative());
    ModelMeta {
        arch: architecture(cfg),
        dtype: cfg.model.dtype.clone(),
        dim: data.dim,
        units: "si".into(),
        friction,
        edge_features: names(&e),
        node_features: names(&n),
        outputs: names(&o),
        basis_eps: st.basis_eps,
        analytic: data.analytic.clone(),
        dt: data.dt,
        integrator: "velocity Verlet (fix nve/sphere)".into(),
        rollout,
        accuracy_floor: None,
        noise: cfg.train.noise,
        dataset_manifest_sha256: data.manifest_sha256.clone(),
        code_version: code_version.to_string(),
        trained_ranges: trained_ranges(cfg, data, st),
        blend: cfg.select.kinematic.is_none().then(crate::model::file::BlendBands::default),
        kinematic: cfg.select.kinematic.as_ref().map(|k| k.input()),
        output_unit: data.output_unit,
        material_inputs: cfg.select.material_inputs(),
        normal_output: data.normal_output,
        damping_unit: cfg.select.damping_unit,
        train_config: cfg_text.to_string(),
        metrics,
    }
}

/// One epoch of Adam steps: the force loss on the training graphs in `order` and, with a
/// rollout weight, the rollout loss of the next rollout batches. Returns the mean loss and the
/// mean rollout terms k = 1..K; stops at the first batch whose loss is not finite (before its
/// step), with a message naming the epoch and the batch.
#[allow(clippy::too_many_arguments)]
fn train_epoch(epoch: usize, order: &[usize], sp: &Splits, rollouts: Option<&Rollouts>, net: &TchNet, opt: &mut nn::Optimizer, st: &Stats, cfg: &Config, kind: Kind) -> Result<(f64, Vec<f64>), String> {
    let friction = cfg.select.tangential();
    let (fw, rw, rk, decay) = loss_weights(&cfg.train);
    let (mut tl, mut nb) = (0.0, 0);
    let chunks: Vec<&[usize]> = order.chunks(cfg.train.batch_graphs).collect();
    let roll_train = rollouts.map_or(&[][..], |r| &r.train[..]);
    let steps = if fw > 0.0 { chunks.len() } else { roll_train.len() };
    let mut roll_terms = vec![0.0; rk];
    for step in 0..steps {
        let mut loss = Tensor::from(0.0f64).to_kind(kind);
        if fw > 0.0 {
            let gs: Vec<&LabelledGraph> = chunks[step].iter().map(|&k| sp.train[k]).collect();
            let b = make_batch(&gs, st, kind);
            let (ln, lt) = losses(net, &b, st, cfg.train.noise, friction);
            loss = match lt {
                Some(lt) => ln + lt * cfg.train.tangential_weight,
                None => ln,
            } * fw;
        }
        if rw > 0.0 {
            let rb = &roll_train[(step + (epoch - 1) * steps) % roll_train.len()];
            let (lr, terms) = rollout_loss(net, rb, st, friction, kind, decay, cfg.train.stress_weight);
            for (a, t) in roll_terms.iter_mut().zip(terms) {
                *a += t / steps as f64;
            }
            loss = loss.to_kind(Kind::Double) + lr * rw;
        }
        let value = loss.double_value(&[]);
        if !value.is_finite() {
            return Err(format!("epoch {epoch}: the training loss of batch {} of {steps} is {value}", step + 1));
        }
        opt.backward_step(&loss);
        tl += value;
        nb += 1;
    }
    Ok((tl / nb as f64, roll_terms))
}

/// The validation loss: the force loss of the validation batches and the rollout loss of the
/// validation rollouts, with the training weights.
fn validation_loss(val_batches: &[Batch], rollouts: Option<&Rollouts>, net: &TchNet, st: &Stats, cfg: &Config, kind: Kind) -> f64 {
    let friction = cfg.select.tangential();
    let (fw, rw, _, decay) = loss_weights(&cfg.train);
    tch::no_grad(|| {
        let force = val_batches
            .iter()
            .map(|b| {
                let (ln, lt) = losses(net, b, st, 0.0, friction);
                ln.double_value(&[]) + lt.map_or(0.0, |t| t.double_value(&[]) * cfg.train.tangential_weight)
            })
            .sum::<f64>()
            / val_batches.len() as f64
            * fw;
        let roll = match rollouts {
            Some(r) if rw > 0.0 => rw * r.val.iter().map(|b| rollout_loss(net, b, st, friction, kind, decay, cfg.train.stress_weight).0.double_value(&[])).sum::<f64>() / r.val.len() as f64,
            _ => 0.0,
        };
        force + roll
    })
}

/// Measures the accuracy floor of the model at `out` on the validation contacts in `bins` bins
/// (`crate::eval::accuracy`) and stores it in the file.
fn store_floor(out: &Path, val: &[&LabelledGraph], bins: usize, log: &mut dyn FnMut(&str)) -> Result<(), String> {
    let best_model = Model::load(out).map_err(|e| e.to_string())?;
    let f = measure_floor_in_bins(&best_model, val, LOAD_FLOOR_TOL, bins);
    if f.delta_over_r_min == NOTHING_TRUSTED {
        log("accuracy floor: delta/R >= none: no bin of validation contacts is accurate enough, pair gnn will trust no contact (pair_style keyword load_floor no overrides)");
    } else {
        log(&format!("accuracy floor: delta/R >= {:.4e} ({:.1}% of the validation contacts below it)", f.delta_over_r_min, 100.0 * f.val_below_fraction));
    }
    store_accuracy_floor(out, f).map_err(|e| e.to_string())
}

/// Trains a model on `data` with `cfg` and writes it (the best by validation loss) to `out`.
/// `init`: a saved model to start from (fine-tuning), whose normalisation is then kept.
pub fn train(data: &DataSet, cfg: &Config, cfg_text: &str, out: &Path, code_version: &str, init: Option<&Model>, log: &mut dyn FnMut(&str)) -> Result<Report, String> {
    super::data::check_material_inputs_vary(data, &cfg.select)?;
    let t0 = Instant::now();
    let friction = cfg.select.tangential();
    let sp = split(data, cfg)?;
    tch::manual_seed(cfg.train.seed);
    if cfg.train.threads > 0 {
        tch::set_num_threads(cfg.train.threads);
    }
    let kind = if cfg.model.dtype == "f64" { Kind::Double } else { Kind::Float };
    let mut vs = nn::VarStore::new(Device::Cpu);
    let arch = architecture(cfg);
    let net = TchNet::new(&vs.root(), arch);
    if kind == Kind::Double {
        vs.double();
    }
    if data.normal_output.is_dissipative() {
        // blind to v_n/v_s: its weights start at 0, and the zeroed input gives them no gradient
        tch::no_grad(|| {
            let mut vars = vs.variables();
            let w = vars.get_mut("edge_enc.0.weight").expect("the edge encoder's first layer");
            let _ = w.narrow(1, (EDGE_DELTA_OVER_R + 1) as i64, 1).zero_();
        });
    }
    let st = match init {
        Some(m) => {
            if m.meta.arch != arch || m.meta.dtype != cfg.model.dtype || m.meta.edge_features != feature_names(cfg, data.output_unit, data.normal_output.is_dissipative()).0 || m.meta.friction != friction {
                return Err("the initial model has another architecture, element type or feature list than [model] and [select]".into());
            }
            if m.meta.output_unit != data.output_unit {
                return Err(format!("the initial model's output unit is {:?}, the data's under [select] {:?}", m.meta.output_unit, data.output_unit));
            }
            if m.meta.normal_output != data.normal_output {
                return Err(format!("the initial model's normal output is {:?}, [select]'s {:?}", m.meta.normal_output, data.normal_output));
            }
            copy_weights(&vs, m, kind);
            log(&format!("initial weights and normalisation from the given model (code {})", m.meta.code_version));
            // its weights belong to its normalisation: keep it (and its envelope and basis
            // scales); a DissipativeLoad model does not store its normal loss's unit: the data's
            let mut st = Stats::of_model(m);
            if let NormalOutput::DissipativeLoad { .. } = m.meta.normal_output {
                st.normal_loss_scale = stats(&sp.train, friction, data.output_unit, data.normal_output).normal_loss_scale;
            }
            st
        }
        None => stats(&sp.train, friction, data.output_unit, data.normal_output),
    };
    let mut opt = nn::Adam::default().build(&vs, cfg.train.lr).map_err(|e| e.to_string())?;
    let val_batches: Vec<Batch> = sp.val.chunks(cfg.train.batch_graphs).map(|c| make_batch(c, &st, kind)).collect();
    let rollouts = Rollouts::prepare(data, &sp, &cfg.train, cfg.select.stride, log)?;
    let (_, rw, rk, _) = loss_weights(&cfg.train);
    let rollout_meta = rollouts.as_ref().filter(|_| rw > 0.0).map(|r| RolloutTraining { steps: rk, sigma_a: r.sigma_a, dt_min: r.dt_range.0, dt_max: r.dt_range.1, stride: cfg.select.stride });
    let mut rng = cfg.train.seed as u64 ^ 0x9E37_79B9_7F4A_7C15;
    let mut order: Vec<usize> = (0..sp.train.len()).collect();
    let (mut best, mut best_epoch, mut since) = (f64::INFINITY, 0, 0);
    let mut history = vec![];
    let mut epochs = 0;
    for epoch in 1..=cfg.train.epochs {
        epochs = epoch;
        shuffle(&mut order, &mut rng);
        let lr = cfg.train.lr * cfg.train.lr_decay.powi(epoch as i32 - 1);
        opt.set_lr(lr);
        // a non-finite loss stops training: the weights would be NaN from this step on
        let stopped = |why: String| {
            let kept = if best_epoch > 0 { format!("; the best model so far (epoch {best_epoch}) is in {}", out.display()) } else { String::new() };
            format!("{why}: training stopped (lower train.lr, or check the data){kept}")
        };
        let (tl, roll_terms) = train_epoch(epoch, &order, &sp, rollouts.as_ref(), &net, &mut opt, &st, cfg, kind).map_err(stopped)?;
        let vl = validation_loss(&val_batches, rollouts.as_ref(), &net, &st, cfg, kind);
        if !vl.is_finite() {
            return Err(stopped(format!("epoch {epoch}: the validation loss is {vl}")));
        }
        history.push((tl, vl));
        let el = t0.elapsed().as_secs_f64();
        let mark = if vl < best { "*" } else { " " };
        let roll = if rk > 0 { format!("  rollout terms k=1..{rk} {}", roll_terms.iter().map(|t| format!("{t:.3e}")).collect::<Vec<_>>().join(" ")) } else { String::new() };
        log(&format!("epoch {epoch:3}  train loss {tl:.4e}  val loss {vl:.4e} {mark}  lr {lr:.2e}  {el:.0} s{roll}"));
        if vl < best {
            best = vl;
            best_epoch = epoch;
            since = 0;
            let metrics = BTreeMap::from([("best_val_loss".to_string(), vl), ("best_epoch".to_string(), epoch as f64)]);
            let parts = ModelParts {
                meta: model_meta(cfg, cfg_text, data, &st, rollout_meta, code_version, metrics),
                weights: weights_of(&vs, &arch),
                edge_norm: st.edge.clone(),
                node_norm: st.node.clone(),
                out: st.out.clone(),
                envelope: st.envelope.clone(),
            };
            save_model(out, &parts).map_err(|e| e.to_string())?; // checkpoint: the best so far
        } else {
            since += 1;
            if since >= cfg.train.patience {
                log(&format!("early stop: no better validation loss for {since} epochs"));
                break;
            }
        }
        if el > cfg.train.max_minutes * 60.0 {
            log(&format!("time budget of {} min reached", cfg.train.max_minutes));
            break;
        }
    }
    if cfg.select.kinematic.is_some() {
        log("kinematic model: no accuracy floor (it is not a contact law for pair gnn)");
    } else if cfg.select.stride > 1 {
        // the floor compares with the recorded instantaneous contact forces; a coarse model's
        // forces are the mean force over a coarse step instead
        log("coarse-step model: no accuracy floor (its forces are the impulse of a coarse step over dt, not instantaneous contact forces)");
    } else if !sp.val.is_empty() && out.exists() {
        store_floor(out, &sp.val, cfg.train.floor_bins, log)?;
    }
    Ok(Report {
        epochs,
        best_epoch,
        best_val: best,
        first_train_loss: history.first().map_or(f64::NAN, |h| h.0),
        last_train_loss: history.last().map_or(f64::NAN, |h| h.0),
        seconds: t0.elapsed().as_secs_f64(),
        history,
    })
}

/// A saved model's weights in a tch network (for parity checks against native inference).
pub fn tch_net_of(model: &Model) -> (nn::VarStore, TchNet, Kind) {
    let kind = if model.meta.dtype == "f64" { Kind::Double } else { Kind::Float };
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = TchNet::new(&vs.root(), model.meta.arch);
    if kind == Kind::Double {
        vs.double();
    }
    copy_weights(&vs, model, kind);
    (vs, net, kind)
}

/// Copies a saved model's weights into the variables of `vs` (same architecture).
fn copy_weights(vs: &nn::VarStore, model: &Model, kind: Kind) {
    let names: Vec<(String, Vec<usize>)> = model.meta.arch.weight_shapes();
    let get = |name: &str| -> Vec<f64> {
        let mlp_idx = model.meta.arch.mlps().iter().position(|(n, _, _)| name.starts_with(&format!("{n}."))).unwrap();
        let rest = &name[model.meta.arch.mlps()[mlp_idx].0.len() + 1..];
        let (layer, what) = rest.split_once('.').unwrap();
        fn pick<T: Copy + Into<f64>>(m: &crate::model::network::Mlp<T>, layer: &str, what: &str) -> Vec<f64> {
            if layer == "norm" {
                let (g, b) = m.norm.as_ref().expect("layer norm");
                return if what == "weight" { g.iter().map(|&v| v.into()).collect() } else { b.iter().map(|&v| v.into()).collect() };
            }
            let l = &m.layers[layer.parse::<usize>().unwrap()];
            if what == "weight" { l.w.iter().map(|&v| v.into()).collect() } else { l.b.iter().map(|&v| v.into()).collect() }
        }
        match &model.net {
            crate::model::file::Weights::F32(n) => pick(&n.mlps[mlp_idx], layer, what),
            crate::model::file::Weights::F64(n) => pick(&n.mlps[mlp_idx], layer, what),
        }
    };
    tch::no_grad(|| {
        let mut vars = vs.variables();
        for (name, shape) in &names {
            let v = get(name);
            let t = Tensor::from_slice(&v).view(shape.iter().map(|&s| s as i64).collect::<Vec<_>>().as_slice()).to_kind(kind);
            vars.get_mut(name).unwrap().copy_(&t);
        }
    });
}

/// The tch forward pass of a saved model's weights on one graph (normalised outputs), to check
/// native inference against it.
pub fn tch_forward(model: &Model, g: &crate::model::Graph) -> Array2<f64> {
    let (_vs, net, kind) = tch_net_of(model);
    let ex = model.edge_norm.apply(g.edge_x.view());
    let nx = model.node_norm.apply(g.node_x.view());
    let o = tch::no_grad(|| net.forward(&tensor2(&ex, kind), &tensor2(&nx, kind), &index_tensor(&g.edge_i), &index_tensor(&g.edge_j)));
    let (r, c) = (o.size()[0] as usize, o.size()[1] as usize);
    let v: Vec<f64> = Vec::<f64>::try_from(&o.to_kind(Kind::Double).flatten(0, -1)).unwrap();
    Array2::from_shape_vec((r, c), v).unwrap()
}

/// The differentiable (training) rollout of a saved model on a window: predicted positions of
/// calls n0 + 1 ..= n0 + k [k][N], to check it against `crate::eval::rollout::rollout`.
pub fn tch_rollout(model: &Model, w: &crate::dataset::window::Window, n0: usize, k: usize, force_scale: &dyn Fn(f64) -> f64) -> Vec<Vec<[f64; 3]>> {
    let (_vs, net, kind) = tch_net_of(model);
    let st = Stats::of_model(model);
    let b = RolloutBatch::new(&[(w, n0)], k, 1.0, &|_, r| force_scale(r), &[0]);
    let xs = tch::no_grad(|| super::rollout::rollout(&net, &b, &st, model.meta.friction, kind));
    xs.iter()
        .map(|x| {
            let v: Vec<f64> = Vec::<f64>::try_from(&x.flatten(0, -1)).unwrap();
            v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
        })
        .collect()
}
