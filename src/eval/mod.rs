//! Evaluation of a learned model against recorded data, apart from what pair gnn runs: accuracy
//! figures of its forces ([`metrics`]), its accuracy floor ([`accuracy`]), and native K-step
//! rollouts on a data-set window ([`rollout`]).

pub mod accuracy;
pub mod kinematic;
pub mod metrics;
pub mod rollout;
