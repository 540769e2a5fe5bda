//! What training derives from the training split and stores with the weights: the input
//! normalisation, the output scales, the trust envelope and the scales of the tangential basis.
//! A model fine-tuned from another keeps that model's ([`Stats::of_model`]): its weights belong to
//! its normalisation.

use crate::dataset::graph::LabelledGraph;
use crate::model::envelope::Envelope;
use crate::model::features::{NormalOutput, OutputUnit};
use crate::model::normalization::{Normalizer, OutputScale};
use crate::model::Model;
use ndarray::{concatenate, Array1, Array2, Axis};

/// Statistics of the training split.
#[derive(Clone, Debug)]
pub struct Stats {
    pub edge: Normalizer,
    pub node: Normalizer,
    pub out: OutputScale,
    pub envelope: Envelope,
    pub basis_eps: [f64; 2],
    /// The output unit whose scales the graphs' frames carry (the rollout loss computes the
    /// same from its positions).
    pub unit: OutputUnit,
    /// The normal output (with [`NormalOutput::Dissipative`] the network has one more output,
    /// the damping coefficient, of shift 0 and scale 1).
    pub normal: NormalOutput,
    /// The normal loss's unit: the standard deviation of the training contacts' y0 = F_ntot /
    /// F_o (the first output's scale, except for [`NormalOutput::DissipativeLoad`], whose first
    /// output is y_el of y0 = y_el d^p - ...).
    pub normal_loss_scale: f64,
}

/// The statistics of the training graphs `train`, whose frames carry the output scales of `unit`,
/// for a model of normal output `normal`.
pub fn stats(train: &[&LabelledGraph], friction: bool, unit: OutputUnit, normal: NormalOutput) -> Stats {
    let ex: Vec<_> = train.iter().map(|g| g.graph.edge_x.view()).collect();
    let nx: Vec<_> = train.iter().map(|g| g.graph.node_x.view()).collect();
    let ex = concatenate(Axis(0), &ex).expect("same width");
    let nx = concatenate(Axis(0), &nx).expect("same width");
    let (mut yn, mut tmag, mut ximag, mut vtmag) = (vec![], 0.0, 0.0, 0.0);
    let mut n = 0.0;
    for g in train {
        let t = &g.target_fn;
        for (k, f) in g.graph.frames.iter().enumerate() {
            yn.push(t[k] / f.fs);
            if let Some(ft) = &g.target_ft {
                let m2: f64 = (0..3).map(|d| ft[[k, d]].powi(2)).sum::<f64>() / (f.fst * f.fst);
                tmag += m2;
                ximag += f.xi.iter().map(|v| v * v).sum::<f64>();
                vtmag += f.vt.iter().map(|v| v * v).sum::<f64>();
            }
            n += 1.0;
        }
    }
    let elastic = elastic_output_scale(train, normal);
    let yn = Array2::from_shape_vec((yn.len(), 1), yn).unwrap();
    let ny = Normalizer::fit(yn.view());
    let (mut shift, mut scale) = match elastic {
        Some(m) => (vec![m], vec![m.abs().max(f64::MIN_POSITIVE)]),
        None => (vec![ny.mean[0]], vec![ny.std[0]]),
    };
    let basis_eps = [(ximag / n).sqrt().max(1e-300), (vtmag / n).sqrt().max(1e-300)];
    if friction {
        let st = (tmag / n).sqrt();
        shift.extend([0.0, 0.0]);
        scale.extend([st, st]);
    }
    if normal.is_dissipative() {
        // softplus(z) s_c is the damping coefficient in the units of NormalOutput::viscous_load,
        // of order 1 for pair granular's laws (a Hertz dashpot's c in c |v/v_s| d^(1/4))
        shift.push(0.0);
        scale.push(1.0);
    }
    Stats {
        edge: Normalizer::fit(ex.view()),
        node: Normalizer::fit(nx.view()),
        out: OutputScale { shift: Array1::from_vec(shift), scale: Array1::from_vec(scale) },
        envelope: Envelope::fit(ex.view()),
        basis_eps,
        unit,
        normal,
        normal_loss_scale: ny.std[0],
    }
}

/// The shift and scale of the elastic output y_el of [`NormalOutput::DissipativeLoad`] (None
/// for the other normal outputs): the median m of y0 / d^p over the training contacts with d > 0
/// (1 for an elastic contact of hooke, hertz and hertz/material; the damping moves it little in
/// the quasi-static states that make up most of the data), so that y_el = m (1 + r) of the
/// network's normalised output r.
fn elastic_output_scale(train: &[&LabelledGraph], normal: NormalOutput) -> Option<f64> {
    let NormalOutput::DissipativeLoad { .. } = normal else { return None };
    let mut r: Vec<f64> = vec![];
    for g in train {
        for (k, f) in g.graph.frames.iter().enumerate() {
            let load = normal.elastic_load(f.delta_over_r);
            let v = g.target_fn[k] / f.fs / load;
            if load > 0.0 && v.is_finite() {
                r.push(v);
            }
        }
    }
    if r.is_empty() {
        return Some(1.0);
    }
    let mid = r.len() / 2;
    let (_, m, _) = r.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

impl Stats {
    /// The statistics stored in a model file.
    pub fn of_model(m: &Model) -> Stats {
        Stats { edge: m.edge_norm.clone(), node: m.node_norm.clone(), out: m.out.clone(), envelope: m.envelope.clone(), basis_eps: m.meta.basis_eps, unit: m.meta.output_unit, normal: m.meta.normal_output, normal_loss_scale: m.out.scale[0] }
    }
}
