//! The pair style's work: the per-type-pair model table and the force loop over the LAMMPS
//! neighbour list.

pub mod kernel;
pub mod learned;
pub mod single;
pub mod table;
pub mod timestep;

pub use kernel::{compute_analytic, AtomArrays, NeighborList, StepOutputs, StepSettings, StepStats};
pub use learned::{compute_learned, LearnedStats, TrustSettings};
pub use single::{single_pair, SinglePair, SINGLE_EXTRA};
pub use table::TypePairTable;
pub use timestep::{stable_timestep, StableTimestep};
