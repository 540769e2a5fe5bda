//! The pair style's work: the per-type-pair model table, what LAMMPS hands over for a force call
//! ([`atoms`]), the one walk over the neighbour list ([`contacts`]), the force loops of the
//! analytic ([`kernel`]) and the learned ([`learned`]) model, their accumulation into LAMMPS's
//! arrays ([`accumulate`]), the linearly implicit step for time steps above the explicit limit
//! ([`implicit`]), the weights of the learned forces' blend ([`trust_weights`]), one pair on its
//! own ([`single`]), the stable timestep, the reach of the cutoff across a periodic box
//! ([`reach`]), and the pair style itself ([`style`]) with its keywords ([`options`]), which the C ABI drives.

pub mod accumulate;
pub mod atoms;
pub mod contacts;
pub mod implicit;
pub mod kernel;
pub mod learned;
pub mod options;
pub mod ranges;
pub mod reach;
pub mod single;
pub mod slip;
pub mod style;
pub mod table;
#[cfg(test)]
pub(crate) mod test_scene;
pub mod timestep;
pub mod trust_weights;

pub use atoms::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings};
pub use contacts::StepStats;
pub use kernel::compute_analytic;
pub use learned::{compute_learned, LearnedSetup, LearnedStats, TrustSettings};
pub use single::{single_pair, SinglePair, SINGLE_EXTRA};
pub use table::TypePairTable;
pub use timestep::{stable_timestep, StableTimestep};
