//! Normal (elastic) sub-models: LAMMPS `pair granular` keywords `hooke`, `hertz`,
//! `hertz/material` (gran_sub_mod_normal.cpp, 22 Jul 2025): their force, validation and
//! resolution (declared in [`super::registry::SUB_MODELS`]).

use super::registry::SubModelInfo;
use super::spec::ContactSpec;
use crate::error::{coeff_err, Result};

/// 4/3 with the same rounding as LAMMPS's `FOURTHIRDS`.
pub const FOUR_THIRDS: f64 = 1.333_333_333_333_333_333_33;

/// Hookean elastic normal force F = k delta [force]; `k` [force/length], `delta` [length].
#[inline(always)]
pub fn hooke_normal_force(k: f64, delta: f64) -> f64 {
    k * delta
}

/// Hertzian elastic normal force F = k a delta [force] (Johnson 1985, eq. 4.23 with
/// a = sqrt(R_eff delta)); `k` [force/length^2], `a` contact radius, `delta` overlap [length].
#[inline(always)]
pub fn hertz_normal_force(k: f64, a: f64, delta: f64) -> f64 {
    k * a * delta
}

/// Effective Young's modulus of two materials, E* = 1/((1 - nu1^2)/E1 + (1 - nu2^2)/E2)
/// [pressure] (LAMMPS `mix_stiffnessE`).
#[inline]
pub fn effective_youngs_modulus(e1: f64, e2: f64, nu1: f64, nu2: f64) -> f64 {
    let f1 = (1.0 - nu1 * nu1) / e1;
    let f2 = (1.0 - nu2 * nu2) / e2;
    1.0 / (f1 + f2)
}

/// Effective shear modulus of two materials, G* = 1/(2(2 - nu1)(1 + nu1)/E1 + 2(2 - nu2)(1 + nu2)/E2)
/// [pressure] (LAMMPS `mix_stiffnessG`); Mindlin's tangential stiffness is 8 G* a.
#[inline]
pub fn effective_shear_modulus(e1: f64, e2: f64, nu1: f64, nu2: f64) -> f64 {
    let f1 = 2.0 * (2.0 - nu1) * (1.0 + nu1) / e1;
    let f2 = 2.0 * (2.0 - nu2) * (1.0 + nu2) / e2;
    1.0 / (f1 + f2)
}

/// A resolved normal sub-model of one type pair.
#[derive(Clone, Debug, PartialEq)]
pub enum NormalModel {
    /// `hooke k_n eta_n0`: F = k_n delta.
    Hooke { k: f64, damp: f64 },
    /// `hertz k_n eta_n0`: F = k_n a delta.
    Hertz { k: f64, damp: f64 },
    /// `hertz/material E eta_n0 nu`: F = (4/3) E* a delta. `emod` is the input E for an explicit
    /// pair and the mixed E* for a mixed pair (as LAMMPS stores it); `k` = (4/3) E*.
    HertzMaterial { emod: f64, damp: f64, poiss: f64, k: f64 },
}

impl NormalModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            NormalModel::Hooke { .. } => "hooke",
            NormalModel::Hertz { .. } => "hertz",
            NormalModel::HertzMaterial { .. } => "hertz/material",
        }
    }

    /// The second coefficient (eta_n0 for velocity/mass_velocity/viscoelastic damping, the
    /// restitution coefficient for tsuji/coeff_restitution).
    pub fn damp(&self) -> f64 {
        match *self {
            NormalModel::Hooke { damp, .. } | NormalModel::Hertz { damp, .. } | NormalModel::HertzMaterial { damp, .. } => damp,
        }
    }

    /// (E, nu) for models with material properties (needed by `mindlin NULL`).
    pub fn material(&self) -> Option<(f64, f64)> {
        match *self {
            NormalModel::HertzMaterial { emod, poiss, .. } => Some((emod, poiss)),
            _ => None,
        }
    }

    /// Elastic normal force [force] for overlap `delta` and contact radius `a`.
    #[inline(always)]
    pub fn force(&self, delta: f64, a: f64) -> f64 {
        match *self {
            NormalModel::Hooke { k, .. } => hooke_normal_force(k, delta),
            NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } => hertz_normal_force(k, a, delta),
        }
    }

    /// The normal stiffness coefficient (k_n, or (4/3) E*).
    pub fn stiffness(&self) -> f64 {
        match *self {
            NormalModel::Hooke { k, .. } | NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } => k,
        }
    }

    /// Force scale F_s [force] of a contact of effective radius `r_eff`: the elastic force at
    /// an overlap equal to R_eff, so that F_ne / F_s is a function of delta / R_eff alone:
    /// k R^2 for Hertz (F_ne / F_s = (delta/R)^1.5), k R for Hooke (F_ne / F_s = delta/R).
    pub fn force_scale(&self, r_eff: f64) -> f64 {
        match *self {
            NormalModel::Hooke { k, .. } => k * r_eff,
            NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } => k * r_eff * r_eff,
        }
    }
}

/// Checks hooke's and hertz's stiffness k_n [force/length, force/length^2] >= 0.
pub(super) fn validate_spring(row: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    let k = spec.normal.coeffs[0].value();
    if !(k >= 0.0) {
        return coeff_err(format!("{} normal model: {} = {k} must be >= 0", row.keyword, row.coeffs[0]));
    }
    Ok(())
}

/// Checks hertz/material's E [pressure] > 0 and, for an explicit pair, nu in (-1, 0.5].
pub(super) fn validate_material(row: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    let c = |k: usize| spec.normal.coeffs[k].value();
    if !(c(0) > 0.0) {
        return coeff_err(format!("{} normal model: {} = {} must be > 0", row.keyword, row.coeffs[0], c(0)));
    }
    if !spec.mixed && !(c(2) > -1.0 && c(2) <= 0.5) {
        return coeff_err(format!("{} normal model: {} = {} must be in (-1, 0.5]", row.keyword, row.coeffs[2], c(2)));
    }
    Ok(())
}

/// `hooke k_n eta_n0`.
pub(super) fn resolve_hooke(spec: &ContactSpec) -> NormalModel {
    let v = |k: usize| spec.normal.coeffs[k].value();
    NormalModel::Hooke { k: v(0), damp: v(1) }
}

/// `hertz k_n eta_n0`.
pub(super) fn resolve_hertz(spec: &ContactSpec) -> NormalModel {
    let v = |k: usize| spec.normal.coeffs[k].value();
    NormalModel::Hertz { k: v(0), damp: v(1) }
}

/// `hertz/material E eta_n0 nu`: an explicit pair stores E and uses E* of two equal materials;
/// a mixed pair stores E* itself (LAMMPS `GranSubModNormalHertzMaterial::mix_coeffs`).
pub(super) fn resolve_hertz_material(spec: &ContactSpec) -> NormalModel {
    let v = |k: usize| spec.normal.coeffs[k].value();
    let (emod, damp, poiss) = (v(0), v(1), v(2));
    let estar = if spec.mixed { emod } else { effective_youngs_modulus(emod, emod, poiss, poiss) };
    NormalModel::HertzMaterial { emod, damp, poiss, k: FOUR_THIRDS * estar }
}
