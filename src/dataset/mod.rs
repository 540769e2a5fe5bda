//! Training data sets written by `scripts/generate`: one safetensors file per LAMMPS run, holding
//! the graph of every snapshot (nodes, contact edges, forces) and a dense window of consecutive
//! steps with finite-difference accelerations. The tensor names, shapes and units are listed in
//! `scripts/gnndata/convert.py`; [`RunData`] reads them into `ndarray` arrays.

pub mod graph;
pub mod kinematic;
mod run;
pub mod window;

pub use run::{RunData, RunMeta, FORMAT, FORMAT_VERSION};
