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
        /// The environment's name as given.
        env: String,
        /// The keyword argument at fault.
        field: &'static str,
        /// What is wrong with its value.
        detail: String,
    },
    /// An action of the wrong length, non-finite, or an invalid discrete index.
    #[error("herd env `{env}`: action: {detail}")]
    Action {
        /// The environment's name.
        env: String,
        /// What is wrong with the action (length, type).
        detail: String,
    },
    /// `compute_reward` inputs of the wrong shape.
    #[error("herd env `{env}`: compute_reward: {detail}")]
    Reward {
        /// The environment's name.
        env: String,
        /// What is wrong with the goals handed to `compute_reward`.
        detail: String,
    },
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
    Demos {
        /// The demo file.
        path: PathBuf,
        /// The reader's error.
        detail: String,
    },
    /// A frame could not be produced.
    #[error("herd env `{env}`: render: {detail}")]
    Render {
        /// The environment's name.
        env: String,
        /// The renderer's error.
        detail: String,
    },
}
