//! The errors of herd-record (`RecordError`) and what a salvage read skipped (`SkipReason`).

use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong writing, reading, importing or inspecting a demo file.
///
/// Every variant that concerns a file names it (`path`), and says what was expected and what
/// was found where that makes sense.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The operating system refused a read, write, rename or remove.
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{path}: not an MCAP file (the first bytes are not the MCAP magic)")]
    NotMcap { path: PathBuf },
    /// The file ends before the MCAP footer: it was cut while written or copied.
    #[error("{path}: truncated file: {detail}")]
    Truncated { path: PathBuf, detail: String },
    /// A compressed chunk failed its CRC or could not be decompressed.
    #[error("{path}: corrupt chunk #{chunk} (log time {start_s:.3} s .. {end_s:.3} s): {detail}")]
    CorruptChunk {
        path: PathBuf,
        /// Ordinal of the chunk in the data section, from 0.
        chunk: usize,
        start_s: f64,
        end_s: f64,
        detail: String,
    },
    /// A record outside the chunks (or the section checksums) is damaged.
    #[error("{path}: corrupt file: {detail}")]
    Corrupt { path: PathBuf, detail: String },
    /// The writer side of the mcap library failed.
    #[error("{path}: mcap writer: {detail}")]
    McapWrite { path: PathBuf, detail: String },
    /// The per-file metadata record `herd.demo` is absent.
    #[error("{path}: no `herd.demo` metadata record; this is not a herd demo file")]
    MissingMetadata { path: PathBuf },
    /// A key of the per-file metadata is absent or does not parse.
    #[error("{path}: metadata `herd.demo` key `{key}`: {detail}")]
    BadMetadata {
        path: PathBuf,
        key: String,
        detail: String,
    },
    /// The file was written by a newer format version than this reader knows.
    #[error(
        "{path}: format version {found} is not supported (this reader reads version {supported})"
    )]
    UnsupportedVersion {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    /// The file does not fit the environment it is read for.
    #[error("{path}: {field} mismatch: expected {expected}, found {found}")]
    Mismatch {
        path: PathBuf,
        field: &'static str,
        expected: String,
        found: String,
    },
    /// A message does not decode or has the wrong shape.
    #[error("{path}: {channel} message (episode {episode:?}, step {step:?}): {detail}")]
    BadMessage {
        path: PathBuf,
        channel: &'static str,
        episode: Option<u64>,
        step: Option<u64>,
        detail: String,
    },
    /// An episode lacks steps, its final state or its summary, or is absent altogether.
    #[error("{path}: episode {episode} is incomplete: {detail}")]
    IncompleteEpisode {
        path: PathBuf,
        episode: u64,
        detail: String,
    },
    /// An episode handed to the writer or the exporter is inconsistent.
    #[error("{path}: episode {episode}: {detail}")]
    InvalidEpisode {
        path: PathBuf,
        episode: u64,
        detail: String,
    },
    /// The scene frames handed with an episode do not match it.
    #[error(
        "{path}: episode {episode}: expected {expected} scene frames (one per state, T + 1), found {found}"
    )]
    SceneCount {
        path: PathBuf,
        episode: u64,
        expected: usize,
        found: usize,
    },
    /// An `.npz` archive or one of its arrays cannot be read or written.
    #[error("{path}: npz: {detail}")]
    Npz { path: PathBuf, detail: String },
    /// An `.npz` array is missing or has the wrong shape or type.
    #[error("{path}: npz array `{key}`: {detail}")]
    NpzArray {
        path: PathBuf,
        key: String,
        detail: String,
    },
    /// An `.npz` array holds pickled Python objects where the numeric layout needs numbers.
    #[error(
        "{path}: npz array `{key}` is a pickled object array (dtype 'O') where the numeric layout \
         needs numbers; pickled arrays are read only in the reference layout (`acs`, `obs`, `info`; \
         see docs/demo-format.md, section npz)"
    )]
    PickledArray { path: PathBuf, key: String },
}

/// What a [`crate::ReadMode::Salvage`] read left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub enum SkipReason {
    /// The file ends early; everything after `detail` is lost.
    Truncated { detail: String },
    /// A chunk failed its CRC or decompression; its messages were dropped.
    DamagedChunk {
        chunk: usize,
        start_s: f64,
        end_s: f64,
        detail: String,
    },
    /// Reading stopped at a damaged record outside the chunks.
    Unreadable { detail: String },
    /// An episode was dropped because parts of it are missing or do not decode.
    Episode { episode: u64, detail: String },
    /// `count` consecutive episodes from index `first` left no message at all (lost with a
    /// damaged chunk or a truncated tail), though the end record or a later episode shows
    /// they were written.
    MissingEpisodes { first: u64, count: u64 },
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SkipReason::Truncated { detail } => write!(f, "truncated file: {detail}"),
            SkipReason::DamagedChunk {
                chunk,
                start_s,
                end_s,
                detail,
            } => write!(
                f,
                "chunk #{chunk} (log time {start_s:.3} s .. {end_s:.3} s) dropped: {detail}"
            ),
            SkipReason::Unreadable { detail } => write!(f, "reading stopped: {detail}"),
            SkipReason::Episode { episode, detail } => {
                write!(f, "episode {episode} dropped: {detail}")
            }
            SkipReason::MissingEpisodes { first, count: 1 } => {
                write!(
                    f,
                    "episode {first} dropped: no message of it is in the file"
                )
            }
            SkipReason::MissingEpisodes { first, count } => write!(
                f,
                "episodes {first}..={} dropped: no message of them is in the file",
                first + (count - 1)
            ),
        }
    }
}
