//! Rolling-resistance slot: LAMMPS keywords `none` and `sds` (gran_sub_mod_rolling.cpp and the
//! rolling part of `GranularModel::calculate_forces`, 22 Jul 2025).
//!
//! `sds k_roll gamma_roll mu_roll` is a spring-dashpot-slider on the rolling displacement xi_r
//! (3 history values, in the frame of the contact owner i; Luding 2008, Granular Matter 10:235;
//! Wang et al. 2015, Particuology 23:49). The rolling velocity is
//! v_rl = R_eff (omega_i - omega_j) x n (Wang et al., eq. 31). Each step (with a history update)
//! xi_r is rotated into the tangent plane keeping its length, as the tangential spring is, and
//! advanced by dt v_rl; the pseudo-force F_r = -k_roll xi_r - gamma_roll v_rl is capped at
//! mu_roll |F_n| (then xi_r is reset onto the cap). The torque on i is R_eff n x F_r, on j its
//! negative. Unlike the tangential models, the stored xi_r changes only with a history update
//! (the setup force call and single() leave it as it is).

use super::geometry::ContactGeometry;
use super::registry::SubModelInfo;
use super::spec::{Coeff, ContactSpec};
use super::vec3::*;
use crate::error::{coeff_err, Result};

/// Tolerance of the frame-rotation test, as LAMMPS's `EPSILON`.
const FRAME_EPS: f64 = 1e-10;

/// A resolved rolling sub-model.
#[derive(Clone, Debug, PartialEq)]
pub enum RollingModel {
    /// No rolling resistance: costs nothing.
    None,
    /// `sds k_roll gamma_roll mu_roll`: stiffness [force/length], damping [force time/length]
    /// and friction coefficient of the rolling spring-dashpot-slider.
    Sds { k: f64, gamma: f64, mu: f64 },
}

impl RollingModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            RollingModel::None => "none",
            RollingModel::Sds { .. } => "sds",
        }
    }

    /// The rolling pseudo-force F_r [force] of a contact with |F_n,tot| `fncrit` (None without a
    /// rolling model), advancing the rolling displacement `history` (3 values) when
    /// `history_update` (and projecting it a second time, onto the full-step normal, when
    /// `synchronized`).
    #[inline(always)]
    pub fn force(&self, g: &ContactGeometry, fncrit: f64, history: &mut [f64], history_update: bool, synchronized: bool, dt: f64) -> Option<Vec3> {
        match *self {
            RollingModel::None => None,
            RollingModel::Sds { k, gamma, mu } => Some(sds_rolling_force(k, gamma, mu, g, fncrit, history, history_update, synchronized, dt)),
        }
    }
}

/// The rolling velocity v_rl = R_eff (omega_i - omega_j) x n [length/time] (Wang et al. 2015,
/// eq. 31) for relative angular velocity `relrot` and unit normal `n`.
#[inline(always)]
pub fn rolling_velocity(reff: f64, relrot: &Vec3, n: &Vec3) -> Vec3 {
    scale3(reff, &cross3(relrot, n))
}

/// The rolling torque on i, R_eff n x F_r [force length]; the torque on j is its negative.
#[inline(always)]
pub fn rolling_torque(reff: f64, n: &Vec3, fr: &Vec3) -> Vec3 {
    scale3(reff, &cross3(n, fr))
}

/// The sds pseudo-force (module docs) with stiffness `k`, damping `gamma`, friction coefficient
/// `mu`; `history` holds xi_r [length], written back only when `history_update`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sds_rolling_force(k: f64, gamma: f64, mu: f64, g: &ContactGeometry, fncrit: f64, history: &mut [f64], history_update: bool, synchronized: bool, dt: f64) -> Vec3 {
    let frcrit = mu * fncrit;
    let vrl = rolling_velocity(g.reff, &g.relrot, &g.nx);
    let mut xi: Vec3 = [history[0], history[1], history[2]];
    if history_update {
        if dot3(&xi, &g.nx).abs() * k > FRAME_EPS * frcrit {
            xi = rotate_rescale(&xi, &g.nx);
        }
        xi = add3(&xi, &scale3(dt, &vrl));
        if synchronized && dot3(&xi, &g.nx_full).abs() * k > FRAME_EPS * frcrit {
            xi = rotate_rescale(&xi, &g.nx_full);
        }
    }
    let mut fr = add3(&scale3(-k, &xi), &scale3(-gamma, &vrl));
    let magfr = len3(&fr);
    if magfr > frcrit {
        if len3(&xi) != 0.0 {
            let (k_inv, magfr_inv) = (1.0 / k, 1.0 / magfr);
            // xi = (-F_rcrit/(k |F_r|)) F_r - (gamma/k) v_rl, in LAMMPS's order of products
            xi = add3(&scale3(-frcrit * k_inv * magfr_inv, &fr), &scale3(-gamma * k_inv, &vrl));
            fr = scale3(frcrit * magfr_inv, &fr);
        } else {
            fr = [0.0; 3];
        }
    }
    if history_update {
        history[..3].copy_from_slice(&xi);
    }
    fr
}

/// Checks every coefficient of the rolling, twisting or heat sub-model `row` (stiffness, damping,
/// friction coefficient; conductivity, heat transfer coefficient) >= 0, as
/// `GranSubModRollingSDS`, `GranSubModTwistingSDS` and `GranSubModHeat{Radius,Area}` do.
pub(super) fn validate_nonnegative(row: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    let s = spec.slot(row.slot());
    for (coeff, what) in s.coeffs.iter().zip(row.coeffs) {
        let v = coeff.value();
        if !(v >= 0.0) {
            return coeff_err(format!("{} {} model: {what} = {v} must be >= 0", s.name, row.slot().keyword()));
        }
    }
    Ok(())
}

/// `sds k_roll gamma_roll mu_roll`.
pub(super) fn resolve_sds(c: &[Coeff]) -> RollingModel {
    RollingModel::Sds { k: c[0].value(), gamma: c[1].value(), mu: c[2].value() }
}
