//! Analytic granular contact models, faithful to LAMMPS `pair granular` (22 Jul 2025).
//!
//! A contact model is a set of slots (normal, damping, tangential, rolling, twisting), each
//! filled by a named sub-model with LAMMPS's keywords. [`evaluate`] computes one contact.

pub mod damping;
pub mod geometry;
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

pub use geometry::{contact_geometry, separation, ContactGeometry, GeometryNeeds, PairState, Separation};
pub use model::ContactModel;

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
}

/// Computes the force and torques of a touching contact, updating its `history` in place.
///
/// `history` holds [`ContactModel::history_len`] values; `history_update` is false during
/// the setup force call of a run; `dt` is the timestep.
#[inline(always)]
pub fn evaluate(model: &ContactModel, g: &ContactGeometry, history: &mut [f64], history_update: bool, dt: f64) -> ContactForces {
    let fne = model.normal.force(g.delta, g.contact_radius);
    let damp_prefactor = model.damping.prefactor(g.meff, g.contact_radius, fne, g.delta);
    let fdamp = -damp_prefactor * g.vnnr;
    let mut fntot = fne + fdamp;
    if model.limit_damping && fntot < 0.0 {
        fntot = 0.0;
    }
    let input = TangentialInput { geom: g, damp_prefactor, fncrit: fntot.abs(), dt, history_update };
    let ft = model.tangential.force(&input, history);

    let force = add3(&scale3(fntot, &g.nx), &ft);
    let t = scale3(-1.0, &cross3(&g.nx, &ft));
    let half_delta = 0.5 * g.delta;
    ContactForces {
        force,
        torque_i: scale3(g.radi - half_delta, &t),
        torque_j: scale3(g.radj - half_delta, &t),
        fn_total: fntot,
        ft,
    }
}
