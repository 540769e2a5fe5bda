//! Twisting-resistance slot. LAMMPS offers `none`, `marshall` and `sds`; pair gnn implements
//! `none` and refuses the others with a clear message until they are implemented.

/// A resolved twisting sub-model.
#[derive(Clone, Debug, PartialEq)]
pub enum TwistingModel {
    /// No twisting resistance: costs nothing.
    None,
}

impl TwistingModel {
    /// The LAMMPS keyword of this sub-model.
    pub fn name(&self) -> &'static str {
        "none"
    }
}
