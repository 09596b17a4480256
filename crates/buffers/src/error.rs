//! The errors of the replay buffers (`BufferError`), each naming the buffer at fault.

use herd_core::CoreError;
use thiserror::Error;

/// Errors of the replay buffers. Each names the buffer and the field concerned.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BufferError {
    /// A dimension of an episode, a batch or a goal reward does not match the buffer's.
    #[error("{buffer}: {what} has dimension {found}, the buffer expects {expected}")]
    Dimension {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
        /// Which quantity the figure is about (e.g. `observation`, `action`).
        what: &'static str,
        /// The buffer's length for it.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An episode failed its own consistency check (array lengths, finiteness).
    #[error("{buffer}: invalid episode: {source}")]
    InvalidEpisode {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
        /// The episode's consistency error.
        #[source]
        source: CoreError,
    },
    /// An episode holds more transitions than the whole buffer.
    #[error("{buffer}: episode of {length} transitions does not fit a capacity of {capacity}")]
    EpisodeTooLong {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
        /// Transitions in the episode.
        length: usize,
        /// The buffer's capacity, transitions.
        capacity: usize,
    },
    /// A capacity of zero transitions was requested.
    #[error("{buffer}: capacity_transitions must be at least 1, found 0")]
    ZeroCapacity {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
    },
    /// Rows were requested from a buffer that holds no transition.
    #[error("{buffer}: {rows} rows requested from an empty buffer")]
    Empty {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
        /// Rows requested.
        rows: usize,
    },
    /// Relabelling was requested for a goal task without a goal reward to recompute rewards.
    #[error(
        "{buffer}: HER strategy {strategy} with replay_k {replay_k} relabels goals, but no goal reward was given"
    )]
    MissingGoalReward {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
        /// The HER strategy configured.
        strategy: &'static str,
        /// The configured ratio of relabelled to original goals.
        replay_k: f32,
    },
    /// A field of a configuration struct ([`crate::HerConfig`], [`crate::IntegratedConfig`])
    /// is out of range.
    #[error("{config}.{field}: {value} is invalid, expected {expected}")]
    InvalidConfig {
        /// The configuration struct (e.g. `HerConfig`).
        config: &'static str,
        /// Its field at fault.
        field: &'static str,
        /// The value given.
        value: f32,
        /// The domain it must lie in.
        expected: &'static str,
    },
    /// A field of [`crate::MixProportions`] or the proportions as a whole are invalid.
    #[error("MixProportions (replay {replay}, demo {demo}, good {good}): {reason}")]
    InvalidProportions {
        /// Proportion of `D_replay` rows.
        replay: f32,
        /// Proportion of `D_demo` rows.
        demo: f32,
        /// Proportion of `D_good` rows.
        good: f32,
        /// Which rule they break.
        reason: &'static str,
    },
    /// A batch was to hold more demonstration rows than rows.
    #[error("{demo_rows} demonstration rows requested in a batch of {rows} rows")]
    DemoRows {
        /// Demonstration rows requested.
        demo_rows: usize,
        /// Rows of the batch.
        rows: usize,
    },
    /// A saved buffer state does not fit the buffer.
    #[error("{buffer}: invalid saved state: {reason}")]
    InvalidState {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
        /// Why the state does not fit.
        reason: String,
    },
    /// A buffer was to be built from an empty list of episodes.
    #[error("{buffer}: no episodes given")]
    NoEpisodes {
        /// The buffer's name (as given at construction, e.g. `replay`, `demo`).
        buffer: &'static str,
    },
}
