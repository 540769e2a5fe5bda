//! Twisting-resistance slot: LAMMPS keywords `none`, `marshall` and `sds`
//! (gran_sub_mod_twisting.cpp and the twisting part of `GranularModel::calculate_forces`,
//! 22 Jul 2025).
//!
//! Both models are a spring-dashpot-slider on the twist angle phi (1 history value; LAMMPS
//! reserves 3 and reads the first): with the twist rate omega_T = (omega_i - omega_j) . n
//! (Marshall 2009, J. Comput. Phys. 228:1541, eq. 29), phi advances by dt omega_T (with a
//! history update), the torque is M_t = -k_twist phi - gamma_twist omega_T (eq. 30), capped at
//! mu_twist |F_n| (eq. 44) with phi reset onto the cap (eq. 34; also without a history update,
//! as the tangential models do). The torque on i is M_t n, on j its negative.
//!
//! `sds k_twist gamma_twist mu_twist` gives the three coefficients; `marshall` takes them from
//! the tangential model and the contact radius a (Marshall, eq. 32): k_twist = k_t a^2 / 2,
//! gamma_twist = x_gamma_t eta_n a^2 / 2, mu_twist = 2 mu a / 3.

use super::geometry::ContactGeometry;
use super::spec::Coeff;
use super::tangential::TangentialModel;
use super::vec3::*;

/// 2/3 as LAMMPS's `MathConst::TWOTHIRDS`.
pub(super) const TWO_THIRDS: f64 = 2.0 / 3.0;

/// A resolved twisting sub-model.
#[derive(Clone, Debug, PartialEq)]
pub enum TwistingModel {
    /// No twisting resistance: costs nothing.
    None,
    /// `marshall`: the tangential model's stiffness `k_tang` (k_t [force/length, or pressure for
    /// the Mindlin models]), damping ratio `xt` (x_gamma_t) and friction coefficient `mu_tang`.
    Marshall { k_tang: f64, xt: f64, mu_tang: f64 },
    /// `sds k_twist gamma_twist mu_twist`: stiffness [force length/radian], damping [force length
    /// time/radian] and friction coefficient [length].
    Sds { k: f64, damp: f64, mu: f64 },
}

impl TwistingModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            TwistingModel::None => "none",
            TwistingModel::Marshall { .. } => "marshall",
            TwistingModel::Sds { .. } => "sds",
        }
    }

    /// The twisting torque M_t [force length] about n on i (None without a twisting model) of a
    /// contact with normal damping coefficient `damp_prefactor` (eta_n) and |F_n,tot| `fncrit`,
    /// advancing the twist angle `history` (1 value) when `history_update`.
    #[inline(always)]
    pub fn torque(&self, g: &ContactGeometry, damp_prefactor: f64, fncrit: f64, history: &mut [f64], history_update: bool, dt: f64) -> Option<f64> {
        let (k, damp, mu) = match *self {
            TwistingModel::None => return None,
            TwistingModel::Marshall { k_tang, xt, mu_tang } => {
                let a = g.contact_radius;
                (0.5 * k_tang * a * a, 0.5 * (xt * damp_prefactor) * a * a, TWO_THIRDS * mu_tang * a)
            }
            TwistingModel::Sds { k, damp, mu } => (k, damp, mu),
        };
        Some(twisting_spring_torque(k, damp, mu, dot3(&g.relrot, &g.nx), fncrit, &mut history[0], history_update, dt))
    }
}

/// The spring-dashpot-slider of both models (module docs): stiffness `k`, damping `damp`,
/// friction coefficient `mu`, twist rate `magtwist` omega_T [1/time], twist angle `phi`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn twisting_spring_torque(k: f64, damp: f64, mu: f64, magtwist: f64, fncrit: f64, phi: &mut f64, history_update: bool, dt: f64) -> f64 {
    if history_update {
        *phi += magtwist * dt;
    }
    let mut torque = -k * *phi - damp * magtwist;
    let sign = (magtwist > 0.0) as i32 as f64 - (magtwist < 0.0) as i32 as f64;
    let mtcrit = mu * fncrit;
    if torque.abs() > mtcrit {
        *phi = (mtcrit * sign - damp * magtwist) / k;
        torque = -mtcrit * sign;
    }
    torque
}

/// `marshall`: the coefficients of the pair's tangential model (its `get_k` and `get_mu`).
pub(super) fn resolve_marshall(_: &[Coeff], tangential: &TangentialModel) -> TwistingModel {
    TwistingModel::Marshall { k_tang: tangential.stiffness(), xt: tangential.damping_ratio(), mu_tang: tangential.mu() }
}

/// `sds k_twist gamma_twist mu_twist`.
pub(super) fn resolve_sds(c: &[Coeff], _: &TangentialModel) -> TwistingModel {
    TwistingModel::Sds { k: c[0].value(), damp: c[1].value(), mu: c[2].value() }
}
