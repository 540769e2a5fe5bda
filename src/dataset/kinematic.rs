//! Training and evaluation samples of the kinematic (snapshot) models: a data-set snapshot as an
//! experiment would see it (positions, perturbed by Gaussian noise of a given fraction of each
//! radius, and the previous snapshot), its contact network detected from the noisy positions,
//! and the recorded normal forces as targets (0 on a detected pair that the simulation had not
//! in contact). See `crate::snapshot`.

use super::graph::LabelledGraph;
use super::RunData;
use crate::model::file::KinematicInput;
use crate::snapshot::features::kinematic_graph;
use crate::snapshot::network::{branch, contact_network};
use crate::snapshot::Snapshot;
use ndarray::Array1;
use std::collections::HashMap;

/// One snapshot of a run with what the figures need.
pub struct KinematicSample {
    /// The kinematic graph on the detected network; frames carry F_s = F_ref, so that the
    /// network's target y = F_n / F_ref.
    pub labelled: LabelledGraph,
    /// The detected pairs (rows i < j), as the graph's edges, and their branch lengths [length].
    pub pairs: Vec<(usize, usize)>,
    pub lengths: Vec<f64>,
    /// The recorded contacts (rows i < j, sorted) and their normal forces [force].
    pub rec_pairs: Vec<(usize, usize)>,
    pub rec_fn: Vec<f64>,
    /// F_ref = sum F_n l / sum l over the recorded contacts [force], and sum F_n l (= tr(sigma) V,
    /// the boundary stress's virial) [force length].
    pub fref: f64,
    pub virial_trace: f64,
    /// Axial strain since the run's first snapshot (compression > 0) and the timestep.
    pub strain: f64,
    pub step: i64,
}

/// Snapshot `s` of a run (periodic box), without noise.
pub fn run_snapshot(run: &RunData, s: usize) -> crate::Result<Snapshot> {
    let d = run.meta.dim;
    let pos = run.f64("snap/pos")?;
    let lo = run.f64("snap/box_lo")?;
    let hi = run.f64("snap/box_hi")?;
    let ids = run.i64("node/id")?;
    let types = run.i32("node/type")?;
    let radius = run.f64("node/radius")?;
    let n = run.atoms();
    let v3 = |a: &ndarray::ArrayViewD<f64>, row: usize| -> [f64; 3] {
        let mut v = [0.0; 3];
        for k in 0..d {
            v[k] = a[[s, row, k]];
        }
        v
    };
    let b3 = |a: &ndarray::ArrayViewD<f64>| -> [f64; 3] {
        let mut v = [0.0; 3];
        for k in 0..d {
            v[k] = a[[s, k]];
        }
        v
    };
    Ok(Snapshot {
        source: format!("snapshot {s}"),
        step: run.i64("snap/step")?[[s]],
        ids: ids.iter().copied().collect(),
        types: types.iter().copied().collect(),
        radius: radius.iter().copied().collect(),
        pos: (0..n).map(|a| v3(&pos, a)).collect(),
        dim: d,
        box_lo: b3(&lo),
        box_hi: b3(&hi),
        periodic: [true, true, d == 3],
    })
}

