//! The graph the network runs on: particles are nodes, touching contacts are edges (the contact
//! network), with the features of `features.rs`. Built from a data-set snapshot for training and
//! evaluation; the pair style builds the same graph from the LAMMPS neighbour list.

use super::features::{edge_features, n_edge_features, EdgeFrame, NODE_FEATURES};
use crate::contact::vec3::Vec3;
use crate::contact::{contact_geometry, separation, GeometryNeeds, PairState};
use crate::dataset::RunData;
use crate::error::Result;
use ndarray::{Array1, Array2};

/// One graph: `n_nodes` particles, edges (i, j) with features, frames and, from data, targets.
#[derive(Clone, Debug)]
pub struct Graph {
    pub n_nodes: usize,
    /// Node rows of the two particles of each edge (force +F on i, -F on j).
    pub edge_i: Vec<u32>,
    pub edge_j: Vec<u32>,
    /// Edge features [E, n_edge_features] (raw, before normalisation).
    pub edge_x: Array2<f64>,
    /// Node features [N, 2].
    pub node_x: Array2<f64>,
    pub frames: Vec<EdgeFrame>,
    /// Recorded F_ntot [E] and tangential force on i [E, 3], when built from data.
    pub target_fn: Option<Array1<f64>>,
    pub target_ft: Option<Array2<f64>>,
    /// Edges that carry messages and count in the node features (None: all). A contact that
    /// LAMMPS lists twice (newton off, across a periodic boundary) counts once, so that newton on
    /// and off give the same graph.
    pub agg: Option<Vec<bool>>,
}

/// Node features from the edges: number of contacts / 6 and radius over the mean radius of the
/// contacting neighbours (1 for a particle without contacts).
pub fn node_features(n_nodes: usize, edge_i: &[u32], edge_j: &[u32], radius: &[f64], agg: Option<&[bool]>) -> Array2<f64> {
    let mut z = vec![0.0; n_nodes];
    let mut rsum = vec![0.0; n_nodes];
    for (k, (&i, &j)) in edge_i.iter().zip(edge_j).enumerate() {
        if agg.is_some_and(|a| !a[k]) {
            continue;
        }
        let (i, j) = (i as usize, j as usize);
        z[i] += 1.0;
        z[j] += 1.0;
        rsum[i] += radius[j];
        rsum[j] += radius[i];
    }
    let mut x = Array2::zeros((n_nodes, NODE_FEATURES.len()));
    for a in 0..n_nodes {
        x[[a, 0]] = z[a] / 6.0;
        x[[a, 1]] = if z[a] > 0.0 { radius[a] / (rsum[a] / z[a]) } else { 1.0 };
    }
    x
}

fn vec_at(a: &ndarray::ArrayViewD<f64>, s: usize, row: usize, d: usize) -> Vec3 {
    let mut v = [0.0; 3];
    for (k, x) in v.iter_mut().enumerate().take(d) {
        *x = a[[s, row, k]];
    }
    v
}

