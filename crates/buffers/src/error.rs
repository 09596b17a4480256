use herd_core::CoreError;
use thiserror::Error;

/// Errors of the replay buffers. Each names the buffer and the field concerned.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BufferError {
    /// A dimension of an episode, a batch or a goal reward does not match the buffer's.
    #[error("{buffer}: {what} has dimension {found}, the buffer expects {expected}")]
    Dimension {
        buffer: &'static str,
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// An episode failed its own consistency check (array lengths, finiteness).
    #[error("{buffer}: invalid episode: {source}")]
    InvalidEpisode {
        buffer: &'static str,
        #[source]
        source: CoreError,
    },
    /// An episode holds more transitions than the whole buffer.
    #[error("{buffer}: episode of {length} transitions does not fit a capacity of {capacity}")]
    EpisodeTooLong {
        buffer: &'static str,
        length: usize,
        capacity: usize,
    },
    /// A capacity of zero transitions was requested.
    #[error("{buffer}: capacity_transitions must be at least 1, found 0")]
    ZeroCapacity { buffer: &'static str },
    /// Rows were requested from a buffer that holds no transition.
    #[error("{buffer}: {rows} rows requested from an empty buffer")]
    Empty { buffer: &'static str, rows: usize },
    /// Relabelling was requested for a goal task without a goal reward to recompute rewards.
    #[error(
        "{buffer}: HER strategy {strategy} with replay_k {replay_k} relabels goals, but no goal reward was given"
    )]
    MissingGoalReward {
        buffer: &'static str,
        strategy: &'static str,
        replay_k: f32,
    },
    /// A field of a configuration struct ([`crate::HerConfig`], [`crate::IntegratedConfig`])
    /// is out of range.
    #[error("{config}.{field}: {value} is invalid, expected {expected}")]
    InvalidConfig {
        config: &'static str,
        field: &'static str,
        value: f32,
        expected: &'static str,
    },
    /// A field of [`crate::MixProportions`] or the proportions as a whole are invalid.
    #[error("MixProportions (replay {replay}, demo {demo}, good {good}): {reason}")]
    InvalidProportions {
        replay: f32,
        demo: f32,
        good: f32,
        reason: &'static str,
    },
    /// A batch was to hold more demonstration rows than rows.
    #[error("{demo_rows} demonstration rows requested in a batch of {rows} rows")]
    DemoRows { demo_rows: usize, rows: usize },
    /// A saved buffer state does not fit the buffer.
    #[error("{buffer}: invalid saved state: {reason}")]
    InvalidState {
        buffer: &'static str,
        reason: String,
    },
    /// A buffer was to be built from an empty list of episodes.
    #[error("{buffer}: no episodes given")]
    NoEpisodes { buffer: &'static str },
}
