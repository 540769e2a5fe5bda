//! Rolling-resistance slot. LAMMPS offers `none` and `sds`; pair gnn implements `none` and
//! refuses `sds` with a clear message until it is implemented. The slot exists so that a
//! rolling model adds its history length, coefficients and torque without touching the others.

/// A resolved rolling sub-model.
#[derive(Clone, Debug, PartialEq)]
pub enum RollingModel {
    /// No rolling resistance: costs nothing.
    None,
}

impl RollingModel {
    pub fn name(&self) -> &'static str {
        "none"
    }
    /// Number of history values per contact.
    pub fn history_len(&self) -> usize {
        0
    }
}
