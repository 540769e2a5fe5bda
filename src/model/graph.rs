//! The graph the network runs on: particles are nodes, touching contacts are edges (the contact
//! network), with the features of `features.rs`. The pair style builds it from the LAMMPS
//! neighbour list; training and evaluation build the same graph from data-set snapshots
//! (`crate::dataset::graph`, which adds the recorded forces as targets).

use super::features::{EdgeFrame, NODE_FEATURES};
use ndarray::Array2;

/// One graph: `n_nodes` particles, edges (i, j) with features and frames.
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

/// Several graphs as one (node indices offset), for batched training and inference.
pub fn batch(graphs: &[&Graph]) -> Graph {
    let nf = graphs[0].edge_x.ncols();
    let n_nodes = graphs.iter().map(|g| g.n_nodes).sum();
    let ne: usize = graphs.iter().map(|g| g.edge_i.len()).sum();
    let mut edge_x = Array2::zeros((ne, nf));
    let mut node_x = Array2::zeros((n_nodes, graphs[0].node_x.ncols()));
    let (mut edge_i, mut edge_j, mut frames) = (Vec::with_capacity(ne), Vec::with_capacity(ne), Vec::with_capacity(ne));
    let (mut e0, mut n0) = (0usize, 0usize);
    for g in graphs {
        let k = g.edge_i.len();
        edge_x.slice_mut(ndarray::s![e0..e0 + k, ..]).assign(&g.edge_x);
        node_x.slice_mut(ndarray::s![n0..n0 + g.n_nodes, ..]).assign(&g.node_x);
        edge_i.extend(g.edge_i.iter().map(|&i| i + n0 as u32));
        edge_j.extend(g.edge_j.iter().map(|&j| j + n0 as u32));
        frames.extend_from_slice(&g.frames);
        e0 += k;
        n0 += g.n_nodes;
    }
    let agg = graphs.iter().any(|g| g.agg.is_some()).then(|| {
        graphs.iter().flat_map(|g| match &g.agg {
            Some(a) => a.clone(),
            None => vec![true; g.edge_i.len()],
        }).collect()
    });
    Graph { n_nodes, edge_i, edge_j, edge_x, node_x, frames, agg }
}
