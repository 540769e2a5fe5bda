//! The contact graph of one force call for a message-passing model (M > 0), in buffers kept
//! from one call to the next (a steady call allocates nothing): the contacts' raw features and
//! node pairs as the analytic pass finds them, the node features, the receptive field of the
//! contacts that may take a learned force (`receptive.rs`), its normalised inputs in the model's
//! element type, and the network's pass over it. The numbers are those of
//! [`Model::predict_needed`] on the same graph: the same node features, the same field, the same
//! normalisation, kernels and de-normalisation; only work whose result nothing reads is left out
//! (the last edge update and the decoder run on the needed contacts alone).

use super::features::EdgeFrame;
use super::file::{Model, Weights};
use super::network::{grow, GraphPassBuffers, Network, NodeExchange, Real};
use crate::contact::vec3::Vec3;

/// Not in the field / not decoded.
const NONE: u32 = u32::MAX;

/// The field's normalised inputs in one element type and the pass's buffers.
#[derive(Debug, Default)]
struct Rows<T> {
    ex: Vec<T>,
    nx: Vec<T>,
    pass: GraphPassBuffers<T>,
}

impl<T: Real> Rows<T> {
    #[allow(clippy::too_many_arguments)]
    fn fill(&mut self, model: &Model, raw: &[f64], nf: usize, field: &[u32], node_x: &[[f64; 2]]) {
        self.ex.clear();
        for &k in field {
            let r = &raw[k as usize * nf..(k as usize + 1) * nf];
            self.ex.extend(r.iter().enumerate().map(|(c, &v)| T::from(model.edge_norm.apply_one(c, v)).expect("a float converts")));
        }
        self.nx.clear();
        for x in node_x {
            self.nx.extend(x.iter().enumerate().map(|(c, &v)| T::from(model.node_norm.apply_one(c, v)).expect("a float converts")));
        }
    }
    /// Grows the buffers for a graph of `ne` edges and `nn` nodes.
    fn reserve(&mut self, net: &Network<T>, ne: usize, nn: usize) {
        grow(&mut self.ex, ne * net.arch.edge_in);
        grow(&mut self.nx, nn * net.arch.node_in);
        self.pass.reserve(&net.arch, ne, nn);
    }
    #[allow(clippy::too_many_arguments)]
    fn run(&mut self, net: &Network<T>, ne: usize, nn: usize, ei: &[u32], ej: &[u32], senders: &[bool], decode: Option<&[u32]>, parallel: bool, exchange: Option<&dyn NodeExchange>) {
        net.forward_graph_into(&self.ex, ne, &self.nx, nn, ei, ej, senders, decode, &mut self.pass, parallel, exchange);
    }
    fn output(&self, row: usize, k: usize, n_out: usize) -> f64 {
        self.pass.out[row * n_out + k].to_f64().expect("a float converts")
    }
}

/// The graph of one force call (see the module docs).
#[derive(Debug, Default)]
pub struct GraphBatch {
    /// Per contact: raw edge features [contacts, edge_in], graph nodes, whether it sends
    /// messages (a contact listed twice counts once), whether its learned force is needed.
    raw: Vec<f64>,
    ei: Vec<u32>,
    ej: Vec<u32>,
    sends: Vec<bool>,
    needed: Vec<bool>,
    /// Contacts and radii per node (for the node features).
    z: Vec<f64>,
    rsum: Vec<f64>,
    /// The receptive field: node -> edges (CSR), the breadth-first levels, the kept edges.
    start: Vec<usize>,
    fill: Vec<usize>,
    at: Vec<u32>,
    seen: Vec<bool>,
    level: Vec<u32>,
    next: Vec<u32>,
    keep: Vec<bool>,
    /// The field's edges (ascending), their renumbered nodes and sender flags, its nodes
    /// (ascending) with their features.
    field: Vec<u32>,
    sub_i: Vec<u32>,
    sub_j: Vec<u32>,
    sub_sends: Vec<bool>,
    nodes: Vec<u32>,
    node_new: Vec<u32>,
    node_x: Vec<[f64; 2]>,
    /// The field rows that are decoded (the needed contacts) and each contact's decoded row.
    decode: Vec<u32>,
    row_of: Vec<u32>,
    f32: Rows<f32>,
    f64: Rows<f64>,
    /// Node sums in f64 for a [`NodeExchange`] [nodes, 2].
    comm: Vec<f64>,
}

impl GraphBatch {
    /// Empties the batch for a new call (keeping its buffers).
    pub fn clear(&mut self) {
        self.raw.clear();
        self.ei.clear();
        self.ej.clear();
        self.sends.clear();
        self.needed.clear();
        self.decode.clear();
        self.row_of.clear();
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.ei.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ei.is_empty()
    }

    /// Appends one contact: its raw edge features (`features::edge_features`), its graph nodes
    /// (force +F on i), whether it sends messages and counts in the node features, and whether
    /// its learned force is needed. Returns its index.
    pub fn push(&mut self, raw: &[f64], i: u32, j: u32, sends: bool, needed: bool) -> usize {
        self.raw.extend_from_slice(raw);
        self.ei.push(i);
        self.ej.push(j);
        self.sends.push(sends);
        self.needed.push(needed);
        self.ei.len() - 1
    }

