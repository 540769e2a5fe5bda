//! Rolling-resistance slot. LAMMPS offers `none` and `sds`; pair gnn implements `none` and
//! refuses `sds` with a clear message until it is implemented. The slot exists so that a
//! rolling model adds its row (history length, coefficients; [`super::registry::SUB_MODELS`]),
//! variant and torque without touching the others.

/// A resolved rolling sub-model.
#[derive(Clone, Debug, PartialEq)]
pub enum RollingModel {
    /// No rolling resistance: costs nothing.
    None,
}

impl RollingModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        "none"
    }
}
