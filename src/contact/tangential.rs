//! Tangential (friction) sub-models: LAMMPS keywords `linear_nohistory`, `linear_history`,
//! `mindlin`, `mindlin_rescale`, `mindlin/force`, `mindlin_rescale/force`
//! (gran_sub_mod_tangential.cpp, 22 Jul 2025), and `mindlin/liggghts`, the
//! tangential law of LIGGGHTS 3.8's `gran model hertz tangential history`, which pair granular
//! does not have.
//!
//! The LAMMPS history models keep the tangential spring displacement xi (3 values, in the frame
//! of the contact owner i), rotate it into the current tangent plane (Luding 2008, eq. 17),
//! integrate it with the relative tangential velocity (Thornton et al. 2013, eq. 18), and
//! cap the force at the Coulomb limit mu |F_n|, resetting xi to the capped elastic part.
//!
//! The Mindlin variants (Mindlin & Deresiewicz 1953; Thornton et al. 2013): `/force` keeps the
//! elastic tangential force itself as history, advanced by -k_t a dt v_t (Thornton et al., eq.
//! 18), instead of the displacement; `_rescale` keeps a fourth value, the contact radius a of
//! the previous step, and on unloading (a smaller than it) scales the history by a/a_prev before
//! anything else (Thornton et al., section 2.2), also in a call without a history update.
//!
//! `mindlin/liggghts` has the same stiffness k_t a and damping x_gamma_t eta_n, and differs in
//! three steps (LIGGGHTS `tangential_model_history.h` and its contact kinematics): the relative
//! velocity at the contact takes the spins with levers R - delta/2, not the full radii (the
//! model asks the geometry for it); xi is integrated first and then projected
//! onto the tangent plane (its normal part dropped, no rescaling to the old length); and the
//! Coulomb test is on the spring force alone, |k xi| > mu |F_n|: a sliding contact has the
//! capped spring force and no damping, a sticking one the spring plus the full damping (so |F_t|
//! may exceed mu |F_n| by the damping force while it sticks).

use super::geometry::ContactGeometry;
use super::normal::{effective_shear_modulus, NormalModel};
use super::registry::{self, SubModelInfo};
use super::spec::{Coeff, ContactSpec, Slot};
use super::vec3::*;
use crate::error::{coeff_err, Result};

/// Tolerance of the frame-rotation test, as LAMMPS's `EPSILON`.
const FRAME_EPS: f64 = 1e-10;

/// A resolved tangential sub-model of one type pair.
#[derive(Clone, Debug, PartialEq)]
pub enum TangentialModel {
    /// `linear_nohistory x_gamma_t mu`: viscous friction F_t = -min(mu F_n, eta_t v_rel) v_t/|v_t|.
    LinearNoHistory { xt: f64, mu: f64 },
    /// `linear_history k_t x_gamma_t mu`: spring k_t xi plus dashpot, Coulomb capped.
    LinearHistory { k: f64, xt: f64, mu: f64 },
    /// `mindlin k_t x_gamma_t mu`: as linear_history with stiffness k_t a (Mindlin 1949);
    /// `k_t` = 8 G* when given as NULL.
    Mindlin { k: f64, xt: f64, mu: f64 },
    /// `mindlin_rescale k_t x_gamma_t mu`: mindlin whose history (4 values: xi and the previous
    /// contact radius) shrinks with the contact radius on unloading.
    MindlinRescale { k: f64, xt: f64, mu: f64 },
    /// `mindlin/force k_t x_gamma_t mu`: mindlin with the elastic force as history.
    MindlinForce { k: f64, xt: f64, mu: f64 },
    /// `mindlin_rescale/force k_t x_gamma_t mu`: both (4 values: the force and the previous
    /// contact radius).
    MindlinRescaleForce { k: f64, xt: f64, mu: f64 },
    /// `mindlin/liggghts k_t x_gamma_t mu`: the Mindlin stiffness and damping with LIGGGHTS's
    /// projection and Coulomb cap (module docs); `k_t` = 8 G* when NULL.
    MindlinLiggghts { k: f64, xt: f64, mu: f64 },
}

