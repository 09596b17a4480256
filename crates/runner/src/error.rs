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
    /// What went wrong while running an environment (a message of the runner's own).
    #[error("environment: {0}")]
    Env(String),
    /// An environment could not be built or given a state.
    #[error("environment {env}: {source}")]
    EnvBuild {
        env: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An environment produced an observation or step an episode refuses.
    #[error("environment {env}: {source}")]
    Episode {
        env: String,
        #[source]
        source: herd_core::CoreError,
    },
    /// A field of the run's config that a library refused when the run was built.
    #[error("{file}: field `{field}`: {source}")]
    ConfigField {
        file: PathBuf,
        field: &'static str,
        #[source]
        source: herd_buffers::BufferError,
    },
    /// The thread pool of `training.threads` could not be built.
    #[error("thread pool of {threads} threads: {source}")]
    ThreadPool {
        threads: usize,
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    /// A demo or recording file (the message names it).
    #[error("{0}")]
    Record(#[from] herd_record::RecordError),
    /// Another worker of a data-parallel run failed.
    #[error("{0}")]
    Worker(#[from] crate::collective::RankFailure),
    #[error("{0}")]
    Plot(#[from] crate::plot::PlotError),
}