    /// Runs the network on the receptive field of the needed contacts of a graph of `n_nodes`
    /// nodes with radii `radius` (indexed by node), on the current rayon pool when `parallel`
    /// (else on this thread: the same numbers). On one MPI rank of several (`exchange`; nodes
    /// are then the rank's atoms, owned then ghost), the whole graph of the rank is run, its node
    /// sums and every step completed across ranks (see [`NodeExchange`]), so that the forces are
    /// those of the whole contact network on any number of ranks.
    ///
    /// # Panics
    /// If the model is per-contact (M = 0: see `batch.rs`), or a node index is out of range.
    pub fn run(&mut self, model: &Model, n_nodes: usize, radius: &[f64], parallel: bool, exchange: Option<&dyn NodeExchange>) {
        let m = model.meta.arch.message_passing;
        assert!(m > 0, "the graph batch is for message-passing models");
        let ne = self.ei.len();
        self.row_of.clear();
        self.row_of.resize(ne, NONE);
        self.decode.clear();
        if !self.needed.iter().any(|&n| n) {
            return;
        }
        assert!(radius.len() >= n_nodes, "one radius per node");
        // the field varies in size from call to call: every buffer is sized by the whole graph
        self.reserve(ne, n_nodes);
        match &model.net {
            Weights::F32(n) => self.f32.reserve(n, ne, n_nodes),
            Weights::F64(n) => self.f64.reserve(n, ne, n_nodes),
        }
        self.node_features(n_nodes, radius);
        match exchange {
            Some(x) => self.whole_graph(n_nodes, radius, x),
            None => self.receptive_field(n_nodes, m, radius),
        }
        let nf = self.raw.len() / ne;
        let (nsub, nn) = (self.field.len(), self.nodes.len());
        // M = 1: the field is the needed contacts, all decoded
        let decode = (self.decode.len() < nsub).then_some(&self.decode[..]);
        match &model.net {
            Weights::F32(n) => {
                self.f32.fill(model, &self.raw, nf, &self.field, &self.node_x);
                self.f32.run(n, nsub, nn, &self.sub_i, &self.sub_j, &self.sub_sends, decode, parallel, exchange);
            }
            Weights::F64(n) => {
                self.f64.fill(model, &self.raw, nf, &self.field, &self.node_x);
                self.f64.run(n, nsub, nn, &self.sub_i, &self.sub_j, &self.sub_sends, decode, parallel, exchange);
            }
        }
    }

    /// The learned force of contact `k` (after [`GraphBatch::run`]) in its frame: (F_ntot
    /// [force], F_t on i [force]); None when it was not needed.
    pub fn force(&self, model: &Model, k: usize, frame: &EdgeFrame) -> Option<(f64, Vec3)> {
        let row = *self.row_of.get(k)?;
        if row == NONE {
            return None;
        }
        let n_out = model.meta.arch.out;
        let mut raw = [0.0; 4];
        for (c, v) in raw[..n_out].iter_mut().enumerate() {
            *v = match &model.net {
                Weights::F32(_) => self.f32.output(row as usize, c, n_out),
                Weights::F64(_) => self.f64.output(row as usize, c, n_out),
            };
        }
        Some(model.force_of_outputs(&raw[..n_out], frame))
    }

    /// Grows the buffers of the node features and of the receptive field for `ne` contacts
    /// and `n_nodes` nodes.
    fn reserve(&mut self, ne: usize, n_nodes: usize) {
        for v in [&mut self.z, &mut self.rsum] {
            grow(v, n_nodes);
        }
        for v in [&mut self.start, &mut self.fill] {
            grow(v, n_nodes + 1);
        }
        for v in [&mut self.level, &mut self.next, &mut self.nodes, &mut self.node_new] {
            grow(v, n_nodes);
        }
        grow(&mut self.at, 2 * ne);
        for v in [&mut self.field, &mut self.sub_i, &mut self.sub_j, &mut self.decode] {
            grow(v, ne);
        }
        for v in [&mut self.keep, &mut self.sub_sends] {
            grow(v, ne);
        }
        grow(&mut self.seen, n_nodes);
        grow(&mut self.node_x, n_nodes);
    }

    /// The sums behind the node features of `graph::node_features` (the same sums in the same
    /// order); [`GraphBatch::receptive_field`] makes the features of the field's nodes.
    fn node_features(&mut self, n_nodes: usize, radius: &[f64]) {
        self.z.clear();
        self.z.resize(n_nodes, 0.0);
        self.rsum.clear();
        self.rsum.resize(n_nodes, 0.0);
        for k in 0..self.ei.len() {
            if !self.sends[k] {
                continue;
            }
            let (i, j) = (self.ei[k] as usize, self.ej[k] as usize);
            self.z[i] += 1.0;
            self.z[j] += 1.0;
            self.rsum[i] += radius[j];
            self.rsum[j] += radius[i];
        }
    }

