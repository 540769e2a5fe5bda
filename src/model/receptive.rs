//! The receptive field of some edges: the part of a graph on which the network's outputs on
//! those edges depend, so that the pair style runs the network only where a learned force can be
//! used (a contact outside the trust envelope or below the accuracy floor falls back whatever the
//! network says).
//!
//! With the processor of `network.rs` (edges updated from their end nodes, then nodes from the
//! mean of their edges, M times, then the decoder on the edges), the output on edge e depends on
//! the node latents of its ends after M - 1 steps, each of which depends on every edge at that
//! node after M - 1 steps, and so on down to the encoders. So the field of a set S of edges is
//!   S  u  inc(N_0)  u  ...  u  inc(N_{M-2}),   N_0 = ends(S),  N_{k+1} = ends(inc(N_k)),
//! where inc(N) are all edges at the nodes N: S alone for M = 0 and M = 1. Node features are
//! taken from the whole graph, edges keep their order, and every node whose latent is needed
//! keeps all its edges, so the outputs on S are those of the whole graph.

use super::graph::Graph;
use ndarray::Axis;

/// A part of a graph and where its edges came from.
#[derive(Clone, Debug)]
pub struct Subgraph {
    pub graph: Graph,
    /// Index in the whole graph of each edge of `graph` (ascending).
    pub edges: Vec<usize>,
}

/// The receptive field of the edges marked in `needed` (one flag per edge of `g`) for a network
/// of `message_passing` steps (see the module docs).
pub fn receptive_field(g: &Graph, needed: &[bool], message_passing: usize) -> Subgraph {
    assert_eq!(needed.len(), g.edge_i.len(), "one flag per edge");
    let ne = needed.len();
    let mut keep = needed.to_vec();
    if message_passing >= 2 {
        // node -> edges (CSR)
        let mut start = vec![0usize; g.n_nodes + 1];
        for k in 0..ne {
            start[g.edge_i[k] as usize + 1] += 1;
            start[g.edge_j[k] as usize + 1] += 1;
        }
        for a in 0..g.n_nodes {
            start[a + 1] += start[a];
        }
        let mut fill = start.clone();
        let mut at = vec![0u32; start[g.n_nodes]];
        for k in 0..ne {
            for a in [g.edge_i[k] as usize, g.edge_j[k] as usize] {
                at[fill[a]] = k as u32;
                fill[a] += 1;
            }
        }
        let mut seen = vec![false; g.n_nodes];
        let mut level: Vec<usize> = Vec::new();
        for k in (0..ne).filter(|&k| needed[k]) {
            for a in [g.edge_i[k] as usize, g.edge_j[k] as usize] {
                if !seen[a] {
                    seen[a] = true;
                    level.push(a);
                }
            }
        }
        for _ in 0..message_passing - 1 {
            let mut next = Vec::new();
            for &a in &level {
                for &k in &at[start[a]..start[a + 1]] {
                    let k = k as usize;
                    keep[k] = true;
                    for b in [g.edge_i[k] as usize, g.edge_j[k] as usize] {
                        if !seen[b] {
                            seen[b] = true;
                            next.push(b);
                        }
                    }
                }
            }
            level = next;
        }
    }
    let edges: Vec<usize> = (0..ne).filter(|&k| keep[k]).collect();
    // the nodes of the kept edges, renumbered in their original order
    let mut used = vec![false; g.n_nodes];
    for &k in &edges {
        used[g.edge_i[k] as usize] = true;
        used[g.edge_j[k] as usize] = true;
    }
    let nodes: Vec<usize> = (0..g.n_nodes).filter(|&a| used[a]).collect();
    let mut node_new = vec![u32::MAX; g.n_nodes];
    for (new, &a) in nodes.iter().enumerate() {
        node_new[a] = new as u32;
    }
    let graph = Graph {
        n_nodes: nodes.len(),
        edge_i: edges.iter().map(|&k| node_new[g.edge_i[k] as usize]).collect(),
        edge_j: edges.iter().map(|&k| node_new[g.edge_j[k] as usize]).collect(),
        edge_x: g.edge_x.select(Axis(0), &edges),
        node_x: g.node_x.select(Axis(0), &nodes),
        frames: edges.iter().map(|&k| g.frames[k]).collect(),
        agg: g.agg.as_ref().map(|a| edges.iter().map(|&k| a[k]).collect()),
    };
    Subgraph { graph, edges }
}