/// Inputs that the tangential model reads besides the geometry.
#[derive(Clone, Copy, Debug)]
pub struct TangentialInput<'g> {
    pub geom: &'g ContactGeometry,
    /// Normal damping coefficient eta_n of this contact.
    pub damp_prefactor: f64,
    /// |F_n,tot| after the optional damping limit.
    pub fncrit: f64,
    /// Timestep [time].
    pub dt: f64,
    /// False during the setup force call of a run (history is not integrated then).
    pub history_update: bool,
    /// `synchronized_verlet`: after its increment the history is projected a second time, onto
    /// the full-step normal, and where that rotates it the damping takes the relative velocity
    /// rotated likewise.
    pub synchronized: bool,
}

/// The tangential models that support `synchronized_verlet` (LAMMPS's `allow_synchronization`).
pub const SYNCHRONIZED: &[&str] = &["linear_history", "mindlin", "mindlin_rescale", "mindlin/force", "mindlin_rescale/force"];

impl TangentialModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            TangentialModel::LinearNoHistory { .. } => "linear_nohistory",
            TangentialModel::LinearHistory { .. } => "linear_history",
            TangentialModel::Mindlin { .. } => "mindlin",
            TangentialModel::MindlinRescale { .. } => "mindlin_rescale",
            TangentialModel::MindlinForce { .. } => "mindlin/force",
            TangentialModel::MindlinRescaleForce { .. } => "mindlin_rescale/force",
            TangentialModel::MindlinLiggghts { .. } => "mindlin/liggghts",
        }
    }

    /// The stiffness coefficient k_t (0 for linear_nohistory), as LAMMPS's `get_k` (read by the
    /// marshall twisting model).
    pub fn stiffness(&self) -> f64 {
        match *self {
            TangentialModel::LinearNoHistory { .. } => 0.0,
            TangentialModel::LinearHistory { k, .. }
            | TangentialModel::Mindlin { k, .. }
            | TangentialModel::MindlinRescale { k, .. }
            | TangentialModel::MindlinForce { k, .. }
            | TangentialModel::MindlinRescaleForce { k, .. }
            | TangentialModel::MindlinLiggghts { k, .. } => k,
        }
    }

    /// The damping ratio x_gamma_t (eta_t = x_gamma_t eta_n).
    pub fn damping_ratio(&self) -> f64 {
        match *self {
            TangentialModel::LinearNoHistory { xt, .. }
            | TangentialModel::LinearHistory { xt, .. }
            | TangentialModel::Mindlin { xt, .. }
            | TangentialModel::MindlinRescale { xt, .. }
            | TangentialModel::MindlinForce { xt, .. }
            | TangentialModel::MindlinRescaleForce { xt, .. }
            | TangentialModel::MindlinLiggghts { xt, .. } => xt,
        }
    }

    /// Friction coefficient mu.
    pub fn mu(&self) -> f64 {
        match *self {
            TangentialModel::LinearNoHistory { mu, .. }
            | TangentialModel::LinearHistory { mu, .. }
            | TangentialModel::Mindlin { mu, .. }
            | TangentialModel::MindlinRescale { mu, .. }
            | TangentialModel::MindlinForce { mu, .. }
            | TangentialModel::MindlinRescaleForce { mu, .. }
            | TangentialModel::MindlinLiggghts { mu, .. } => mu,
        }
    }

    /// Tangential force on i [force]; updates `history` (the row's `history_len` values) in place.
    #[inline(always)]
    pub fn force(&self, input: &TangentialInput, history: &mut [f64]) -> Vec3 {
        match *self {
            TangentialModel::LinearNoHistory { xt, mu } => {
                let g = input.geom;
                let damp = xt * input.damp_prefactor;
                let fscrit = mu * input.fncrit;
                let vrel = g.vrel();
                let fsmag = damp * vrel;
                let ft = if vrel != 0.0 { fscrit.min_lammps(fsmag) / vrel } else { 0.0 };
                scale3(-ft, &g.vtr)
            }
            TangentialModel::LinearHistory { k, xt, mu } => spring_dashpot_force::<false, false>(k, xt, mu, input, history),
            TangentialModel::Mindlin { k, xt, mu } => {
                spring_dashpot_force::<false, false>(k * input.geom.contact_radius, xt, mu, input, history)
            }
            TangentialModel::MindlinRescale { k, xt, mu } => {
                spring_dashpot_force::<false, true>(k * input.geom.contact_radius, xt, mu, input, history)
            }
            TangentialModel::MindlinForce { k, xt, mu } => {
                spring_dashpot_force::<true, false>(k * input.geom.contact_radius, xt, mu, input, history)
            }
            TangentialModel::MindlinRescaleForce { k, xt, mu } => {
                spring_dashpot_force::<true, true>(k * input.geom.contact_radius, xt, mu, input, history)
            }
            TangentialModel::MindlinLiggghts { k, xt, mu } => {
                liggghts_spring_dashpot_force(k * input.geom.contact_radius, xt, mu, input, history)
            }
        }
    }
}

