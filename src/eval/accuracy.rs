//! The accuracy floor of a learned model: the overlap below which its forces are not accurate.
//!
//! A network fitted to forces spanning orders of magnitude has a roughly constant absolute error,
//! so its relative error grows without bound at the weakest contacts: on the default model's
//! test run, the weakest 5% of the contacts (by normal force) have a median relative error of
//! 32%, the next 5% of 7%, and the strongest half below 1%. Inside the feature envelope such a
//! contact is still "known", yet its force is wrong; a scene made only of weak contacts (a pile
//! under its own weight) then runs on wrong forces. The floor is measured on the validation
//! contacts at the end of training (`gnn-train train`, or `gnn-train calibrate` for an existing
//! model), stored in the model file ([`crate::model::file::AccuracyFloor`]), and pair gnn treats
//! a contact with delta/R below it as outside the envelope.

use crate::dataset::graph::LabelledGraph;
use crate::model::file::AccuracyFloor;
use crate::model::Model;

/// Default tolerance: above the floor, 90% of the contacts of every bin have a force error of at
/// most 10% of their force.
pub const LOAD_FLOOR_TOL: f64 = 0.1;
/// The floor of a model none of whose bins is accurate enough (finite, so that it can be stored).
pub const NOTHING_TRUSTED: f64 = f64::MAX;
/// Equal-count bins of delta/R over the validation contacts.
pub const LOAD_FLOOR_BINS: usize = 20;

/// Measures the floor of `model` on graphs built from data (the validation split) with
/// tolerance `tol` and [`LOAD_FLOOR_BINS`] bins: the floor, the tolerance, and the fraction of
/// these contacts below it.
pub fn measure_floor(model: &Model, graphs: &[&LabelledGraph], tol: f64) -> AccuracyFloor {
    measure_floor_in_bins(model, graphs, tol, LOAD_FLOOR_BINS)
}

/// [`measure_floor`] with `bins` equal-count bins (more bins: a finer floor, each bin's 90th
/// percentile from fewer contacts).
pub fn measure_floor_in_bins(model: &Model, graphs: &[&LabelledGraph], tol: f64, bins: usize) -> AccuracyFloor {
    let preds: Vec<_> = graphs.iter().map(|g| model.predict(&g.graph)).collect();
    let (x, e) = super::metrics::contact_relative_errors(graphs, &preds);
    let floor = load_floor(&x, &e, bins, tol);
    let below = x.iter().filter(|&&v| v < floor).count() as f64 / x.len().max(1) as f64;
    AccuracyFloor { delta_over_r_min: floor, p90_rel_error: tol, val_below_fraction: below }
}

/// The floor of delta/R: the lower edge of the lowest of `bins` equal-count bins (contacts sorted
/// by `delta_over_r`) from which on every bin's 90th percentile of `rel_err` is at most `tol`.
/// 0 if every bin passes (no floor); [`NOTHING_TRUSTED`] if even the top bin fails or there are
/// fewer contacts than bins.
pub fn load_floor(delta_over_r: &[f64], rel_err: &[f64], bins: usize, tol: f64) -> f64 {
    assert_eq!(delta_over_r.len(), rel_err.len(), "one error per contact");
    let mut idx: Vec<usize> = (0..delta_over_r.len()).filter(|&k| delta_over_r[k].is_finite() && rel_err[k].is_finite()).collect();
    if bins == 0 || idx.len() < bins {
        return NOTHING_TRUSTED;
    }
    idx.sort_by(|&a, &b| delta_over_r[a].total_cmp(&delta_over_r[b]));
    let n = idx.len();
    let edge = |b: usize| b * n / bins;
    let p90 = |b: usize| {
        let mut e: Vec<f64> = idx[edge(b)..edge(b + 1)].iter().map(|&k| rel_err[k]).collect();
        e.sort_by(f64::total_cmp);
        e[((0.9 * (e.len() - 1) as f64).round() as usize).min(e.len() - 1)]
    };
    let mut lowest = bins;
    for b in (0..bins).rev() {
        if p90(b) > tol {
            break;
        }
        lowest = b;
    }
    match lowest {
        0 => 0.0,
        b if b == bins => NOTHING_TRUSTED,
        b => delta_over_r[idx[edge(b)]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_is_where_the_error_stays_below_the_tolerance() {
        // a constant absolute error of 1e-3 on forces equal to delta/R: relative error 1e-3/x
        let x: Vec<f64> = (1..=1000).map(|k| k as f64 * 1e-4).collect();
        let e: Vec<f64> = x.iter().map(|v| 1e-3 / v).collect();
        let f = load_floor(&x, &e, 20, 0.1);
        // bins of 50 contacts; the bin from 0.0051 has its 90th percentile error near
        // x = 0.0056 (0.18), the bin from 0.0101 near 0.0106 (0.094): the floor is 0.0101
        assert_eq!(f, x[100]);
        // all accurate: no floor; all inaccurate: nothing trusted; too few contacts: nothing
        assert_eq!(load_floor(&x, &vec![0.01; 1000], 20, 0.1), 0.0);
        assert_eq!(load_floor(&x, &vec![1.0; 1000], 20, 0.1), NOTHING_TRUSTED);
        assert_eq!(load_floor(&x[..5], &e[..5], 20, 0.1), NOTHING_TRUSTED);
    }

    #[test]
    fn a_bad_bin_above_good_ones_moves_the_floor_up() {
        let x: Vec<f64> = (0..200).map(|k| k as f64).collect();
        let mut e = vec![0.01; 200];
        for v in &mut e[100..110] {
            *v = 0.5; // bin 10 of 20 fails
        }
        assert_eq!(load_floor(&x, &e, 20, 0.1), 110.0);
    }
}
