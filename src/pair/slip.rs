//! The Coulomb limit of a sliding contact: its tangential force from the law, not the network.
//!
//! Every tangential model of pair granular caps the tangential force at mu |F_ntot| (the
//! contact slides: `../shared/notes/lammps-granular-formulas.md`, section 4). The network learns
//! the tangential force of the stored state (`crate::model::features`), the cap included, to
//! about the accuracy of the rest of its outputs (a test F_t RMSE of 1-2%). On a sliding contact
//! that error is an error of the friction coefficient itself, and the stress of a loose packing
//! follows the friction coefficient closely: from the same packing at pE 1e-5 of E, pair granular
//! with mu 0.45 instead of 0.5 gives a stress 31% off, at pE 1e-4 7%, at pE 1e-3 1.7% (issue 18,
//! README "Unseen scenes at three confining pressures"). So a learned contact that the law finds
//! sliding takes its tangential force on the Coulomb limit of the learned normal force instead:
//!
//!   F_t = (1 - s) F_t,learned + s mu |F_n,learned| t_a,   t_a = F_t,a / |F_t,a|,
//!
//! with the slip weight s a smoothstep of the law's mobilisation m = |F_t,a| / (mu |F_n,a|)
//! (a: the analytic law at the same state, after its cap; m = 1 for a sliding contact, m < 1
//! for a sticking one): s = 0 up to m = 1 - band, s = 1 from m = 1 on. The force stays a
//! continuous function of the state (m is, and the analytic force is), it is the law's Coulomb
//! force exactly with the learned normal force where the law slides, and the network's where the
//! contact sticks with room to spare. band 0 is the hard switch at m = 1.

use crate::contact::normal::NormalModel;
use crate::contact::vec3::*;
use crate::contact::{ContactForces, ContactModel};

/// The friction coefficient with which a contact of `model` slips onto the Coulomb limit: mu,
/// or 0 (no slip) for the cohesive normal models (dmt, jkr), whose law caps the tangential force
/// at mu |F_ne + 2 F_pulloff| rather than at mu |F_ntot|.
pub fn slip_mu(model: &ContactModel) -> f64 {
    match model.normal {
        NormalModel::Dmt { .. } | NormalModel::Jkr { .. } => 0.0,
        _ => model.tangential.mu(),
    }
}

/// The slip weight s in [0, 1] of a contact whose analytic forces (at the same state, after the
/// law's Coulomb cap) are `analytic`, with friction coefficient `mu` and band width `band` (a
/// fraction of the Coulomb limit): 0 up to the mobilisation 1 - band, 1 from 1 on, a smoothstep
/// between (band is clamped to [0, 1]); 0 for a contact without a Coulomb limit (mu |F_n,a| 0
/// or not finite).
#[inline(always)]
pub fn slip_weight(analytic: &ContactForces, mu: f64, band: f64) -> f64 {
    let limit = mu * analytic.fn_total.abs();
    if !(limit > 0.0 && limit < f64::INFINITY) {
        return 0.0;
    }
    // compared as squares where the contact sticks with room to spare: no square root
    let band = band.clamp(0.0, 1.0);
    let start = (1.0 - band) * limit;
    let t2 = lensq3(&analytic.ft);
    if t2 < start * start * (1.0 - 1e-12) {
        return 0.0;
    }
    let t = t2.sqrt();
    // the law slides: |F_t,a| is mu |F_n,a| to its rounding
    if t >= limit * (1.0 - 1e-12) {
        return 1.0;
    }
    // the hard switch: below the limit, the network's force
    if band <= 0.0 {
        return 0.0;
    }
    crate::model::envelope::smoothstep((t - start) / (limit - start))
}

/// The tangential force of a contact with learned F_ntot `fnl` and F_t `ftl` at slip weight `s`
/// (> 0, from [`slip_weight`] of the same `analytic` forces): (1 - s) ftl + s mu |fnl| t_a.
#[inline(always)]
pub fn pinned_tangential(fnl: f64, ftl: &Vec3, analytic: &ContactForces, mu: f64, s: f64) -> Vec3 {
    let coulomb = scale3(mu * fnl.abs() / len3(&analytic.ft), &analytic.ft);
    add3(&scale3(1.0 - s, ftl), &scale3(s, &coulomb))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forces(fn_total: f64, ft: Vec3) -> ContactForces {
        ContactForces { force: [0.0; 3], torque_i: [0.0; 3], torque_j: [0.0; 3], fn_total, ft, fr: [0.0; 3], twist: 0.0 }
    }

    #[test]
    fn a_sliding_contact_takes_the_coulomb_force_of_the_learned_normal_force() {
        // sliding: |F_t,a| = mu |F_n,a| (here 0.5 * 2 = 1)
        let a = forces(2.0, [0.6, -0.8, 0.0]);
        assert_eq!(slip_weight(&a, 0.5, 0.05), 1.0);
        let ft = pinned_tangential(-2.1, &[0.3, -0.5, 0.1], &a, 0.5, 1.0);
        for (got, want) in ft.iter().zip([0.6 * 1.05, -0.8 * 1.05, 0.0]) {
            assert!((got - want).abs() < 1e-15, "{ft:?}");
        }
        // sticking with room to spare: the network's force
        let stick = forces(2.0, [0.3, -0.4, 0.0]);
        assert_eq!(slip_weight(&stick, 0.5, 0.05), 0.0);
        assert_eq!(slip_weight(&stick, 0.5, 0.0), 0.0);
        // no Coulomb limit
        assert_eq!(slip_weight(&forces(0.0, [0.0; 3]), 0.5, 0.05), 0.0);
        assert_eq!(slip_weight(&a, 0.0, 0.05), 0.0);
    }

    #[test]
    fn the_slip_weight_rises_continuously_and_monotonically_through_its_band() {
        let (mu, fnorm, band) = (0.4, 3.0, 0.05);
        let limit = mu * fnorm;
        let mut last = 0.0;
        let n = 4000;
        for k in 0..=n {
            let m = 0.9 + 0.1 * k as f64 / n as f64;
            let s = slip_weight(&forces(fnorm, [0.0, m * limit, 0.0]), mu, band);
            assert!((0.0..=1.0).contains(&s) && s >= last, "m {m}: {s} after {last}");
            // smoothstep's slope is at most 15/8 per band: steps of 2.5e-5 of the limit
            assert!(s - last <= 15.0 / 8.0 * (0.1 / n as f64) / band + 1e-12, "m {m}: a jump {last} -> {s}");
            if m < 1.0 - band - 1e-9 {
                assert_eq!(s, 0.0, "m {m}");
            }
            last = s;
        }
        assert_eq!(last, 1.0);
        // the hard switch: 0 below sliding, 1 at it
        assert_eq!(slip_weight(&forces(fnorm, [0.0, 0.999 * limit, 0.0]), mu, 0.0), 0.0);
        assert_eq!(slip_weight(&forces(fnorm, [0.0, limit, 0.0]), mu, 0.0), 1.0);
    }
}