/// Checks every given coefficient (k_t [force/length, or pressure for mindlin], x_gamma_t, mu)
/// >= 0, then that a `NULL` k_t has a normal model with material properties to come from.
pub(super) fn validate(row: &SubModelInfo, spec: &ContactSpec) -> Result<()> {
    let t = &spec.tangential;
    for (coeff, what) in t.coeffs.iter().zip(row.coeffs) {
        if let Coeff::Value(v) = coeff {
            if !(*v >= 0.0) {
                return coeff_err(format!("{} tangential model: {what} = {v} must be >= 0", t.name));
            }
        }
    }
    if let Some(k) = row.null_allowed {
        let material = registry::lookup(Slot::Normal, &spec.normal.name).is_some_and(registry::has_material);
        if t.coeffs[k] == Coeff::Null && !material {
            return coeff_err(format!(
                "{} tangential model with {} = NULL needs a normal model with material properties ({}), not {}",
                t.name,
                row.coeffs[k],
                registry::material_normal_models(),
                spec.normal.name
            ));
        }
    }
    Ok(())
}

/// `linear_nohistory x_gamma_t mu`.
pub(super) fn resolve_linear_nohistory(_: &SubModelInfo, c: &[Coeff], _: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::LinearNoHistory { xt: c[0].value(), mu: c[1].value() })
}

/// `linear_history k_t x_gamma_t mu`.
pub(super) fn resolve_linear_history(_: &SubModelInfo, c: &[Coeff], _: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::LinearHistory { k: c[0].value(), xt: c[1].value(), mu: c[2].value() })
}

/// `mindlin k_t x_gamma_t mu`.
pub(super) fn resolve_mindlin(row: &SubModelInfo, c: &[Coeff], normal: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::Mindlin { k: mindlin_stiffness(row, c[0], normal)?, xt: c[1].value(), mu: c[2].value() })
}

/// `mindlin_rescale k_t x_gamma_t mu`.
pub(super) fn resolve_mindlin_rescale(row: &SubModelInfo, c: &[Coeff], normal: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::MindlinRescale { k: mindlin_stiffness(row, c[0], normal)?, xt: c[1].value(), mu: c[2].value() })
}

/// `mindlin/force k_t x_gamma_t mu`.
pub(super) fn resolve_mindlin_force(row: &SubModelInfo, c: &[Coeff], normal: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::MindlinForce { k: mindlin_stiffness(row, c[0], normal)?, xt: c[1].value(), mu: c[2].value() })
}

/// `mindlin_rescale/force k_t x_gamma_t mu`.
pub(super) fn resolve_mindlin_rescale_force(row: &SubModelInfo, c: &[Coeff], normal: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::MindlinRescaleForce { k: mindlin_stiffness(row, c[0], normal)?, xt: c[1].value(), mu: c[2].value() })
}

/// `mindlin/liggghts k_t x_gamma_t mu`.
pub(super) fn resolve_mindlin_liggghts(row: &SubModelInfo, c: &[Coeff], normal: &NormalModel) -> Result<TangentialModel> {
    Ok(TangentialModel::MindlinLiggghts { k: mindlin_stiffness(row, c[0], normal)?, xt: c[1].value(), mu: c[2].value() })
}

/// Mindlin's k_t [pressure]: as given, or 8 G* of two equal materials from the normal model's
/// E and nu when `NULL`.
fn mindlin_stiffness(row: &SubModelInfo, k: Coeff, normal: &NormalModel) -> Result<f64> {
    match k {
        Coeff::Value(k) => Ok(k),
        Coeff::Null => {
            let Some((emod, poiss)) = normal.material() else {
                return coeff_err(format!(
                    "{} tangential model with {} = NULL needs {}",
                    row.keyword,
                    row.coeffs[0],
                    registry::material_normal_models()
                ));
            };
            Ok(8.0 * effective_shear_modulus(emod, emod, poiss, poiss))
        }
    }
}

