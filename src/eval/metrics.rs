//! Accuracy figures of predicted contact forces against recorded ones.
//!
//! - relative RMSE of F_n (and of the tangential force vector) over contacts with
//!   non-negligible force (|F| above 1% of the mean |F| of the set);
//! - R^2 and Pearson correlation of F_n;
//! - NPMNCF (Cheng & Wang 2022): per particle, the maximum normal contact force over its
//!   contacts divided by the mean of that maximum over the particles of the snapshot; Pearson
//!   correlation of predicted against recorded NPMNCF over all particles with contacts.

use crate::dataset::graph::LabelledGraph;
use crate::model::features::EDGE_DELTA_OVER_R;
use crate::model::graph::Graph;
use crate::model::infer::Prediction;
use std::collections::BTreeMap;

/// Pearson correlation of two equally long series.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

/// Relative RMSE over the entries whose true magnitude exceeds 1% of the mean magnitude.
pub fn relative_rmse(pred: &[f64], truth: &[f64], dims: usize) -> f64 {
    let n = truth.len() / dims;
    let mag: Vec<f64> = (0..n).map(|k| (0..dims).map(|d| truth[k * dims + d].powi(2)).sum::<f64>().sqrt()).collect();
    let mean = mag.iter().sum::<f64>() / n.max(1) as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for k in (0..n).filter(|&k| mag[k] > 0.01 * mean) {
        for d in 0..dims {
            num += (pred[k * dims + d] - truth[k * dims + d]).powi(2);
            den += truth[k * dims + d].powi(2);
        }
    }
    (num / den).sqrt()
}

/// NPMNCF of one graph: (recorded, predicted), for particles with at least one contact.
pub fn npmncf(g: &Graph, truth: &[f64], pred: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut mt = vec![f64::NEG_INFINITY; g.n_nodes];
    let mut mp = vec![f64::NEG_INFINITY; g.n_nodes];
    for k in 0..g.edge_i.len() {
        for a in [g.edge_i[k] as usize, g.edge_j[k] as usize] {
            mt[a] = mt[a].max(truth[k]);
            mp[a] = mp[a].max(pred[k]);
        }
    }
    let idx: Vec<usize> = (0..g.n_nodes).filter(|&a| mt[a].is_finite()).collect();
    let mean_t = idx.iter().map(|&a| mt[a]).sum::<f64>() / idx.len() as f64;
    let mean_p = idx.iter().map(|&a| mp[a]).sum::<f64>() / idx.len() as f64;
    (idx.iter().map(|&a| mt[a] / mean_t).collect(), idx.iter().map(|&a| mp[a] / mean_p).collect())
}

/// All figures over a set of graphs and their predictions.
pub fn evaluate(graphs: &[&LabelledGraph], preds: &[Prediction]) -> BTreeMap<String, f64> {
    let (mut pn, mut tn, mut pt, mut tt, mut nt, mut np) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut friction = true;
    for (g, p) in graphs.iter().zip(preds) {
        let t = &g.target_fn;
        pn.extend_from_slice(&p.fn_total);
        tn.extend(t.iter());
        match &g.target_ft {
            Some(ft) => {
                for k in 0..ft.nrows() {
                    for d in 0..3 {
                        tt.push(ft[[k, d]]);
                        pt.push(p.ft[k][d]);
                    }
                }
            }
            None => friction = false,
        }
        let tv: Vec<f64> = t.to_vec();
        let (a, b) = npmncf(&g.graph, &tv, &p.fn_total);
        nt.extend(a);
        np.extend(b);
    }
    let mean = tn.iter().sum::<f64>() / tn.len() as f64;
    let ss_tot: f64 = tn.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_res: f64 = tn.iter().zip(&pn).map(|(t, p)| (t - p).powi(2)).sum();
    let mut m = BTreeMap::new();
    m.insert("contacts".into(), tn.len() as f64);
    m.insert("normal_rel_rmse".into(), relative_rmse(&pn, &tn, 1));
    m.insert("normal_r2".into(), 1.0 - ss_res / ss_tot);
    m.insert("normal_pearson".into(), pearson(&pn, &tn));
    m.insert("npmncf_pearson".into(), pearson(&np, &nt));
    if friction && !tt.is_empty() {
        m.insert("tangential_rel_rmse".into(), relative_rmse(&pt, &tt, 3));
        m.insert("tangential_pearson".into(), pearson(&pt, &tt));
    }
    m
}

/// Per contact of graphs built from data: delta/R_eff and the relative error of
/// the whole contact force, |F_pred - F_true| / |F_true| (normal and tangential parts, which are
/// orthogonal), for [`super::accuracy::load_floor`].
pub fn contact_relative_errors(graphs: &[&LabelledGraph], preds: &[Prediction]) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut e) = (vec![], vec![]);
    for (g, p) in graphs.iter().zip(preds) {
        let t = &g.target_fn;
        for k in 0..t.len() {
            let (mut err2, mut mag2) = ((p.fn_total[k] - t[k]).powi(2), t[k] * t[k]);
            if let Some(ft) = &g.target_ft {
                for d in 0..3 {
                    err2 += (p.ft[k][d] - ft[[k, d]]).powi(2);
                    mag2 += ft[[k, d]].powi(2);
                }
            }
            x.push(g.graph.edge_x[[k, EDGE_DELTA_OVER_R]]);
            e.push(if mag2 > 0.0 { (err2 / mag2).sqrt() } else { f64::INFINITY });
        }
    }
    (x, e)
}
