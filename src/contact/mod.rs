//! Analytic granular contact models, faithful to LAMMPS `pair granular` (22 Jul 2025).
//!
//! A contact model is a set of slots (normal, damping, tangential, rolling, twisting, heat), each
//! filled by a named sub-model with LAMMPS's keywords. [`evaluate`] computes one contact.
//! A model may instead be one of the classic laws of LAMMPS's `gran/*` pair styles
//! ([`classic`]), which [`evaluate_pair`] computes in their own arithmetic.

pub mod classic;
pub mod damping;
pub mod geometry;
pub mod heat;
pub mod lanes;
pub mod mixing;
pub mod model;
pub mod normal;
pub mod parse;
pub mod registry;
pub mod rolling;
pub mod spec;
pub mod tangential;
pub mod twisting;
pub mod vec3;

pub use geometry::{contact_geometry, contact_geometry_step, separation, ContactGeometry, GeometryNeeds, PairState, Separation};
pub use model::ContactModel;

use spec::Slot;
use tangential::TangentialInput;
use vec3::*;

/// Forces and torques of one contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForces {
    /// Total force on i [force]; the force on j is its negative.
    pub force: Vec3,
    /// Torque on i and on j [force length]; both carry the same sign convention as LAMMPS.
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    /// Total normal force F_n,tot (elastic + damping, clamped if limit_damping) [force].
    pub fn_total: f64,
    /// Tangential force on i [force].
    pub ft: Vec3,
    /// Rolling pseudo-force F_r [force] and twisting torque M_t about n [force length] of the
    /// rolling and twisting models (0 without them); their torques are in `torque_i`, `torque_j`.
    pub fr: Vec3,
    pub twist: f64,
}

/// Computes the force and torques of a contact (touching, or for JKR in contact beyond
/// touching), updating its `history` in place.
///
/// `history` holds the model's [`ContactModel::history_len`] values; `history_update` is false during
/// the setup force call of a run; `dt` is the timestep.
#[inline(always)]
pub fn evaluate(model: &ContactModel, g: &ContactGeometry, history: &mut [f64], history_update: bool, dt: f64) -> ContactForces {
    let n = normal_part(model, g);
    tangential_part(model, g, &n, history, history_update, dt)
}

/// The force and torques of a touching pair with state `s`, separation `sep` and geometry `g`
/// (of `s` and `sep`): the classic law's ([`classic::ClassicLaw::contact`]) for a classic
/// model, else [`evaluate`]'s.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_pair(model: &ContactModel, s: &PairState, sep: &Separation, g: &ContactGeometry, history: &mut [f64], history_update: bool, dt: f64) -> ContactForces {
    match &model.classic {
        Some(law) => law.contact(s, sep, 1.0, history, history_update, dt),
        None => evaluate(model, g, history, history_update, dt),
    }
}

/// The normal part of a contact, what [`normal_part`] gives [`tangential_part`].
#[derive(Clone, Copy, Debug, Default)]
pub struct NormalPart {
    /// The damping coefficient eta_n [mass/time].
    pub damp_prefactor: f64,
    /// The total normal force F_n,tot (elastic + damping, clamped with limit_damping) [force].
    pub fn_total: f64,
    /// The normal force that bounds friction, F_n,crit [force] (|F_n,tot|, or for a cohesive
    /// model |F_ne + 2 F_pulloff|).
    pub fn_crit: f64,
}

/// The first part of [`evaluate`]: the damping coefficient eta_n, the total normal force
/// F_n,tot (elastic + damping, clamped with limit_damping) and the friction bound F_n,crit.
#[inline(always)]
pub fn normal_part(model: &ContactModel, g: &ContactGeometry) -> NormalPart {
    let fne = model.normal.force(g.delta, g.contact_radius, g.reff);
    let damp_prefactor = model.damping.prefactor(g.meff, g.contact_radius, fne, g.delta);
    let fdamp = -damp_prefactor * g.vnnr;
    let mut fn_total = fne + fdamp;
    if model.limit_damping && fn_total < 0.0 {
        fn_total = 0.0;
    }
    NormalPart { damp_prefactor, fn_total, fn_crit: model.normal.critical_force(fne, fn_total, g.reff) }
}

/// The rest of [`evaluate`] from [`normal_part`]'s results: the tangential force, the rolling
/// and twisting resistance (each advancing its slot's history; all three bounded by F_n,crit,
/// which for a cohesive model is |F_ne + 2 F_pulloff|, as LAMMPS gives them) and the contact's
/// force and torques.
#[inline(always)]
pub fn tangential_part(model: &ContactModel, g: &ContactGeometry, n: &NormalPart, history: &mut [f64], history_update: bool, dt: f64) -> ContactForces {
    let fncrit = n.fn_crit;
    let input = TangentialInput { geom: g, damp_prefactor: n.damp_prefactor, fncrit, dt, history_update, synchronized: model.synchronized_verlet };
    let ft = model.tangential.force(&input, model.slot_history(Slot::Tangential, history));
    let lever = g.lever();
    let forces = ContactForces::from_normal_tangential(n.fn_total, ft, &lever);
    if !has_resistance(model) {
        return forces;
    }
    let fr = model.rolling.force(g, fncrit, model.slot_history(Slot::Rolling, history), history_update, model.synchronized_verlet, dt);
    let twist = model.twisting.torque(g, n.damp_prefactor, fncrit, model.slot_history(Slot::Twisting, history), history_update, dt);
    forces.with_resistance(fr, twist, &lever)
}

