//! The learned contact model: dimensionless contact features ([`features`]), the contact graph
//! ([`graph`]), the encoder-processor-decoder network ([`network`]), normalisation
//! ([`normalization`]), the trust envelope ([`envelope`]) and its accuracy floor ([`accuracy`]), the model file ([`file`]) and native
//! inference ([`infer`]) on the receptive field of the contacts that can take a learned force
//! ([`receptive`]). Training (feature `train`) is in `crate::train`.

pub mod accuracy;
pub mod envelope;
pub mod features;
pub mod file;
pub mod graph;
pub mod infer;
pub mod metrics;
pub mod network;
pub mod normalization;
pub mod receptive;
pub mod rollout;

pub use file::{Model, ModelMeta, ModelParts};
pub use graph::Graph;
pub use network::Architecture;