/// The graph of snapshot `s` of a run; `force_scale(R_eff)` is the force scale of the run's
/// analytic model, `friction` whether the model uses the history.
pub fn snapshot_graph(run: &RunData, s: usize, friction: bool, force_scale: &dyn Fn(f64) -> f64) -> Result<Graph> {
    let d = run.meta.dim;
    let radius = run.f64("node/radius")?;
    let mass = run.f64("node/mass")?;
    let vel = run.f64("snap/vel")?;
    let omega = if friction { Some(run.f64("snap/omega")?) } else { None };
    let idx = run.i64("edge/index")?;
    let branch = run.f64("edge/branch")?;
    let fnv = run.f64("edge/fn")?;
    let ftv = if friction { Some(run.f64("edge/ft")?) } else { None };
    let hist = if friction { Some(run.f64("edge/history")?) } else { None };
    let edges = run.edges(s);
    let ne = edges.len();
    let nf = n_edge_features(friction);
    let mut edge_x = Array2::zeros((ne, nf));
    let mut frames = Vec::with_capacity(ne);
    let (mut edge_i, mut edge_j) = (Vec::with_capacity(ne), Vec::with_capacity(ne));
    let mut target_fn = Array1::zeros(ne);
    let mut target_ft = Array2::zeros((ne, 3));
    let rad: Vec<f64> = radius.iter().copied().collect();
    for (row, e) in edges.enumerate() {
        let (i, j) = (idx[[e, 0]] as usize, idx[[e, 1]] as usize);
        let mut b = [0.0; 3];
        for (k, x) in b.iter_mut().enumerate().take(d) {
            *x = branch[[e, k]];
        }
        let w = |a: usize| -> Vec3 {
            match &omega {
                Some(o) if d == 3 => vec_at(o, s, a, 3),
                Some(o) => [0.0, 0.0, o[[s, a, 0]]],
                None => [0.0; 3],
            }
        };
        let (mi, mj) = (mass[i], mass[j]);
        let state = PairState {
            xi: b,
            xj: [0.0; 3],
            vi: vec_at(&vel, s, i, d),
            vj: vec_at(&vel, s, j, d),
            omegai: w(i),
            omegaj: w(j),
            radi: rad[i],
            radj: rad[j],
            meff: mi * mj / (mi + mj),
        };
        let sep = separation(&state.xi, &state.xj, state.radi, state.radj);
        let g = contact_geometry(&state, &sep, GeometryNeeds::default());
        let h = hist.as_ref().map(|h| {
            let mut v = [0.0; 3];
            for (k, x) in v.iter_mut().enumerate().take(d) {
                *x = h[[e, k]];
            }
            v
        });
        let fs = force_scale(g.reff);
        let mut fx = vec![0.0; nf];
        frames.push(edge_features(&g, h.as_ref(), fs, &mut fx));
        for (k, v) in fx.into_iter().enumerate() {
            edge_x[[row, k]] = v;
        }
        target_fn[row] = fnv[e];
        if let Some(ft) = &ftv {
            for k in 0..d {
                target_ft[[row, k]] = ft[[e, k]];
            }
        }
        edge_i.push(i as u32);
        edge_j.push(j as u32);
    }
    let n_nodes = run.atoms();
    let node_x = node_features(n_nodes, &edge_i, &edge_j, &rad, None);
    Ok(Graph { n_nodes, edge_i, edge_j, edge_x, node_x, frames, target_fn: Some(target_fn), target_ft: friction.then_some(target_ft), agg: None })
}

/// Several graphs as one (node indices offset), for batched training and inference.
pub fn batch(graphs: &[&Graph]) -> Graph {
    let nf = graphs[0].edge_x.ncols();
    let n_nodes = graphs.iter().map(|g| g.n_nodes).sum();
    let ne: usize = graphs.iter().map(|g| g.edge_i.len()).sum();
    let mut edge_x = Array2::zeros((ne, nf));
    let mut node_x = Array2::zeros((n_nodes, graphs[0].node_x.ncols()));
    let (mut edge_i, mut edge_j, mut frames) = (Vec::with_capacity(ne), Vec::with_capacity(ne), Vec::with_capacity(ne));
    let mut tfn = Array1::zeros(ne);
    let mut tft = Array2::zeros((ne, 3));
    let (mut e0, mut n0) = (0usize, 0usize);
    for g in graphs {
        let k = g.edge_i.len();
        edge_x.slice_mut(ndarray::s![e0..e0 + k, ..]).assign(&g.edge_x);
        node_x.slice_mut(ndarray::s![n0..n0 + g.n_nodes, ..]).assign(&g.node_x);
        edge_i.extend(g.edge_i.iter().map(|&i| i + n0 as u32));
        edge_j.extend(g.edge_j.iter().map(|&j| j + n0 as u32));
        frames.extend_from_slice(&g.frames);
        if let Some(t) = &g.target_fn {
            tfn.slice_mut(ndarray::s![e0..e0 + k]).assign(t);
        }
        if let Some(t) = &g.target_ft {
            tft.slice_mut(ndarray::s![e0..e0 + k, ..]).assign(t);
        }
        e0 += k;
        n0 += g.n_nodes;
    }
    let has_t = graphs.iter().all(|g| g.target_fn.is_some());
    let has_ft = graphs.iter().all(|g| g.target_ft.is_some());
    let agg = graphs.iter().any(|g| g.agg.is_some()).then(|| {
        graphs.iter().flat_map(|g| match &g.agg {
            Some(a) => a.clone(),
            None => vec![true; g.edge_i.len()],
        }).collect()
    });
    Graph { n_nodes, edge_i, edge_j, edge_x, node_x, frames, target_fn: has_t.then_some(tfn), target_ft: has_ft.then_some(tft), agg }
}