/// Whether the model has a rolling or twisting sub-model (their velocities need the relative
/// rotation; a model without either skips them).
#[inline(always)]
fn has_resistance(model: &ContactModel) -> bool {
    model.geometry.relative_rotation
}

/// What turns a contact's force into its torques: the unit normal n (j to i), the radii, the
/// overlap and R_eff of the contact's [`ContactGeometry`] (11 fewer values to keep per contact
/// than the whole geometry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Lever {
    pub nx: Vec3,
    /// Radii of i and j, overlap delta and effective radius R_eff [length].
    pub radi: f64,
    pub radj: f64,
    pub delta: f64,
    pub reff: f64,
}

impl ContactGeometry {
    /// The lever of this contact's forces.
    #[inline(always)]
    pub fn lever(&self) -> Lever {
        Lever { nx: self.nx, radi: self.radi, radj: self.radj, delta: self.delta, reff: self.reff }
    }
}

impl ContactForces {
    /// The force on i, F = F_n,tot n + F_t, and the torques its tangential part exerts on i and
    /// j about their centres, with the levers of [`torque_lever`].
    #[inline(always)]
    pub fn from_normal_tangential(fn_total: f64, ft: Vec3, g: &Lever) -> ContactForces {
        let (torque_i, torque_j) = contact_torques(&g.nx, &ft, g.radi, g.radj, g.delta);
        ContactForces { force: add3(&scale3(fn_total, &g.nx), &ft), torque_i, torque_j, fn_total, ft, fr: [0.0; 3], twist: 0.0 }
    }

    /// These forces with the torques of a rolling pseudo-force `fr` (R_eff n x F_r on i, its
    /// negative on j) and then of a twisting torque `twist` (M_t n on i, its negative on j)
    /// added, each when given, in pair granular's order.
    #[inline(always)]
    pub fn with_resistance(mut self, fr: Option<Vec3>, twist: Option<f64>, g: &Lever) -> ContactForces {
        if let Some(fr) = fr {
            let t = rolling::rolling_torque(g.reff, &g.nx, &fr);
            self.torque_i = add3(&self.torque_i, &t);
            self.torque_j = sub3(&self.torque_j, &t);
            self.fr = fr;
        }
        if let Some(m) = twist {
            let t = scale3(m, &g.nx);
            self.torque_i = add3(&self.torque_i, &t);
            self.torque_j = sub3(&self.torque_j, &t);
            self.twist = m;
        }
        self
    }

    /// w times these forces plus (1 - w) times `other` (force, torques, F_n,tot and F_t), with
    /// the rolling pseudo-force and twisting torque of `other` (the learned and analytic forces
    /// of a contact carry the same ones): the force of a contact part-way through a blend band.
    #[inline(always)]
    pub fn blended_with(&self, other: &ContactForces, w: f64) -> ContactForces {
        let lerp3 = |a: &Vec3, b: &Vec3| add3(&scale3(w, a), &scale3(1.0 - w, b));
        ContactForces {
            force: lerp3(&self.force, &other.force),
            torque_i: lerp3(&self.torque_i, &other.torque_i),
            torque_j: lerp3(&self.torque_j, &other.torque_j),
            fn_total: w * self.fn_total + (1.0 - w) * other.fn_total,
            ft: lerp3(&self.ft, &other.ft),
            fr: other.fr,
            twist: other.twist,
        }
    }

}

/// Torques [force length] on i and j of the tangential force `ft` on i at a contact of unit
/// normal `n` (j to i), radii `radi`, `radj` and overlap `delta`: -(lever) n x F_t on both (the
/// force on j is -F_t, its lever points the other way), as pair granular computes them.
#[inline(always)]
pub fn contact_torques(n: &Vec3, ft: &Vec3, radi: f64, radj: f64, delta: f64) -> (Vec3, Vec3) {
    let t = scale3(-1.0, &cross3(n, ft));
    (scale3(torque_lever(radi, delta), &t), scale3(torque_lever(radj, delta), &t))
}

/// The lever of a contact force about a particle's centre [length]: the distance R - delta/2 from
/// the centre to the contact point (pair granular's torques; LIGGGHTS's slip velocity). Generic so
/// that the trainer's tensors (`crate::train::rollout`) use the same formula.
#[inline(always)]
pub fn torque_lever<T: std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T>>(radius: T, delta: T) -> T {
    radius - delta * 0.5
}
