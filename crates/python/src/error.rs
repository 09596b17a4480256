//! The errors of the Python package's Rust core; the bindings map them to Python exceptions.

use std::path::PathBuf;

use thiserror::Error;

/// Everything the Python package can refuse. `Action` and `Config` become `ValueError`,
/// the rest `herd.HerdError` (an `OSError` for file problems), with this message.
#[derive(Debug, Error)]
pub enum EnvError {
    /// An option of the environment is unknown or out of range.
    #[error("herd env `{env}`: option `{field}`: {detail}")]
    Config {
        env: String,
        field: &'static str,
        detail: String,
    },
    /// An action of the wrong length, non-finite, or an invalid discrete index.
    #[error("herd env `{env}`: action: {detail}")]
    Action { env: String, detail: String },
    /// `compute_reward` inputs of the wrong shape.
    #[error("herd env `{env}`: compute_reward: {detail}")]
    Reward { env: String, detail: String },
    /// The simulator refused a configuration, a step or a render.
    #[error(transparent)]
    Sim(#[from] herd_sim::SimError),
    /// A light environment refused its configuration.
    #[error(transparent)]
    Envs(#[from] herd_envs::EnvError),
    /// A demo file could not be read or written.
    #[error(transparent)]
    Record(#[from] herd_record::RecordError),
    /// Demo arrays handed in from Python do not fit together.
    #[error("{path}: {detail}")]
    Demos { path: PathBuf, detail: String },
    /// A frame could not be produced.
    #[error("herd env `{env}`: render: {detail}")]
    Render { env: String, detail: String },
}
