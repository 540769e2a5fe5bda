//! Normal damping sub-models: LAMMPS keywords `velocity`, `mass_velocity`, `viscoelastic`,
//! `tsuji`, `coeff_restitution` (gran_sub_mod_damping.cpp, 22 Jul 2025).
//!
//! Every model gives a damping coefficient eta_n (its "prefactor") and the damping force
//! F_damp = -eta_n v_n along n; the tangential models scale eta_n by x_gamma_t. None takes
//! coefficients of its own: all read the normal model's second one (as LAMMPS's `get_damp`).
//! Validation and resolution here; the declarations in [`super::registry::SUB_MODELS`].

use super::normal::NormalModel;
use super::registry::{self, SubModelInfo};
use super::spec::ContactSpec;
use crate::error::{coeff_err, Result};
use std::f64::consts::PI;

/// Tsuji's damping factor alpha(e) (Tsuji et al. 1992; polynomial fit of Marshall 2009, eq. 53),
/// evaluated with the operation order of LAMMPS 22 Jul 2025.
pub fn tsuji_alpha(e: f64) -> f64 {
    let e2 = e * e;
    let e3 = e * e * e;
    let e4 = e2 * e2;
    let e5 = e * e4;
    let e6 = e2 * e4;
    let mut alpha = 1.2728 - 4.2783 * e + 11.087 * e2;
    alpha += -22.348 * e3 + 27.467 * e4;
    alpha += -18.022 * e5 + 4.8218 * e6;
    alpha
}

/// Damping factor of `coeff_restitution` for restitution coefficient `e`, so that a binary
/// impact rebounds with exactly `e`: for a linear spring d = -2 ln e / sqrt(pi^2 + ln^2 e); for a
/// Hertzian one d = -sqrt(3/2) 2 sqrt(5/6) ln e / sqrt(pi^2 + ln^2 e) (the LIGGGHTS form).
pub fn coeff_restitution_factor(e: f64, linear_spring: bool) -> f64 {
    let logcor = e.ln();
    if linear_spring {
        -2.0 * logcor / (PI * PI + logcor * logcor).sqrt()
    } else {
        let d = -1.224_744_871_391_588_940_67 * 1.825_741_858_350_553_803_45 * logcor;
        d / (PI * PI + logcor * logcor).sqrt()
    }
}

/// sqrt of the secant stiffness times mass, sqrt(m_eff F_ne/delta), used by tsuji and
/// coeff_restitution; 0 for a non-positive overlap or argument.
#[inline(always)]
pub fn sqrt_mass_stiffness(meff: f64, fne: f64, delta: f64) -> f64 {
    let mut arg = 0.0;
    if delta > 0.0 {
        arg = meff * fne / delta;
        if arg < 0.0 {
            arg = 0.0;
        }
    }
    arg.sqrt()
}

/// A resolved damping sub-model of one type pair.
#[derive(Clone, Debug, PartialEq)]
pub enum DampingModel {
    /// eta_n = eta_n0.
    Velocity { eta: f64 },
    /// eta_n = eta_n0 m_eff.
    MassVelocity { eta: f64 },
    /// eta_n = eta_n0 m_eff a (LAMMPS's default damping).
    Viscoelastic { eta: f64 },
    /// eta_n = alpha(e) sqrt(m_eff F_ne/delta).
    Tsuji { alpha: f64 },
    /// eta_n = d(e) sqrt(m_eff F_ne/delta).
    CoeffRestitution { d: f64 },
}

impl DampingModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            DampingModel::Velocity { .. } => "velocity",
            DampingModel::MassVelocity { .. } => "mass_velocity",
            DampingModel::Viscoelastic { .. } => "viscoelastic",
            DampingModel::Tsuji { .. } => "tsuji",
            DampingModel::CoeffRestitution { .. } => "coeff_restitution",
        }
    }

    /// Damping coefficient eta_n [mass/time] of a contact with effective mass `meff`, contact
    /// radius `a`, elastic normal force `fne` and overlap `delta`.
    #[inline(always)]
    pub fn prefactor(&self, meff: f64, a: f64, fne: f64, delta: f64) -> f64 {
        match *self {
            DampingModel::Velocity { eta } => eta,
            DampingModel::MassVelocity { eta } => eta * meff,
            DampingModel::Viscoelastic { eta } => eta * meff * a,
            DampingModel::Tsuji { alpha } => alpha * sqrt_mass_stiffness(meff, fne, delta),
            DampingModel::CoeffRestitution { d } => d * sqrt_mass_stiffness(meff, fne, delta),
        }
    }
}

/// The damping coefficient of a spec: its normal model's second coefficient.
fn damping_coefficient(spec: &ContactSpec) -> f64 {
    spec.normal.coeffs[1].value()
}

/// Checks the damping coefficient eta_n0 >= 0 (velocity [mass/time], mass_velocity [1/time],
/// viscoelastic [1/(time length)]).
pub(super) fn validate_coefficient(_: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    let damp = damping_coefficient(spec);
    if !(damp >= 0.0) {
        return coeff_err(format!("{} normal model: damping coefficient = {damp} must be >= 0", spec.normal.name));
    }
    Ok(())
}

/// Checks that the damping coefficient, a restitution coefficient e for tsuji and
/// coeff_restitution, is in (0, 1], and that the normal model is not cohesive (LAMMPS's
/// `allow_cohesion = 0` of these two: their damping reads sqrt(m_eff F_ne/delta), which an
/// adhesive F_ne makes meaningless).
pub(super) fn validate_restitution(row: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    if registry::cohesive_normal(spec) {
        return coeff_err(format!("{} damping cannot be used with a cohesive normal model ({})", row.keyword, spec.normal.name));
    }
    let damp = damping_coefficient(spec);
    if !(damp > 0.0 && damp <= 1.0) {
        return coeff_err(format!(
            "{} normal model with {} damping: restitution coefficient e = {damp} must be in (0, 1]",
            spec.normal.name, row.keyword
        ));
    }
    Ok(())
}

/// `velocity`: eta_n0 = the normal model's damping coefficient.
pub(super) fn resolve_velocity(normal: &NormalModel) -> DampingModel {
    DampingModel::Velocity { eta: normal.damp() }
}

/// `mass_velocity`.
pub(super) fn resolve_mass_velocity(normal: &NormalModel) -> DampingModel {
    DampingModel::MassVelocity { eta: normal.damp() }
}

/// `viscoelastic`.
pub(super) fn resolve_viscoelastic(normal: &NormalModel) -> DampingModel {
    DampingModel::Viscoelastic { eta: normal.damp() }
}

/// `tsuji`: alpha(e) from the restitution coefficient.
pub(super) fn resolve_tsuji(normal: &NormalModel) -> DampingModel {
    DampingModel::Tsuji { alpha: tsuji_alpha(normal.damp()) }
}

/// `coeff_restitution`: d(e), for a linear spring when the normal model is hooke.
pub(super) fn resolve_coeff_restitution(normal: &NormalModel) -> DampingModel {
    DampingModel::CoeffRestitution { d: coeff_restitution_factor(normal.damp(), matches!(normal, NormalModel::Hooke { .. })) }
}
