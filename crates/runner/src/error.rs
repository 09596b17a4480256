//! The errors of the runner (`RunError`), each naming the file or run it concerns.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of the runner. Each names the file (or the run) it concerns.
#[derive(Debug, Error)]
pub enum RunError {
    #[error("{file}: {message}")]
    Config { file: PathBuf, message: String },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("checkpoint {file}: {message}")]
    Checkpoint { file: PathBuf, message: String },
    #[error(
        "training stopped at epoch {epoch}, cycle {cycle}: {source}; the last good checkpoint is {last_good}"
    )]
    NonFinite {
        epoch: usize,
        cycle: usize,
        source: herd_learner::LearnerError,
        last_good: String,
    },
    #[error("learner: {0}")]
    Learner(#[from] herd_learner::LearnerError),
    #[error("replay buffer: {0}")]
    Buffer(#[from] herd_buffers::BufferError),
    #[error("environment: {0}")]
    Env(String),
    /// A demo or recording file (the message names it).
    #[error("{0}")]
    Record(#[from] herd_record::RecordError),
    #[error("plot {0}")]
    Plot(String),
}
