//! Native inference: features -> normalisation -> network -> contact forces, over all edges of a
//! graph at once (rayon inside the network), in the model's element type.

use super::features::{edge_force, EdgeFrame};
use super::file::{Model, Weights};
use super::graph::Graph;
use super::network::{Network, Real};
use super::receptive::receptive_field;
use crate::contact::vec3::Vec3;
use ndarray::Array2;

/// Forces of every edge of a graph.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// F_ntot [force] (> 0 repulsive), along n from j to i.
    pub fn_total: Vec<f64>,
    /// Tangential force on i [force].
    pub ft: Vec<Vec3>,
    /// Dimensionless outputs y [E, n_out] (after de-normalisation).
    pub y: Array2<f64>,
}

fn run<T: Real>(net: &Network<T>, ex: &Array2<f64>, nx: &Array2<f64>, g: &Graph) -> Array2<f64> {
    let ex = ex.mapv(|v| T::from(v).unwrap());
    let nx = nx.mapv(|v| T::from(v).unwrap());
    net.forward(ex.view(), nx.view(), &g.edge_i, &g.edge_j, g.agg.as_deref()).mapv(|v| v.to_f64().unwrap())
}

impl Model {
    /// The network's normalised outputs for a graph (what the trainer's forward pass computes).
    pub fn forward_normalised(&self, g: &Graph) -> Array2<f64> {
        let ex = self.edge_norm.apply(g.edge_x.view());
        let nx = self.node_norm.apply(g.node_x.view());
        match &self.net {
            Weights::F32(n) => run(n, &ex, &nx, g),
            Weights::F64(n) => run(n, &ex, &nx, g),
        }
    }

    /// The force of one contact (F_ntot [force], F_t on i [force]) from the network's
    /// normalised outputs `raw` (all of them) in its frame: `OutputScale::outputs`, then
    /// `features::edge_force`.
    #[inline]
    pub fn force_of_outputs(&self, raw: &[f64], frame: &EdgeFrame) -> (f64, Vec3) {
        let mut y = [0.0; 3];
        let n = self.out.outputs(self.meta.normal_output, raw, frame, &mut y);
        edge_force(frame, &y[..n], self.meta.basis_eps)
    }

    /// Contact forces of every edge.
    pub fn predict(&self, g: &Graph) -> Prediction {
        let raw = self.forward_normalised(g);
        let n_y = if self.meta.normal_output.is_dissipative() { raw.ncols() - 1 } else { raw.ncols() };
        let mut y = Array2::zeros((raw.nrows(), n_y));
        let mut fn_total = Vec::with_capacity(raw.nrows());
        let mut ft = Vec::with_capacity(raw.nrows());
        for (k, frame) in g.frames.iter().enumerate() {
            let mut row = [0.0; 3];
            self.out.outputs(self.meta.normal_output, raw.row(k).as_slice().expect("contiguous"), frame, &mut row);
            y.row_mut(k).assign(&ndarray::ArrayView1::from(&row[..n_y]));
            let (f, t) = edge_force(frame, &row[..n_y], self.meta.basis_eps);
            fn_total.push(f);
            ft.push(t);
        }
        Prediction { fn_total, ft, y }
    }

    /// Forces of the edges marked in `needed` (None for the others): the network runs on their
    /// receptive field only (`receptive.rs`), which gives the outputs of the whole graph there.
    pub fn predict_needed(&self, g: &Graph, needed: &[bool]) -> Vec<Option<(f64, Vec3)>> {
        let mut out = vec![None; needed.len()];
        if !needed.iter().any(|&n| n) {
            return out;
        }
        if needed.iter().all(|&n| n) {
            let p = self.predict(g);
            return p.fn_total.into_iter().zip(p.ft).map(Some).collect();
        }
        let sub = receptive_field(g, needed, self.meta.arch.message_passing);
        let p = self.predict(&sub.graph);
        for (s, &k) in sub.edges.iter().enumerate() {
            if needed[k] {
                out[k] = Some((p.fn_total[s], p.ft[s]));
            }
        }
        out
    }

    /// Whether each edge's features lie inside the trust envelope widened by `margin`.
    pub fn inside_envelope(&self, g: &Graph, margin: f64) -> Vec<bool> {
        g.edge_x.rows().into_iter().map(|r| self.envelope.contains(r, margin)).collect()
    }
}
