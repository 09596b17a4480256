//! The errors of the learners (`LearnerError`).

use thiserror::Error;

/// Errors of the learners.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LearnerError {
    /// A loss or gradient became NaN or infinite; the update was not applied.
    #[error(
        "{what} is not finite (NaN or infinite) at update {update}; parameters were left unchanged"
    )]
    NonFinite {
        /// The quantity that became non-finite (e.g. `critic loss`).
        what: &'static str,
        /// The update counter at which it happened.
        update: u64,
    },
    /// A batch held more rows than the workspace was built for.
    #[error("batch of {rows} rows exceeds the workspace capacity of {capacity} rows")]
    BatchTooLarge {
        /// Rows of the batch.
        rows: usize,
        /// The learner's `batch_capacity`.
        capacity: usize,
    },
    /// Data of the wrong width was handed to the learner.
    #[error("{what}: expected {expected}, found {found}")]
    Dimension {
        /// Which quantity the figure is about (e.g. `observation`, `action`).
        what: &'static str,
        /// The learner's length for it.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A checkpoint lacks a tensor the network needs.
    #[error("tensor `{name}` is missing")]
    MissingTensor {
        /// The tensor's name.
        name: String,
    },
    /// A checkpoint tensor does not fit the network.
    #[error("tensor `{name}` has shape {found:?}, the network needs {expected:?}")]
    TensorShape {
        /// The tensor's name.
        name: String,
        /// The shape the learner needs.
        expected: Vec<usize>,
        /// The shape given.
        found: Vec<usize>,
    },
    /// A configuration value is out of its domain.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig {
        /// The settings field at fault.
        field: &'static str,
        /// Why its value is rejected.
        reason: String,
    },
}
