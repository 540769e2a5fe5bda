//! Normal (elastic) sub-models: LAMMPS `pair granular` keywords `hooke`, `hertz`,
//! `hertz/material` (gran_sub_mod_normal.cpp, 22 Jul 2025).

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

    /// Whether the force needs the contact radius a.
    pub fn needs_contact_radius(&self) -> bool {
        !matches!(self, NormalModel::Hooke { .. })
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
