//! Training of the contact model with tch (feature `train`): configuration, data set to graphs,
//! the tch network, the training statistics, the training loop. The model file it writes is read by native inference.

pub mod config;
pub mod data;
pub mod fit;
pub mod net;
pub mod rollout;
pub mod stats;

pub use config::Config;
