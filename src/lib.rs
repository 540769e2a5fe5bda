//! lammps-gnn: a learned granular contact model for LAMMPS (`pair_style gnn`), with the
//! analytic `pair granular` models as the per-contact fallback.
//!
//! Layout: [`contact`] holds the analytic sub-models (normal, damping, tangential, rolling,
//! twisting) and contact geometry; [`history`] the per-contact history storage; [`pair`] the
//! type-pair table and the force loop over a LAMMPS neighbour list; [`ffi`] the C ABI used by
//! the C++ plugin in `cpp-bridge/`; [`model`] the learned model as the plugin runs it;
//! [`wide`] which vector width the force loops' wide builds run.
//! Apart from what the plugin runs: [`dataset`] reads the training data sets written by
//! `scripts/generate`, [`eval`] measures a model against them, and `train` (feature `train`)
//! fits one with tch.

pub mod atomic_write;
pub mod contact;
pub mod dataset;
pub mod error;
pub mod eval;
pub mod ffi;
pub mod model;
pub mod history;
pub mod pair;
pub mod snapshot;
#[cfg(feature = "train")]
pub mod train;
pub mod wide;

pub use error::{GnnError, Result};
