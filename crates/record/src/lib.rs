//! # herd-record — demo and recorded-episode files
//!
//! This crate owns herd's on-disk episode format: one MCAP file holding many episodes, with
//! a `herd.demo` metadata record (task, robot file and its SHA-256, action mode, seed,
//! generator settings, dimensions, format version), a `/herd/step` JSON channel (one
//! message per step plus one for the final state), a `/herd/episode` summary channel and an
//! optional `/herd/scene` channel of `foxglove.SceneUpdate` messages, in zstd chunks. Log
//! times are simulated time, so Foxglove plays episodes at real speed. The format is
//! specified in `docs/demo-format.md`.
//!
//! Main items:
//! * [`DemoWriter`] — `create`, `write_episode`, `finish`; atomic (temporary file + rename)
//!   and deterministic (same episodes → same bytes).
//! * [`read_demo_file`] with [`Expect`] and [`ReadMode`] → [`DemoFile`]: validates the file
//!   against the environment, fails clearly on truncation, corrupt chunks and missing steps,
//!   or salvages the intact episodes and lists the rest as [`SkipReason`]s.
//! * [`SceneFrame`], [`SceneEntity`], [`Shape`], [`Pose`] — the plain scene data the
//!   simulator hands over; mapped onto Foxglove's `foxglove.SceneUpdate` JSON schema.
//! * [`import_npz`] / [`export_npz`] — the reference `.npz` demo format: its numeric layout,
//!   and its own pickled layout (lists of per-step dicts) through [`pickle`], a restricted
//!   unpickler that never executes anything and admits only numpy arrays and plain values.
//! * [`temp`] — the names of the temporary files of atomic writes
//!   (`.NAME.herd-tmp-PID-RAND`); a write removes those that killed writers of its target left.
//! * [`inspect`] → [`Summary`] (with `Display`) for `cargo xtask inspect`; `bench::run` (feature
//!   `bench`) for `cargo xtask bench`.
//!
//! It depends on herd-core only among our crates, and must not depend on the simulator,
//! the environments or the learner: they depend on it, or convert into its types.
//!
//! Limitations: files are read whole into memory (fine for demo files of a few hundred MB
//! at most); numbers travel as JSON, so files are larger than a binary encoding would make
//! them (zstd takes most of that back); `.npz` pickles naming any class but numpy's arrays,
//! dtypes and scalars are refused; the scene
//! mapping covers cubes, spheres and cylinders.
//!
//! ## Quick start
//!
//! ```
//! use herd_core::Episode;
//! use herd_record::{DemoMeta, DemoWriter, Expect, ReadMode, read_demo_file};
//!
//! // A two-step episode of a toy task: 2-d observation, 1-d goal, 1-d action.
//! let episode = Episode {
//!     observation_dim: 2, goal_dim: 1, action_dim: 1,
//!     observations: vec![0.0, 0.0, 0.5, 0.1, 1.0, 0.2], // T + 1 = 3 rows
//!     achieved_goals: vec![0.0, 0.5, 1.0],
//!     desired_goals: vec![1.0, 1.0],                     // T = 2 rows
//!     actions: vec![0.5, 0.5],
//!     rewards: vec![-1.0, 0.0],
//!     terminated: vec![false, false],
//!     is_success: vec![false, true],
//!     truncated: true,
//!     is_demo: true,
//! };
//! let dir = std::env::temp_dir().join(format!("herd-record-readme-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("toy.mcap");
//!
//! let mut writer = DemoWriter::create(&path, &DemoMeta::new("toy", 2, 1, 1))?;
//! writer.write_episode(&episode, Some(7), None)?; // reset seed 7, no scene frames
//! let report = writer.finish()?;
//! assert_eq!(report.episodes, 1);
//!
//! let file = read_demo_file(&path, &Expect::default(), ReadMode::Strict)?;
//! assert_eq!(file.meta.task, "toy");
//! assert_eq!(file.episodes, vec![episode]);
//! assert_eq!(file.seeds, vec![Some(7)]);
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

#[cfg(feature = "bench")]
pub mod bench;
mod error;
mod inspect;
mod messages;
mod meta;
mod npz;
pub mod pickle;
mod reader;
mod scene;
pub mod temp;
mod writer;

pub use error::{RecordError, SkipReason};
pub use inspect::{Summary, inspect};
pub use messages::{EPISODE_TOPIC, SCENE_TOPIC, STEP_TOPIC};
pub use meta::{DemoMeta, EpisodeKind, FORMAT_VERSION, META_RECORD, sha256_file, sha256_hex};
pub use npz::{INFLATION_SLACK, MAX_INFLATION, export_npz, import_npz, import_npz_bytes};
pub use reader::{DemoFile, Expect, ReadMode, read_demo_bytes, read_demo_file};
pub use scene::{Pose, SCENE_SCHEMA_NAME, SceneEntity, SceneFrame, Shape};
pub use writer::{DemoWriter, EPISODE_GAP_NS, WriteReport, WriteSettings};