/// The shared history model of linear_history (stiffness `k` = k_t) and the Mindlin models
/// (`k` = k_t a): with `FORCE` the history is the elastic force (advanced by -k dt v_t) instead of
/// the displacement xi; with `RESCALE` its fourth value is the previous contact radius, by whose
/// ratio to the current one the history shrinks on unloading (module docs).
#[inline(always)]
fn spring_dashpot_force<const FORCE: bool, const RESCALE: bool>(k: f64, xt: f64, mu: f64, input: &TangentialInput, history: &mut [f64]) -> Vec3 {
    let g = input.geom;
    let damp = xt * input.damp_prefactor;
    let fscrit = input.fncrit * mu;
    let mut xi: Vec3 = [history[0], history[1], history[2]];

    // synchronized: the second projection rotated the history (its damping follows)
    let mut rotated_onto_full = false;
    if RESCALE && g.contact_radius < history[3] {
        xi = scale3(g.contact_radius / history[3], &xi);
    }
    if input.history_update {
        let rsht = dot3(&xi, &g.nx);
        // the force history is compared with F_scrit directly, the displacement through k
        let projection = if FORCE { rsht.abs() } else { rsht.abs() * k };
        if projection > FRAME_EPS * fscrit {
            xi = rotate_rescale(&xi, &g.nx);
        }
        xi = add3(&xi, &if FORCE { scale3(-k * input.dt, &g.vtr) } else { scale3(input.dt, &g.vtr) });
        if RESCALE {
            history[3] = g.contact_radius;
        }
        if input.synchronized {
            let rsht = dot3(&xi, &g.nx_full);
            let projection = if FORCE { rsht.abs() } else { rsht.abs() * k };
            rotated_onto_full = projection > FRAME_EPS * fscrit;
            if rotated_onto_full {
                xi = rotate_rescale(&xi, &g.nx_full);
            }
        }
    }

    // the damping force; the slip reset below takes it of the unrotated velocity
    let fdamp = scale3(-damp, &g.vtr);
    let fdamp_applied = if rotated_onto_full { scale3(-damp, &rotate_rescale(&g.vtr, &g.nx_full)) } else { fdamp };
    let mut fs = add3(&if FORCE { xi } else { scale3(-k, &xi) }, &fdamp_applied);

    let magfs = len3(&fs);
    if magfs > fscrit {
        let shrmag = len3(&xi);
        if shrmag != 0.0 {
            // F_scrit (1/|F_t|), not F_scrit/|F_t|: the wheel's order (checked bit for bit).
            fs = scale3(fscrit * (1.0 / magfs), &fs);
            let elastic = sub3(&fs, &fdamp);
            xi = if FORCE { elastic } else { scale3(-1.0 / k, &elastic) };
        } else {
            fs = [0.0; 3];
        }
    }
    history[0] = xi[0];
    history[1] = xi[1];
    history[2] = xi[2];
    fs
}

/// The history model of `mindlin/liggghts` (stiffness `k` = k_t a): integrate, project onto the
/// tangent plane, cap the spring force alone; damping only while the spring is below the cap.
#[inline(always)]
fn liggghts_spring_dashpot_force(k: f64, xt: f64, mu: f64, input: &TangentialInput, history: &mut [f64]) -> Vec3 {
    let g = input.geom;
    let mut xi: Vec3 = [history[0], history[1], history[2]];
    if input.history_update {
        xi = add3(&xi, &scale3(input.dt, &g.vtr));
        xi = sub3(&xi, &scale3(dot3(&xi, &g.nx), &g.nx));
    }
    let shrmag = len3(&xi);
    let fscrit = mu * input.fncrit;
    let mut fs = scale3(-k, &xi);
    if k * shrmag > fscrit {
        if shrmag != 0.0 {
            fs = scale3(fscrit / (k * shrmag), &fs);
            xi = scale3(-1.0 / k, &fs);
        } else {
            fs = [0.0; 3];
        }
    } else {
        fs = sub3(&fs, &scale3(xt * input.damp_prefactor, &g.vtr));
    }
    history[0] = xi[0];
    history[1] = xi[1];
    history[2] = xi[2];
    fs
}

/// `MIN(a, b)` exactly as the C macro `((a) < (b) ? (a) : (b))` (differs from f64::min on NaN).
trait MinLammps {
    fn min_lammps(self, other: f64) -> f64;
}

impl MinLammps for f64 {
    #[inline(always)]
    fn min_lammps(self, other: f64) -> f64 {
        if self < other { self } else { other }
    }
}
