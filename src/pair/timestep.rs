//! The largest stable timestep of a scene's contacts, for the pair style's warning when the run's
//! timestep is above it.
//!
//! Per owned particle i of type t, with the normal sub-model of the type pair (t, t):
//! - `hertz/material` (E, nu): the Rayleigh time (the time a Rayleigh surface wave takes to cross the particle, the usual
//!   DEM critical step) T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)), with the density
//!   taken from the particle itself, rho = m / (4/3 pi r^3). A Hertzian contact's duration is a
//!   few T_R for ordinary impact speeds, so a timestep above T_R resolves it with only a few steps
//!   and the explicit integration starts to create energy (a head-on impact of 1 mm glass beads
//!   at 1 m/s does at 4 T_R).
//! - `hooke` (k_n): the stability limit of velocity Verlet for the undamped spring of two equal
//!   particles, dt = 2 / omega with omega = sqrt(k_n / m_eff), m_eff = m / 2, i.e. sqrt(2 m / k_n).
//! - `hertz` (k_n without material): no limit (the stiffness grows with the overlap and no
//!   Poisson's ratio is given), so no warning.
//!
//! The scene's limit is the minimum over particles; the pair style compares it with the
//! timestep (MPI ranks reduce it) and warns once.

use crate::contact::normal::NormalModel;
use crate::contact::ContactModel;
use std::f64::consts::PI;

/// Which formula set a limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LimitKind {
    /// The Rayleigh time of a `hertz/material` particle.
    Rayleigh,
    /// 2 / omega of a `hooke` spring.
    HookeVerlet,
}

/// The smallest stable timestep of a set of particles and the particle that sets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StableTimestep {
    /// Limit [time].
    pub dt: f64,
    pub kind: LimitKind,
    /// Type (1-based), radius [length] and mass [mass] of the particle that sets it.
    pub type_: i32,
    pub radius: f64,
    pub mass: f64,
}

impl StableTimestep {
    /// One line: the limit, the formula and the particle.
    pub fn describe(&self) -> String {
        let formula = match self.kind {
            LimitKind::Rayleigh => "the Rayleigh time pi r sqrt(rho/G)/(0.1631 nu + 0.8766) of hertz/material",
            LimitKind::HookeVerlet => "the Verlet limit sqrt(2 m/k_n) of hooke",
        };
        format!("{:.4e} ({formula}, type {} particle of radius {:.4e} and mass {:.4e})", self.dt, self.type_, self.radius, self.mass)
    }
}

/// Rayleigh time T_R [time] of a sphere of radius `r` [length] and density `rho` [mass/length^3]
/// of a material with Young's modulus `e` [pressure] and Poisson's ratio `nu`.
#[inline]
pub fn rayleigh_time(r: f64, rho: f64, e: f64, nu: f64) -> f64 {
    let g = e / (2.0 * (1.0 + nu));
    PI * r * (rho / g).sqrt() / (0.1631 * nu + 0.8766)
}

/// Velocity-Verlet stability limit 2 / omega [time] of a linear spring `k` [force/length]
/// between two particles of mass `m` (m_eff = m / 2).
#[inline]
pub fn hooke_verlet_limit(k: f64, m: f64) -> f64 {
    (2.0 * m / k).sqrt()
}

/// The stable limit of one particle with its own material's model, if the model has one.
pub fn particle_limit(model: &ContactModel, radius: f64, mass: f64) -> Option<(f64, LimitKind)> {
    if !(radius > 0.0 && mass > 0.0) {
        return None;
    }
    match model.normal {
        NormalModel::HertzMaterial { emod, poiss, .. } | NormalModel::Dmt { emod, poiss, .. } | NormalModel::Jkr { emod, poiss, .. } => {
            let rho = mass / (4.0 / 3.0 * PI * radius.powi(3));
            Some((rayleigh_time(radius, rho, emod, poiss), LimitKind::Rayleigh))
        }
        NormalModel::Hooke { k, .. } => Some((hooke_verlet_limit(k, mass), LimitKind::HookeVerlet)),
        NormalModel::Hertz { .. } => None,
    }
}

/// The smallest limit over particles (`radius`, `mass`, 1-based `type_`, one entry per owned
/// particle), with the models of the dense type-pair table (index `i * (ntypes + 1) + j`).
/// None when no particle's model has a limit.
pub fn stable_timestep(models: &[Option<ContactModel>], ntypes: usize, radius: &[f64], mass: &[f64], type_: &[i32]) -> Option<StableTimestep> {
    let mut best: Option<StableTimestep> = None;
    for ((&r, &m), &t) in radius.iter().zip(mass).zip(type_) {
        if t < 1 || t as usize > ntypes {
            continue;
        }
        let Some(model) = &models[t as usize * (ntypes + 1) + t as usize] else { continue };
        if let Some((dt, kind)) = particle_limit(model, r, m) {
            if best.map_or(true, |b| dt < b.dt) {
                best = Some(StableTimestep { dt, kind, type_: t, radius: r, mass: m });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::model::analytic_model;

    #[test]
    fn rayleigh_time_of_1mm_glass_beads_is_about_5e_7_s() {
        // E = 70 GPa, nu = 0.22, rho = 2500 kg/m^3, r = 0.5 mm
        let t = rayleigh_time(0.5e-3, 2500.0, 70e9, 0.22);
        let g: f64 = 70e9 / 2.44;
        let expect = PI * 0.5e-3 * (2500.0 / g).sqrt() / (0.1631 * 0.22 + 0.8766);
        assert!((t - expect).abs() < 1e-15 * expect);
        // "about 5e-7 s" (the figure): 5.08e-7
        assert!((4.5e-7..5.5e-7).contains(&t), "{t}");
    }

    #[test]
    fn the_smallest_particle_sets_the_limit_and_hertz_has_none() {
        let glass = analytic_model("hertz/material 7e10 0.9 0.22 damping coeff_restitution tangential mindlin NULL 1.0 0.5").unwrap().1;
        let spring = analytic_model("hooke 1000 0.5 tangential linear_nohistory 0 0").unwrap().1;
        let hertz = analytic_model("hertz 1000 0.5 tangential linear_nohistory 0 0").unwrap().1;
        // two types: table index t * 3 + t
        let mut models = vec![None; 9];
        models[4] = Some(glass.clone());
        models[8] = Some(spring);
        let m = |r: f64| 2500.0 * 4.0 / 3.0 * PI * r.powi(3);
        let s = stable_timestep(&models, 2, &[1e-3, 0.5e-3, 1e-3], &[m(1e-3), m(0.5e-3), 1e3], &[1, 1, 2]).unwrap();
        assert_eq!(s.kind, LimitKind::Rayleigh);
        assert_eq!(s.radius, 0.5e-3);
        assert!((s.dt - rayleigh_time(0.5e-3, 2500.0, 7e10, 0.22)).abs() < 1e-12 * s.dt);
        // a light hooke particle sets the limit sqrt(2 m / k)
        let s = stable_timestep(&models, 2, &[1e-3, 1e-3], &[m(1e-3), 1e-12], &[1, 2]).unwrap();
        assert_eq!(s.kind, LimitKind::HookeVerlet);
        assert!((s.dt - (2e-12f64 / 1000.0).sqrt()).abs() < 1e-12 * s.dt);
        models[8] = Some(hertz);
        assert!(stable_timestep(&models, 2, &[1e-3], &[1.0], &[2]).is_none());
        assert!(stable_timestep(&models, 2, &[], &[], &[]).is_none());
    }
}
