//! The errors of the learners (`LearnerError`).

use thiserror::Error;

/// Errors of the learners.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LearnerError {
    /// A loss or gradient became NaN or infinite; the update was not applied.
    #[error(
        "{what} is not finite (NaN or infinite) at update {update}; parameters were left unchanged"
    )]
    NonFinite { what: &'static str, update: u64 },
    /// A batch held more rows than the workspace was built for.
    #[error("batch of {rows} rows exceeds the workspace capacity of {capacity} rows")]
    BatchTooLarge { rows: usize, capacity: usize },
    /// Data of the wrong width was handed to the learner.
    #[error("{what}: expected {expected}, found {found}")]
    Dimension {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A checkpoint lacks a tensor the network needs.
    #[error("tensor `{name}` is missing")]
    MissingTensor { name: String },
    /// A checkpoint tensor does not fit the network.
    #[error("tensor `{name}` has shape {found:?}, the network needs {expected:?}")]
    TensorShape {
        name: String,
        expected: Vec<usize>,
        found: Vec<usize>,
    },
    /// A configuration value is out of its domain.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig { field: &'static str, reason: String },
}
