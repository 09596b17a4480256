//! The errors of the light environments (`EnvError`).

use thiserror::Error;

/// Errors raised when an environment is built with invalid parameters or given an invalid
/// state.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EnvError {
    /// A configuration field is out of range.
    #[error("{env} config: field {field} = {value} is invalid, expected {expected}")]
    InvalidConfig {
        /// The environment's name.
        env: &'static str,
        /// The settings field at fault.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The domain it must lie in.
        expected: &'static str,
    },
    /// An imported [`crate::EnvState`] does not fit the environment.
    #[error("{env} state: {reason}")]
    InvalidState {
        /// The environment's name.
        env: &'static str,
        /// Why the saved state does not fit the environment.
        reason: String,
    },
}
