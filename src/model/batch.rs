//! The per-contact batch: the contacts of one force call that may take a learned force from a
//! per-contact model (M = 0), normalised into the model's element type as they are found, run
//! through the network at once and turned back into forces, in buffers kept from one call to
//! the next (a steady call allocates nothing). The numbers are those of [`Model::predict`] on
//! the same contacts: the same normalisation, the same chunks of the same kernels, the same
//! de-normalisation.

use super::features::EdgeFrame;
use super::file::{Model, Weights};
use super::network::{EdgePassBuffers, Network, Real};
use crate::contact::vec3::Vec3;

/// Rows of one element type: normalised features [rows, edge_in] and the pass's buffers.
#[derive(Debug, Default)]
struct Rows<T> {
    x: Vec<T>,
    pass: EdgePassBuffers<T>,
}

impl<T: Real> Rows<T> {
    fn push(&mut self, model: &Model, raw: &[f64]) {
        self.x.extend(raw.iter().enumerate().map(|(k, &v)| T::from(model.edge_norm.apply_one(k, v)).expect("a float converts")));
    }
    fn push_normalized_column<const N: usize>(&mut self, cols: &[[f64; N]], k: usize) {
        self.x.extend(cols.iter().map(|c| T::of_f64(c[k])));
    }
    fn run(&mut self, net: &Network<T>, rows: usize, parallel: bool) {
        net.forward_edges_into(&self.x, rows, &mut self.pass, parallel);
    }
    /// The network's (normalised) outputs of row `row` into raw[..n_out].
    fn outputs(&self, row: usize, n_out: usize, raw: &mut [f64; 4]) {
        for (v, o) in raw[..n_out].iter_mut().zip(&self.pass.out[row * n_out..(row + 1) * n_out]) {
            *v = o.to_f64().expect("a float converts");
        }
    }
}

/// The batch of one force call (see the module docs).
#[derive(Debug, Default)]
pub struct ContactBatch {
    rows: usize,
    f32: Rows<f32>,
    f64: Rows<f64>,
}

impl ContactBatch {
    /// Empties the batch for a new call (keeping its buffers).
    pub fn clear(&mut self) {
        self.rows = 0;
        self.f32.x.clear();
        self.f64.x.clear();
    }

    /// Number of contacts in the batch.
    pub fn len(&self) -> usize {
        self.rows
    }
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Appends one contact by its raw edge features (`features::edge_features`, length
    /// edge_in); returns its row.
    pub fn push(&mut self, model: &Model, raw: &[f64]) -> usize {
        debug_assert_eq!(raw.len(), model.meta.arch.edge_in);
        match &model.net {
            Weights::F32(_) => self.f32.push(model, raw),
            Weights::F64(_) => self.f64.push(model, raw),
        }
        self.rows += 1;
        self.rows - 1
    }

    /// Appends one contact by its features normalised with the model's statistics, as the
    /// columns of a block hold them (`cols[f][k]`, f over the model's edge_in features, from
    /// `Normalizer::apply_columns`: the values [`ContactBatch::push`] computes); returns its row.
    #[inline]
    pub fn push_normalized_column<const N: usize>(&mut self, model: &Model, cols: &[[f64; N]], k: usize) -> usize {
        debug_assert_eq!(cols.len(), model.meta.arch.edge_in);
        match &model.net {
            Weights::F32(_) => self.f32.push_normalized_column(cols, k),
            Weights::F64(_) => self.f64.push_normalized_column(cols, k),
        }
        self.rows += 1;
        self.rows - 1
    }

    /// Runs the network on every row, in parallel chunks on the current rayon pool when
    /// `parallel` (else on this thread: the same numbers).
    ///
    /// # Panics
    /// If the model passes messages (M > 0): its outputs depend on the graph, not on a contact.
    pub fn run(&mut self, model: &Model, parallel: bool) {
        if self.rows == 0 {
            return;
        }
        match &model.net {
            Weights::F32(n) => self.f32.run(n, self.rows, parallel),
            Weights::F64(n) => self.f64.run(n, self.rows, parallel),
        }
    }

    /// The force of row `row` (after [`ContactBatch::run`]) in the contact frame `frame`:
    /// (F_ntot [force], F_t on i [force]).
    pub fn force(&self, model: &Model, row: usize, frame: &EdgeFrame) -> (f64, Vec3) {
        let n_out = model.meta.arch.out;
        // 1 to 4 outputs: a model file's output names are checked against features.rs at load
        let mut raw = [0.0; 4];
        match &model.net {
            Weights::F32(_) => self.f32.outputs(row, n_out, &mut raw),
            Weights::F64(_) => self.f64.outputs(row, n_out, &mut raw),
        }
        model.force_of_outputs(&raw[..n_out], frame)
    }
}
