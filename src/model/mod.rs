//! The learned contact model as pair gnn runs it: dimensionless contact features ([`features`]),
//! the contact graph ([`graph`]), the encoder-processor-decoder network ([`network`]),
//! normalisation and its inverse ([`normalization`]), the trust envelope ([`envelope`]), the
//! model file with its typed metadata ([`file`]) and native inference ([`infer`]) on the
//! receptive field of the contacts that can take a learned force ([`receptive`]). Nothing here
//! reads a data set: evaluation is in `crate::eval`, training (feature `train`) in `crate::train`.

pub mod batch;
pub mod envelope;
pub mod features;
pub mod file;
pub mod graph;
pub mod graph_batch;
pub mod infer;
pub mod kernels;
pub mod lanes;
pub mod network;
pub mod normalization;
pub mod receptive;

pub use file::{AccuracyFloor, Model, ModelMeta, ModelParts, RolloutTraining};
pub use graph::Graph;
pub use network::Architecture;
