use thiserror::Error;

/// Errors raised when an environment is built with invalid parameters or given an invalid
/// state.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EnvError {
    /// A configuration field is out of range.
    #[error("{env} config: field {field} = {value} is invalid, expected {expected}")]
    InvalidConfig {
        env: &'static str,
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// An imported [`crate::EnvState`] does not fit the environment.
    #[error("{env} state: {reason}")]
    InvalidState { env: &'static str, reason: String },
}
