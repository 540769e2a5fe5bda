//! Normal (elastic) sub-models: LAMMPS `pair granular` keywords `hooke`, `hertz`,
//! `hertz/material`, `dmt`, `jkr` (gran_sub_mod_normal.cpp, 22 Jul 2025): their force,
//! validation and resolution (declared in [`super::registry::SUB_MODELS`]).
//!
//! The two cohesive models take a fourth coefficient, LAMMPS's cohesion `gamma`
//! [energy/length^2]: their forces are those of JKR and DMT theory with a work of adhesion
//! w = 2 gamma (Johnson 1985, ch. 5.5), so that the pull-off forces 3 pi gamma R_eff (JKR) and
//! 4 pi gamma R_eff (DMT) are the textbook (3/2) pi w R and 2 pi w R.
//!
//! JKR keeps a contact beyond touching: a pair that was in contact at the previous force call
//! stays in contact until its centres are more than R_i + R_j plus the pull-off distance apart ([`jkr_pulloff_distance`]); the flag lives in the contact history
//! (one value, [`NormalModel::beyond_contact`]), so that only a JKR model stores it.

use super::geometry::Separation;
use super::registry::SubModelInfo;
use super::spec::ContactSpec;
use crate::error::{coeff_err, Result};
use std::f64::consts::PI;

/// 4/3 with the same rounding as LAMMPS's `FOURTHIRDS`.
pub const FOUR_THIRDS: f64 = 1.333_333_333_333_333_333_33;

/// 27 pi^2, 3 sqrt(3), 6 sqrt(6), 1/sqrt(6) and cbrt(3 pi^2/16) as LAMMPS writes them
/// (`PI27SQ`, `THREEROOT3`, `SIXROOT6`, `INVROOT6`, `JKRPREFIX`).
const PI27SQ: f64 = 266.479_318_829_412_648_028_66;
const THREEROOT3: f64 = 5.196_152_422_706_632_023_62;
const SIXROOT6: f64 = 14.696_938_456_699_067_288_01;
const INVROOT6: f64 = 0.408_248_290_463_863_072_74;
const JKRPREFIX: f64 = 1.227_722_850_784_288_8;

/// The cube root of the C library, as LAMMPS calls it. Rust's `f64::cbrt` resolves in this
/// library to compiler-builtins' port of musl's cbrt, which differs from glibc's in the last bit
/// for some arguments (seen as last-bit differences of JKR forces against pair granular); glibc
/// (2.27 and later) exports the same function also as `cbrtf64`, a name compiler-builtins does not
/// define, so that name reaches glibc's.
#[inline(always)]
fn c_cbrt(x: f64) -> f64 {
    #[link(name = "m")]
    extern "C" {
        fn cbrtf64(x: f64) -> f64;
    }
    // SAFETY: a pure function of one double, without side effects.
    unsafe { cbrtf64(x) }
}

/// `MAX(0, x)` as the C macro `((0) > (x) ? (0) : (x))` (NaN passes through, unlike f64::max).
#[inline(always)]
fn max_zero(x: f64) -> f64 {
    if 0.0 > x {
        0.0
    } else {
        x
    }
}

/// JKR contact radius a [length] of a contact of effective radius `reff`, `dr` = delta R_eff
/// [length^2] (negative when stretched beyond touching), cohesion `gamma` [energy/length^2] and
/// effective modulus `emix` = E* [pressure]: the root of delta = a^2/R - sqrt(4 pi gamma a/E*)
/// (Johnson, Kendall and Roberts 1971; module docs) on the stable branch, in closed form, with
/// LAMMPS's operation order and its clamps of the square roots' arguments at 0.
#[inline(always)]
pub fn jkr_contact_radius(reff: f64, dr: f64, gamma: f64, emix: f64) -> f64 {
    let r2 = reff * reff;
    let dr2 = dr * dr;
    let t0 = gamma * gamma * r2 * r2 * emix;
    let t1 = PI27SQ * t0;
    let t2 = 8.0 * dr * dr2 * emix * emix * emix;
    let t3 = 4.0 * dr2 * emix;
    let sqrt1 = max_zero(t0 * (t1 + 2.0 * t2));
    let t4 = c_cbrt(t1 + t2 + THREEROOT3 * PI * sqrt1.sqrt());
    let t5 = t3 / t4 + t4 / emix;
    let sqrt2 = max_zero(2.0 * dr + t5);
    let t6 = sqrt2.sqrt();
    let sqrt3 = max_zero(4.0 * dr - t5 + SIXROOT6 * gamma * PI * r2 / (emix * t6));
    INVROOT6 * (t6 + sqrt3.sqrt())
}