/// Adds N(0, (sigma R_a)^2) to every position component; seeded (xorshift + Box-Muller).
pub fn perturb(s: &mut Snapshot, sigma: f64, seed: u64) {
    if sigma == 0.0 {
        return;
    }
    let mut r = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut u = || {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        ((r >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    for a in 0..s.len() {
        for k in 0..s.dim {
            let g = (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos();
            s.pos[a][k] += sigma * s.radius[a] * g;
        }
    }
}

/// The sample of snapshot `s` (>= 1) of a run with the previous snapshot `s - 1`, positions of
/// both perturbed with `input.position_noise` (seeded by `seed`).
pub fn kinematic_sample(run: &RunData, s: usize, input: &KinematicInput, seed: u64) -> crate::Result<KinematicSample> {
    let err = |m: String| crate::GnnError::File { path: format!("snapshot {s}"), msg: m };
    let clean = run_snapshot(run, s)?;
    let mut cur = clean.clone();
    let mut prev = run_snapshot(run, s - 1)?;
    let idx = run.i64("edge/index")?;
    let fnv = run.f64("edge/fn")?;
    let br = run.f64("edge/branch")?;
    let (mut rec_pairs, mut rec_fn, mut sum_fl, mut sum_l) = (vec![], vec![], 0.0, 0.0);
    for e in run.edges(s) {
        let (i, j) = (idx[[e, 0]] as usize, idx[[e, 1]] as usize);
        let b = branch(&clean, i, j);
        let l = (0..run.meta.dim).map(|k| br[[e, k]].powi(2)).sum::<f64>().sqrt();
        // the recorded branch is the nearest image: the snapshot's box is the run's
        let dev = (0..run.meta.dim).map(|k| (b[k] - br[[e, k]]).abs()).fold(0.0, f64::max);
        if dev > 1e-9 * l {
            return Err(err(format!("the recorded branch of contact {i}-{j} is not the nearest periodic image ({dev:e} off)")));
        }
        rec_pairs.push((i.min(j), i.max(j)));
        rec_fn.push(fnv[e]);
        sum_fl += fnv[e] * l;
        sum_l += l;
    }
    let mut order: Vec<usize> = (0..rec_pairs.len()).collect();
    order.sort_by_key(|&k| rec_pairs[k]);
    let (rec_pairs, rec_fn): (Vec<_>, Vec<_>) = order.into_iter().map(|k| (rec_pairs[k], rec_fn[k])).unzip();
    if rec_pairs.is_empty() || !(sum_fl > 0.0) {
        return Err(err("no loaded contact recorded: no force scale".into()));
    }
    let fref = sum_fl / sum_l;
    perturb(&mut cur, input.position_noise, seed);
    perturb(&mut prev, input.position_noise, seed ^ 0x5555_AAAA_1234_5678);
    let edges = contact_network(&cur, input.gap_tolerance);
    let kg = kinematic_graph(&cur, &prev, &edges, input.gap_feature).map_err(err)?;
    let rec: HashMap<(usize, usize), f64> = rec_pairs.iter().copied().zip(rec_fn.iter().copied()).collect();
    let pairs: Vec<(usize, usize)> = edges.iter().map(|e| (e.i, e.j)).collect();
    let target_fn = Array1::from_iter(pairs.iter().map(|p| rec.get(p).copied().unwrap_or(0.0)));
    let mut graph = kg.graph;
    for f in graph.frames.iter_mut() {
        (f.fs, f.fst) = (fref, fref);
    }
    let axis = match run.meta.raw.get("axial_axis").map(String::as_str) {
        Some("x") => 0,
        Some("y") => 1,
        _ => run.meta.dim - 1,
    };
    let lo = run.f64("snap/box_lo")?;
    let hi = run.f64("snap/box_hi")?;
    let len = |t: usize| hi[[t, axis]] - lo[[t, axis]];
    Ok(KinematicSample {
        labelled: LabelledGraph { graph, target_fn, target_ft: None },
        pairs,
        lengths: kg.lengths,
        rec_pairs,
        rec_fn,
        fref,
        virial_trace: sum_fl,
        strain: 1.0 - len(s) / len(0),
        step: clean.step,
    })
}

/// `forces` (on the edges of `graph`, of lengths l) balanced by static equilibrium
/// (`crate::snapshot::equilibrium::balance`, the virial kept), negative results set to 0.
pub fn balanced_forces(graph: &crate::model::graph::Graph, lengths: &[f64], forces: &[f64]) -> Vec<f64> {
    use crate::snapshot::equilibrium::{balance, Network};
    use crate::snapshot::features::{BALANCE_MAX_ITER, BALANCE_TANGENTIAL_WEIGHT, BALANCE_TOL};
    let normals: Vec<_> = graph.frames.iter().map(|f| f.n).collect();
    let net = Network { n_nodes: graph.n_nodes, edge_i: &graph.edge_i, edge_j: &graph.edge_j, normals: &normals, lengths };
    balance(&net, forces, None, BALANCE_TANGENTIAL_WEIGHT, BALANCE_TOL, BALANCE_MAX_ITER).fnorm.into_iter().map(|f| f.max(0.0)).collect()
}

/// Forces [force] from a kinematic model's outputs y = F_n / F_ref on edges of lengths l: with a
/// known virial trace tr(sigma) V, scaled so that sum F l equals it; without, y itself (forces in
/// units of the snapshot's l-weighted mean normal force). Negative outputs count as 0.
pub fn forces_from_outputs(y: &[f64], lengths: &[f64], virial_trace: Option<f64>) -> Vec<f64> {
    let f: Vec<f64> = y.iter().map(|v| v.max(0.0)).collect();
    match virial_trace {
        Some(w) => {
            let s: f64 = f.iter().zip(lengths).map(|(a, l)| a * l).sum();
            let k = if s > 0.0 { w / s } else { 0.0 };
            f.iter().map(|a| a * k).collect()
        }
        None => f,
    }
}
