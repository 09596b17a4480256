//! The errors of the runner (`RunError`), each naming the file or run it concerns.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of the runner. Each names the file (or the run) it concerns.
#[derive(Debug, Error)]
pub enum RunError {
    /// A config file does not parse or a field is out of range.
    #[error("{file}: {message}")]
    Config {
        /// The config file.
        file: PathBuf,
        /// What is wrong, naming the field.
        message: String,
    },
    /// A config, or a file it names, that a library refused (the TOML parser, the
    /// simulator's checks of `[env]`, the robot file).
    #[error("{file}: {context}{source}")]
    ConfigSource {
        /// The config file.
        file: PathBuf,
        /// Where in the config or what was being done, e.g. `[env] ` (empty for the text as
        /// a whole).
        context: String,
        /// The library's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A file or directory could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was being done (`reading`, `creating the directory`, …).
        action: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A directory of runs or a run's `progress.csv` that cannot be used as one.
    #[error("{path}: {message}")]
    RunFiles {
        /// The directory or file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A checkpoint does not parse or does not fit the run.
    #[error("checkpoint {file}: {message}")]
    Checkpoint {
        /// The checkpoint file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A part of a checkpoint that a library refused (safetensors its layout, serde_json its
    /// metadata, the learner its tensors).
    #[error("checkpoint {file}: {what}: {source}")]
    CheckpointData {
        /// The checkpoint file.
        file: PathBuf,
        /// The part, e.g. `metadata`, `tensors`.
        what: &'static str,
        /// The library's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error(
        "training stopped at epoch {epoch}, cycle {cycle}: {source}; the last good checkpoint is {last_good}"
    )]
    /// The learner produced a non-finite value; the run stops.
    NonFinite {
        /// Epoch of the failing update.
        epoch: usize,
        /// Cycle within the epoch.
        cycle: usize,
        /// The learner's error.
        source: herd_learner::LearnerError,
        /// The last checkpoint written, if any.
        last_good: String,
    },
    /// The learner refused an input.
    #[error("learner: {0}")]
    Learner(#[from] herd_learner::LearnerError),
    /// A buffer refused an input.
    #[error("replay buffer: {0}")]
    Buffer(#[from] herd_buffers::BufferError),
    /// Demo metadata herd-demos could not build.
    #[error("{0}")]
    Demo(#[from] herd_demos::DemoError),
    /// What went wrong while running an environment (a message of the runner's own, with no
    /// underlying error).
    #[error("environment: {0}")]
    Env(String),
    /// An environment could not be built, given a state or stepped.
    #[error("environment {env}: {source}")]
    EnvBuild {
        /// The environment's name.
        env: String,
        /// The environment's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An environment produced an observation or step an episode refuses.
    #[error("environment {env}: {source}")]
    Episode {
        /// The environment's name.
        env: String,
        /// The episode's consistency error.
        #[source]
        source: herd_core::CoreError,
    },
    /// A field of the run's config that a library refused when the run was built.
    #[error("{file}: field `{field}`: {source}")]
    ConfigField {
        /// The config file.
        file: PathBuf,
        /// The field, dotted.
        field: &'static str,
        /// The buffer's error.
        #[source]
        source: herd_buffers::BufferError,
    },
    /// An evaluation option out of its range or not applicable to the checkpoint.
    #[error("eval option `{option}`: {message}")]
    EvalOption {
        /// The option (`distance_threshold`, `threads`).
        option: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The thread pool of `training.threads` could not be built.
    #[error("thread pool of {threads} threads: {source}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// rayon's error.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    /// A demo or recording file (the message names it).
    #[error("{0}")]
    Record(#[from] herd_record::RecordError),
    /// A resume state file that cannot be used as a whole (not a state file, another format
    /// version, damaged, of another worker set).
    #[error("state {file}: {message}")]
    State {
        /// The state file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A field of a resume state file that cannot be decoded or does not fit this run.
    #[error("state {file}: {field}: {detail}")]
    StateField {
        /// The state file.
        file: PathBuf,
        /// The field, e.g. `counters`, ``tensor `actor.w0` ``, `training environments`.
        field: String,
        /// What is wrong with it.
        detail: String,
    },
    /// A field of a resume state file that the learner, a buffer or an environment refused.
    #[error("state {file}: {field}: {source}")]
    StateImport {
        /// The state file.
        file: PathBuf,
        /// The field, e.g. `learner tensors`, `replay buffer`.
        field: &'static str,
        /// The refusal.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A run directory that already holds a run, without `--resume` or `--overwrite`.
    #[error(
        "{run_dir} already holds a run ({found}); continue it with --resume or replace it with --overwrite"
    )]
    RunExists {
        /// The run directory.
        run_dir: PathBuf,
        /// What was found in it.
        found: String,
    },
    /// A resumed run whose config differs from the run's in a field that may not change.
    #[error(
        "{file}: field `{field}` differs from the run being resumed ({was} -> {now}); only training.n_epochs may change"
    )]
    ResumeMismatch {
        /// The checkpoint resumed from.
        file: PathBuf,
        /// The config field that differs, dotted.
        field: String,
        /// Its value in the checkpoint.
        was: String,
        /// Its value in the new config.
        now: String,
    },
    /// The run stopped on request after a complete cycle; its state is saved.
    #[error("stopped at epoch {epoch}, cycle {cycle}; the state is saved in {state}")]
    Interrupted {
        /// Epoch at which the run stopped.
        epoch: usize,
        /// Cycle at which it stopped.
        cycle: usize,
        /// The state file written, from which `--resume` continues.
        state: PathBuf,
    },
    /// Another worker of a data-parallel run failed.
    #[error("{0}")]
    Worker(#[from] crate::collective::RankFailure),
    /// A plot could not be drawn.
    #[error("{0}")]
    Plot(#[from] crate::plot::PlotError),
}