/// JKR elastic normal force [force] at contact radius `a`: F = k a^3/R_eff - 2 pi a^2
/// sqrt(4 gamma E*/(pi a)), k = (4/3) E* (JKR theory with w = 2 gamma); negative
/// (tensile) at small a.
#[inline(always)]
pub fn jkr_normal_force(k: f64, a: f64, reff: f64, gamma: f64, emix: f64) -> f64 {
    let a2 = a * a;
    k * a * a2 / reff - 2.0 * PI * a2 * (4.0 * gamma * emix / (PI * a)).sqrt()
}

/// DMT elastic normal force [force]: the Hertz force k a delta less the constant adhesion
/// 4 pi gamma R_eff (Derjaguin, Muller and Toporov 1975).
#[inline(always)]
pub fn dmt_normal_force(k: f64, a: f64, delta: f64, gamma: f64, reff: f64) -> f64 {
    k * a * delta - dmt_pulloff_force(gamma, reff)
}

/// JKR pull-off force 3 pi gamma R_eff [force], the largest tensile force under load control.
#[inline(always)]
pub fn jkr_pulloff_force(gamma: f64, reff: f64) -> f64 {
    3.0 * PI * gamma * reff
}

/// DMT pull-off force 4 pi gamma R_eff [force].
#[inline(always)]
pub fn dmt_pulloff_force(gamma: f64, reff: f64) -> f64 {
    4.0 * PI * gamma * reff
}

/// The separation beyond touching [length] at which a JKR contact breaks, cbrt(3 pi^2/16)
/// cbrt(R_eff gamma^2/E*^2) (LAMMPS `pulloff_distance`; positive: the centres are then
/// R_i + R_j plus it apart); 0 for a non-positive `reff`.
#[inline(always)]
pub fn jkr_pulloff_distance(reff: f64, gamma: f64, emix: f64) -> f64 {
    if reff <= 0.0 {
        return 0.0;
    }
    JKRPREFIX * c_cbrt(reff * gamma * gamma / (emix * emix))
}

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
    /// `dmt E eta_n0 nu gamma`: F = (4/3) E* a delta - 4 pi gamma R_eff; `emod` and `k` as
    /// hertz/material's.
    Dmt { emod: f64, damp: f64, poiss: f64, cohesion: f64, k: f64 },
    /// `jkr E eta_n0 nu gamma`: the JKR force at the JKR contact radius, in contact beyond
    /// touching; `emix` = E* (of two equal materials for an explicit pair, mixed for a mixed
    /// one), `k` = (4/3) E*.
    Jkr { emod: f64, damp: f64, poiss: f64, cohesion: f64, emix: f64, k: f64 },
}