    /// The whole graph as the field, on one rank of several: every contact, every atom a node
    /// (in its own numbering), the node sums completed across ranks before the features are made,
    /// and the features of ghosts taken from their owners.
    fn whole_graph(&mut self, n_nodes: usize, radius: &[f64], x: &dyn NodeExchange) {
        let ne = self.ei.len();
        if x.sum_ghosts() {
            self.comm.clear();
            for a in 0..n_nodes {
                self.comm.push(self.z[a]);
                self.comm.push(self.rsum[a]);
            }
            x.reverse_sum(&mut self.comm, 2);
            for a in 0..n_nodes {
                self.z[a] = self.comm[2 * a];
                self.rsum[a] = self.comm[2 * a + 1];
            }
        }
        self.comm.clear();
        for a in 0..n_nodes {
            let z = self.z[a];
            // as graph::node_features: contacts / 6, radius over the neighbours' mean radius
            let r = if z > 0.0 { radius[a] / (self.rsum[a] / z) } else { 1.0 };
            self.comm.push(z / 6.0);
            self.comm.push(r);
        }
        x.forward(&mut self.comm, 2);
        self.nodes.clear();
        self.node_x.clear();
        for a in 0..n_nodes {
            self.nodes.push(a as u32);
            self.node_x.push([self.comm[2 * a], self.comm[2 * a + 1]]);
        }
        self.field.clear();
        self.field.extend(0..ne as u32);
        self.sub_i.clear();
        self.sub_i.extend_from_slice(&self.ei);
        self.sub_j.clear();
        self.sub_j.extend_from_slice(&self.ej);
        self.sub_sends.clear();
        self.sub_sends.extend_from_slice(&self.sends);
        self.decode.clear();
        for k in 0..ne {
            if self.needed[k] {
                self.row_of[k] = self.decode.len() as u32;
                self.decode.push(k as u32);
            }
        }
    }

    /// The receptive field of the needed contacts (as `receptive::receptive_field`), its
    /// renumbered graph, its nodes' features and the decoded rows.
    fn receptive_field(&mut self, n_nodes: usize, m: usize, radius: &[f64]) {
        let ne = self.ei.len();
        self.keep.clear();
        self.keep.extend_from_slice(&self.needed);
        if m >= 2 {
            self.start.clear();
            self.start.resize(n_nodes + 1, 0);
            for k in 0..ne {
                self.start[self.ei[k] as usize + 1] += 1;
                self.start[self.ej[k] as usize + 1] += 1;
            }
            for a in 0..n_nodes {
                self.start[a + 1] += self.start[a];
            }
            self.fill.clear();
            self.fill.extend_from_slice(&self.start);
            self.at.clear();
            self.at.resize(self.start[n_nodes], 0);
            for k in 0..ne {
                for a in [self.ei[k] as usize, self.ej[k] as usize] {
                    self.at[self.fill[a]] = k as u32;
                    self.fill[a] += 1;
                }
            }
            self.seen.clear();
            self.seen.resize(n_nodes, false);
            self.level.clear();
            for k in 0..ne {
                if self.needed[k] {
                    for a in [self.ei[k], self.ej[k]] {
                        if !self.seen[a as usize] {
                            self.seen[a as usize] = true;
                            self.level.push(a);
                        }
                    }
                }
            }
            for _ in 0..m - 1 {
                self.next.clear();
                for &a in &self.level {
                    let a = a as usize;
                    for &k in &self.at[self.start[a]..self.start[a + 1]] {
                        let k = k as usize;
                        self.keep[k] = true;
                        for b in [self.ei[k], self.ej[k]] {
                            if !self.seen[b as usize] {
                                self.seen[b as usize] = true;
                                self.next.push(b);
                            }
                        }
                    }
                }
                std::mem::swap(&mut self.level, &mut self.next);
            }
        }
        self.field.clear();
        self.field.extend((0..ne as u32).filter(|&k| self.keep[k as usize]));
        // the nodes of the kept edges, renumbered in their original order
        self.node_new.clear();
        self.node_new.resize(n_nodes, NONE);
        for &k in &self.field {
            self.node_new[self.ei[k as usize] as usize] = 0;
            self.node_new[self.ej[k as usize] as usize] = 0;
        }
        self.nodes.clear();
        self.node_x.clear();
        for a in 0..n_nodes {
            if self.node_new[a] != NONE {
                self.node_new[a] = self.nodes.len() as u32;
                self.nodes.push(a as u32);
                let z = self.z[a];
                // as graph::node_features: contacts / 6, radius over the neighbours' mean radius
                let r = if z > 0.0 { radius[a] / (self.rsum[a] / z) } else { 1.0 };
                self.node_x.push([z / 6.0, r]);
            }
        }
        self.sub_i.clear();
        self.sub_j.clear();
        self.sub_sends.clear();
        self.decode.clear();
        for (s, &k) in self.field.iter().enumerate() {
            let k = k as usize;
            self.sub_i.push(self.node_new[self.ei[k] as usize]);
            self.sub_j.push(self.node_new[self.ej[k] as usize]);
            self.sub_sends.push(self.sends[k]);
            if self.needed[k] {
                self.row_of[k] = self.decode.len() as u32;
                self.decode.push(s as u32);
            }
        }
    }

}
