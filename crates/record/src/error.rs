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
        /// The file concerned.
        path: PathBuf,
        /// What was being done (e.g. `open`, `rename`).
        action: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{path}: not an MCAP file (the first bytes are not the MCAP magic)")]
    NotMcap {
        /// The file concerned.
        path: PathBuf,
    },
    /// The file ends before the MCAP footer: it was cut while written or copied.
    #[error("{path}: truncated file: {detail}")]
    Truncated {
        /// The file concerned.
        path: PathBuf,
        /// What was being read when the file ended.
        detail: String,
    },
    /// A compressed chunk failed its CRC or could not be decompressed.
    #[error("{path}: corrupt chunk #{chunk} (log time {start_s:.3} s .. {end_s:.3} s): {detail}")]
    CorruptChunk {
        /// The file concerned.
        path: PathBuf,
        /// Ordinal of the chunk in the data section, from 0.
        chunk: usize,
        /// Log time of the chunk's first message, seconds.
        start_s: f64,
        /// Log time of the chunk's last message, seconds.
        end_s: f64,
        /// What is wrong, in words.
        detail: String,
    },
    /// A record outside the chunks (or the section checksums) is damaged.
    #[error("{path}: corrupt file: {detail}")]
    Corrupt {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, in words.
        detail: String,
    },
    /// The writer side of the mcap library failed.
    #[error("{path}: mcap writer: {detail}")]
    McapWrite {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, in words.
        detail: String,
    },
    /// The per-file metadata record `herd.demo` is absent.
    #[error("{path}: no `herd.demo` metadata record; this is not a herd demo file")]
    MissingMetadata {
        /// The file concerned.
        path: PathBuf,
    },
    /// A key of the per-file metadata is absent or does not parse.
    #[error("{path}: metadata `herd.demo` key `{key}`: {detail}")]
    BadMetadata {
        /// The file concerned.
        path: PathBuf,
        /// The metadata key at fault.
        key: String,
        /// What is wrong, in words.
        detail: String,
    },
    /// The file was written by a newer format version than this reader knows.
    #[error(
        "{path}: format version {found} is not supported (this reader reads version {supported})"
    )]
    UnsupportedVersion {
        /// The file concerned.
        path: PathBuf,
        /// The version the file declares.
        found: u32,
        /// The newest version this reader reads.
        supported: u32,
    },
    /// The file does not fit the environment it is read for.
    #[error("{path}: {field} mismatch: expected {expected}, found {found}")]
    Mismatch {
        /// The file concerned.
        path: PathBuf,
        /// The metadata field compared (e.g. `task`, `observation_dim`).
        field: &'static str,
        /// The environment's value.
        expected: String,
        /// The file's value.
        found: String,
    },
    /// A message does not decode or has the wrong shape.
    #[error("{path}: {channel} message (episode {episode:?}, step {step:?}): {detail}")]
    BadMessage {
        /// The file concerned.
        path: PathBuf,
        /// The MCAP channel of the message (e.g. `/herd/step`).
        channel: &'static str,
        /// The episode the message belongs to, where it could be decoded.
        episode: Option<u64>,
        /// The step within the episode, where it could be decoded.
        step: Option<u64>,
        /// What is wrong, in words.
        detail: String,
    },
    /// An episode lacks steps, its final state or its summary, or is absent altogether.
    #[error("{path}: episode {episode} is incomplete: {detail}")]
    IncompleteEpisode {
        /// The file concerned.
        path: PathBuf,
        /// Index of the episode in the file, from 0.
        episode: u64,
        /// What is wrong, in words.
        detail: String,
    },
    /// An episode handed to the writer or the exporter is inconsistent.
    #[error("{path}: episode {episode}: {detail}")]
    InvalidEpisode {
        /// The file concerned.
        path: PathBuf,
        /// Index of the episode in the sequence handed over, from 0.
        episode: u64,
        /// What is wrong, in words.
        detail: String,
    },
    /// The scene frames handed with an episode do not match it.
    #[error(
        "{path}: episode {episode}: expected {expected} scene frames (one per state, T + 1), found {found}"
    )]
    SceneCount {
        /// The file concerned.
        path: PathBuf,
        /// Index of the episode, from 0.
        episode: u64,
        /// `T + 1` for an episode of `T` steps.
        expected: usize,
        /// The number of frames given.
        found: usize,
    },
    /// An `.npz` archive or one of its arrays cannot be read or written.
    #[error("{path}: npz: {detail}")]
    Npz {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, in words.
        detail: String,
    },
    /// An `.npz` array is missing or has the wrong shape or type.
    #[error("{path}: npz array `{key}`: {detail}")]
    NpzArray {
        /// The file concerned.
        path: PathBuf,
        /// The array's name in the archive.
        key: String,
        /// What is wrong, in words.
        detail: String,
    },
    /// An `.npz` array holds pickled Python objects where the numeric layout needs numbers.
    #[error(
        "{path}: npz array `{key}` is a pickled object array (dtype 'O') where the numeric layout \
         needs numbers; pickled arrays are read only in the reference layout (`acs`, `obs`, `info`; \
         see docs/demo-format.md, section npz)"
    )]
    PickledArray {
        /// The file concerned.
        path: PathBuf,
        /// The array's name in the archive.
        key: String,
    },
}

/// What a [`crate::ReadMode::Salvage`] read left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub enum SkipReason {
    /// The file ends early; everything after `detail` is lost.
    Truncated {
        /// What was being read when the file ended.
        detail: String,
    },
    /// A chunk failed its CRC or decompression; its messages were dropped.
    DamagedChunk {
        /// Ordinal of the chunk in the data section, from 0.
        chunk: usize,
        /// Log time of the chunk's first message, seconds.
        start_s: f64,
        /// Log time of the chunk's last message, seconds.
        end_s: f64,
        /// Why the chunk could not be read.
        detail: String,
    },
    /// Reading stopped at a damaged record outside the chunks.
    Unreadable {
        /// The damage that stopped the read.
        detail: String,
    },
    /// An episode was dropped because parts of it are missing or do not decode.
    Episode {
        /// Index of the dropped episode in the file, from 0.
        episode: u64,
        /// What is missing or does not decode.
        detail: String,
    },
    /// `count` consecutive episodes from index `first` left no message at all (lost with a
    /// damaged chunk or a truncated tail), though the end record or a later episode shows
    /// they were written.
    MissingEpisodes {
        /// Index of the first episode missing.
        first: u64,
        /// Number of consecutive episodes missing (at least 1).
        count: u64,
    },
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
