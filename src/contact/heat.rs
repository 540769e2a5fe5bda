//! Heat-conduction slot: LAMMPS keywords `none`, `radius` and `area` (gran_sub_mod_heat.cpp and
//! the end of `GranularModel::calculate_forces`, 22 Jul 2025). No force: a heat flow Q between
//! the two particles of a contact, which `pair granular` adds to the per-atom `heatflow` of i
//! and subtracts from j's (j only with newton or when j is owned, as the forces), without the
//! special-bond weight; `fix heat/flow` then integrates the temperatures,
//! dT_i/dt = Q_i / (c_p m_i).
//!
//! With the contact radius a (the normal model's: sqrt(delta R_eff), or JKR's) and the
//! temperatures T_i, T_j of the two particles [temperature], the heat flowing into i is
//! - `radius k_s`: Q = 2 k_s a (T_j - T_i), k_s the conductivity [power/(length temperature)]
//!   (conduction through a circular contact spot of radius a);
//! - `area h_s`: Q = h_s pi a^2 (T_j - T_i), h_s the heat transfer coefficient
//!   [power/(area temperature)] through the contact area pi a^2.
//!
//! Both are as the LAMMPS documentation of `pair_style granular` (section "heat") states them.
//!
//! The products are taken in LAMMPS's order, so that the flows agree to the last bit.

use super::spec::Coeff;

/// A resolved heat-conduction sub-model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeatModel {
    /// No heat conduction: costs nothing (the force loops skip heat altogether when no type
    /// pair conducts).
    None,
    /// `radius k_s`: conductivity [power/(length temperature)].
    Radius { conductivity: f64 },
    /// `area h_s`: heat transfer coefficient [power/(area temperature)].
    Area { heat_transfer_coeff: f64 },
}

impl HeatModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        match self {
            HeatModel::None => "none",
            HeatModel::Radius { .. } => "radius",
            HeatModel::Area { .. } => "area",
        }
    }

    /// Whether the model conducts heat (needs the per-atom temperature and heatflow).
    #[inline(always)]
    pub fn conducts(&self) -> bool {
        *self != HeatModel::None
    }

    /// The heat flow into i [power] through a contact of radius `contact_radius` [length]
    /// between particles at temperatures `ti` and `tj` (module docs); 0 without a model.
    #[inline(always)]
    pub fn flow(&self, contact_radius: f64, ti: f64, tj: f64) -> f64 {
        match *self {
            HeatModel::None => 0.0,
            HeatModel::Radius { conductivity } => 2.0 * conductivity * contact_radius * (tj - ti),
            HeatModel::Area { heat_transfer_coeff } => heat_transfer_coeff * std::f64::consts::PI * contact_radius * contact_radius * (tj - ti),
        }
    }
}

/// `radius k_s`.
pub(super) fn resolve_radius(c: &[Coeff]) -> HeatModel {
    HeatModel::Radius { conductivity: c[0].value() }
}

/// `area h_s`.
pub(super) fn resolve_area(c: &[Coeff]) -> HeatModel {
    HeatModel::Area { heat_transfer_coeff: c[0].value() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flows_run_from_hot_to_cold_in_proportion_to_the_contact() {
        let (a, ti, tj) = (1e-4, 300.0, 350.0);
        assert_eq!(HeatModel::None.flow(a, ti, tj), 0.0);
        let r = HeatModel::Radius { conductivity: 2.0 };
        assert_eq!(r.flow(a, ti, tj), 2.0 * 2.0 * a * 50.0);
        assert_eq!(r.flow(a, tj, ti), -r.flow(a, ti, tj), "antisymmetric");
        let h = HeatModel::Area { heat_transfer_coeff: 1e3 };
        assert!((h.flow(a, ti, tj) - 1e3 * std::f64::consts::PI * a * a * 50.0).abs() < 1e-18);
        assert_eq!(h.flow(a, ti, ti), 0.0);
    }
}
