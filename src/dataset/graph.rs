//! Contact graphs of data-set snapshots with their recorded forces: what training and
//! evaluation compare a model against. The graph itself is the one pair gnn builds
//! (`crate::model::graph::Graph`, features of `crate::model::features`).

use super::RunData;
use crate::contact::vec3::Vec3;
use crate::contact::{contact_geometry, separation, GeometryNeeds, PairState};
use crate::error::Result;
use crate::model::features::{damping_factor, edge_features, n_edge_features, OutputUnit};
use crate::model::graph::{batch, node_features, Graph};
use ndarray::{Array1, Array2};

/// A graph with the recorded forces of its edges.
#[derive(Clone, Debug)]
pub struct LabelledGraph {
    pub graph: Graph,
    /// Recorded F_ntot [force], shape [E].
    pub target_fn: Array1<f64>,
    /// Recorded tangential force on i [force], shape [E, 3], for a model with friction.
    pub target_ft: Option<Array2<f64>>,
}

fn vec_at(a: &ndarray::ArrayViewD<f64>, s: usize, row: usize, d: usize) -> Vec3 {
    let mut v = [0.0; 3];
    for (k, x) in v.iter_mut().enumerate().take(d) {
        *x = a[[s, row, k]];
    }
    v
}

/// The graph of snapshot `s` of a run; `force_scale(R_eff)` is the force scale of the run's
/// analytic model, `friction` whether the model uses the history, `unit` the output unit of
/// the frames, `material` the values of the model's material inputs for the run's law (the
/// last edge features of every edge; `crate::model::features::MaterialInput`), `damping` the
/// edge feature that is the frames' damping unit (`crate::model::features::DampingUnit::column`;
/// None: 1).
pub fn snapshot_graph(run: &RunData, s: usize, friction: bool, force_scale: &dyn Fn(f64) -> f64, unit: OutputUnit, material: &[f64], damping: Option<usize>) -> Result<LabelledGraph> {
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
    let ng = n_edge_features(friction);
    let nf = ng + material.len();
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
        // the branch vector is x_i - x_j with the recorded periodic image
        let state = PairState::from_branch(b, [vec_at(&vel, s, i, d), vec_at(&vel, s, j, d)], [w(i), w(j)], [rad[i], rad[j]], [mass[i], mass[j]]);
        let sep = separation(&state.xi, &state.xj, state.radi, state.radj);
        let g = contact_geometry(&state, &sep, GeometryNeeds::default());
        let h = hist.as_ref().map(|h| {
            let mut v = [0.0; 3];
            for (k, x) in v.iter_mut().enumerate().take(d) {
                *x = h[[e, k]];
            }
            v
        });
        let out = edge_x.row_mut(row).into_slice().expect("rows of a standard-layout array are contiguous");
        let mut frame = edge_features(&g, h.as_ref(), force_scale(g.reff), unit, &mut out[..ng]);
        out[ng..].copy_from_slice(material);
        frame.damping = damping_factor(damping, out);
        frames.push(frame);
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
    let graph = Graph { n_nodes, edge_i, edge_j, edge_x, node_x, frames, agg: None };
    Ok(LabelledGraph { graph, target_fn, target_ft: friction.then_some(target_ft) })
}

/// Several labelled graphs as one (node indices offset); the tangential targets are kept when
/// every graph has them.
pub fn batch_labelled(graphs: &[&LabelledGraph]) -> LabelledGraph {
    let graph = batch(&graphs.iter().map(|g| &g.graph).collect::<Vec<_>>());
    let target_fn = Array1::from_iter(graphs.iter().flat_map(|g| g.target_fn.iter().copied()));
    let target_ft = graphs.iter().all(|g| g.target_ft.is_some()).then(|| {
        let views: Vec<_> = graphs.iter().map(|g| g.target_ft.as_ref().expect("checked").view()).collect();
        ndarray::concatenate(ndarray::Axis(0), &views).expect("rows of 3")
    });
    LabelledGraph { graph, target_fn, target_ft }
}