impl NormalModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            NormalModel::Hooke { .. } => "hooke",
            NormalModel::Hertz { .. } => "hertz",
            NormalModel::HertzMaterial { .. } => "hertz/material",
            NormalModel::Dmt { .. } => "dmt",
            NormalModel::Jkr { .. } => "jkr",
        }
    }

    /// The second coefficient (eta_n0 for velocity/mass_velocity/viscoelastic damping, the
    /// restitution coefficient for tsuji/coeff_restitution).
    pub fn damp(&self) -> f64 {
        match *self {
            NormalModel::Hooke { damp, .. }
            | NormalModel::Hertz { damp, .. }
            | NormalModel::HertzMaterial { damp, .. }
            | NormalModel::Dmt { damp, .. }
            | NormalModel::Jkr { damp, .. } => damp,
        }
    }

    /// (E, nu) for models with material properties (needed by `mindlin NULL`).
    pub fn material(&self) -> Option<(f64, f64)> {
        match *self {
            NormalModel::HertzMaterial { emod, poiss, .. } | NormalModel::Dmt { emod, poiss, .. } | NormalModel::Jkr { emod, poiss, .. } => Some((emod, poiss)),
            _ => None,
        }
    }

    /// Whether the model keeps a contact beyond touching (JKR): its contacts store a flag in
    /// their history ([`super::ContactModel::in_contact`]).
    #[inline(always)]
    pub fn beyond_contact(&self) -> bool {
        matches!(self, NormalModel::Jkr { .. })
    }

    /// Whether a pair with separation `sep` is in contact: overlapping (`rsq < radsum^2`), or
    /// for JKR, when it was in contact at the previous call (`touched`), closer than radsum
    /// plus the pull-off distance (LAMMPS `GranSubModNormal*::touch`).
    #[inline(always)]
    pub fn touches(&self, sep: &Separation, touched: bool) -> bool {
        match *self {
            NormalModel::Jkr { cohesion, emix, .. } if touched => {
                let reff = sep.radi * sep.radj / sep.radsum;
                let dist = sep.radsum + jkr_pulloff_distance(reff, cohesion, emix);
                sep.rsq < dist * dist
            }
            _ => sep.touching(),
        }
    }

    /// The separation beyond touching at which a contact of particles of radii `radi`, `radj`
    /// breaks [length]: JKR's pull-off distance, 0 for the others (LAMMPS `pulloff_distance`, which
    /// widens the neighbour cutoff).
    pub fn pulloff_distance(&self, radi: f64, radj: f64) -> f64 {
        match *self {
            NormalModel::Jkr { cohesion, emix, .. } => jkr_pulloff_distance(radi * radj / (radi + radj), cohesion, emix),
            _ => 0.0,
        }
    }

    /// Contact radius [length] from `dr` = delta R_eff: sqrt(dr), or JKR's
    /// ([`jkr_contact_radius`]). Only called when some sub-model reads it.
    #[inline(always)]
    pub fn contact_radius(&self, reff: f64, dr: f64) -> f64 {
        match *self {
            NormalModel::Jkr { cohesion, emix, .. } => jkr_contact_radius(reff, dr, cohesion, emix),
            _ => dr.sqrt(),
        }
    }

    /// Elastic normal force [force] for overlap `delta`, contact radius `a` and effective radius
    /// `reff`.
    #[inline(always)]
    pub fn force(&self, delta: f64, a: f64, reff: f64) -> f64 {
        match *self {
            NormalModel::Hooke { k, .. } => hooke_normal_force(k, delta),
            NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } => hertz_normal_force(k, a, delta),
            NormalModel::Dmt { k, cohesion, .. } => dmt_normal_force(k, a, delta, cohesion, reff),
            NormalModel::Jkr { k, cohesion, emix, .. } => jkr_normal_force(k, a, reff, cohesion, emix),
        }
    }

    /// The normal force that bounds friction, F_n,crit [force], from the elastic force `fne`
    /// and the total normal force `fntot` of a contact of effective radius `reff`: |F_n,tot|, or
    /// for the cohesive models |F_ne + 2 F_pulloff| (LAMMPS `set_fncrit`), which is the
    /// compressive load measured from the pull-off point, without the damping.
    #[inline(always)]
    pub fn critical_force(&self, fne: f64, fntot: f64, reff: f64) -> f64 {
        match *self {
            NormalModel::Dmt { cohesion, .. } => (fne + 2.0 * dmt_pulloff_force(cohesion, reff)).abs(),
            NormalModel::Jkr { cohesion, .. } => (fne + 2.0 * jkr_pulloff_force(cohesion, reff)).abs(),
            _ => fntot.abs(),
        }
    }

    /// The normal stiffness coefficient (k_n, or (4/3) E*).
    pub fn stiffness(&self) -> f64 {
        match *self {
            NormalModel::Hooke { k, .. }
            | NormalModel::Hertz { k, .. }
            | NormalModel::HertzMaterial { k, .. }
            | NormalModel::Dmt { k, .. }
            | NormalModel::Jkr { k, .. } => k,
        }
    }

    /// Force scale F_s [force] of a contact of effective radius `r_eff`: the elastic force at
    /// an overlap equal to R_eff, so that F_ne / F_s is a function of delta / R_eff alone:
    /// k R^2 for Hertz (F_ne / F_s = (delta/R)^1.5), k R for Hooke (F_ne / F_s = delta/R).
    pub fn force_scale(&self, r_eff: f64) -> f64 {
        match *self {
            NormalModel::Hooke { k, .. } => k * r_eff,
            NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } | NormalModel::Dmt { k, .. } | NormalModel::Jkr { k, .. } => k * r_eff * r_eff,
        }
    }

    /// The exponent p of the elastic force over the force scale, F_ne / F_s = (delta/R_eff)^p:
    /// 1 for Hooke, 3/2 for Hertz and hertz/material; None for DMT and JKR, whose adhesion
    /// gives a force at zero overlap.
    pub fn elastic_load_exponent(&self) -> Option<f64> {
        match *self {
            NormalModel::Hooke { .. } => Some(1.0),
            NormalModel::Hertz { .. } | NormalModel::HertzMaterial { .. } => Some(1.5),
            NormalModel::Dmt { .. } | NormalModel::Jkr { .. } => None,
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

/// Checks dmt's and jkr's E [pressure] > 0, nu in (-1, 0.5] for an explicit pair (as
/// hertz/material), the cohesion gamma [energy/length^2] >= 0, and that `limit_damping` is not
/// asked for (LAMMPS refuses it with a cohesive normal model).
pub(super) fn validate_cohesive(row: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    validate_material(row, spec)?;
    let w = spec.normal.coeffs[3].value();
    if !(w >= 0.0) {
        return coeff_err(format!("{} normal model: {} = {w} must be >= 0", row.keyword, row.coeffs[3]));
    }
    if spec.limit_damping {
        return coeff_err(format!("limit_damping cannot be used with a cohesive normal model ({})", row.keyword));
    }
    Ok(())
}

/// E* of a material normal model's spec: of two equal materials for an explicit pair, the
/// stored (already mixed) modulus for a mixed one (`mixed_coefficients` of LAMMPS).
fn spec_effective_modulus(spec: &ContactSpec) -> f64 {
    let v = |k: usize| spec.normal.coeffs[k].value();
    if spec.mixed {
        v(0)
    } else {
        effective_youngs_modulus(v(0), v(0), v(2), v(2))
    }
}

/// `dmt E eta_n0 nu gamma`.
pub(super) fn resolve_dmt(spec: &ContactSpec) -> NormalModel {
    let v = |k: usize| spec.normal.coeffs[k].value();
    NormalModel::Dmt { emod: v(0), damp: v(1), poiss: v(2), cohesion: v(3), k: FOUR_THIRDS * spec_effective_modulus(spec) }
}

/// `jkr E eta_n0 nu gamma`.
pub(super) fn resolve_jkr(spec: &ContactSpec) -> NormalModel {
    let v = |k: usize| spec.normal.coeffs[k].value();
    let emix = spec_effective_modulus(spec);
    NormalModel::Jkr { emod: v(0), damp: v(1), poiss: v(2), cohesion: v(3), emix, k: FOUR_THIRDS * emix }
}
