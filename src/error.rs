//! Errors of the library. Their `Display` text is what LAMMPS prints after `ERROR:`, so every
//! message names the model, parameter, value and valid range, or the type pair concerned.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum GnnError {
    /// A `pair_coeff` line that cannot be parsed or has an invalid coefficient.
    #[error("{0}")]
    Coeff(String),
    /// Two type pairs whose models cannot be mixed, or a type pair with no model.
    #[error("{0}")]
    Mixing(String),
    /// Wrong use of the C ABI (null pointer, out-of-range argument, call out of order).
    #[error("C ABI: {0}")]
    Abi(String),
    /// A data set or model file that cannot be read: the path and what is wrong with it.
    #[error("{path}: {msg}")]
    File { path: String, msg: String },
    /// A state the forces cannot be computed from (a non-finite position, say): what and where.
    #[error("{0}")]
    State(String),
    /// A panic caught at the C ABI: a bug, reported instead of crashing LAMMPS.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

pub type Result<T> = std::result::Result<T, GnnError>;

/// Shorthand for a `pair_coeff` error.
pub(crate) fn coeff_err<T>(msg: impl Into<String>) -> Result<T> {
    Err(GnnError::Coeff(msg.into()))
}

/// Shorthand for a file error.
pub(crate) fn file_err<T>(path: &std::path::Path, msg: impl Into<String>) -> Result<T> {
    Err(GnnError::File { path: path.display().to_string(), msg: msg.into() })
}
