//! # herd-runner — experiments from config to results
//!
//! This crate owns everything that touches files and config formats:
//!
//! * [`config::TrainConfig`] — experiments as TOML (`configs/*.toml`), unknown or ill-typed
//!   keys rejected with the file and field named.
//! * [`train::train`] — the reference loop, a [`trainer::Trainer`] with its state in fields (epochs × cycles × batches, parallel environments,
//!   normaliser fed with HER-relabelled transitions, deterministic test episodes), writing a
//!   run directory: `config.toml`, `progress.csv` ([`log`]), `learning_curve.png`
//!   ([`plot`]), `latest` / `best` / `epoch_NNNN` checkpoints ([`checkpoint`], safetensors,
//!   written atomically).
//! * [`eval::evaluate`] — scores a checkpoint over seeded episodes;
//!   [`eval::evaluate_and_record`] also writes them to MCAP ([`record`], with the arm's scene
//!   channel for Foxglove); [`eval::evaluate_with`] takes [`eval::EvalOptions`] (a recording,
//!   success judged at another goal distance, a thread count). [`record::policy_episodes`] makes demo files from any policy
//!   (the driving track's hand-coded driver).
//! * [`agent::Agent`] — DDPG/TD3 or DQN behind one interface, with [`agent::Explorer`]
//!   (Gaussian or OU noise plus random actions, ε-greedy).
//! * [`rollout::Rollouts`] — lockstep collection from several environments.
//! * [`summary`] — groups of runs (a directory of seeds) and the Markdown table of a report:
//!   the metric at fixed epochs (mean ± std, min–max), first epoch reaching a threshold.
//!
//! * [`collective`] — what the workers of a data-parallel run exchange; with the `mpi`
//!   feature, `collective::mpi::MpiCollective` makes the ranks of an MPI job the workers.
//!
//! It may depend on every library crate of herd (herd-demos for the arm's scene drawing); nothing depends on it but xtask and the
//! workspace tests. Limitations: workers are MPI ranks only (no other transport); the default
//! build is one process.
//!
//! ## Quick start
//!
//! ```
//! use herd_runner::config::TrainConfig;
//! use herd_runner::train::{RunOptions, train};
//!
//! // DQN + HER on 4-bit flipping, two small epochs.
//! let config = TrainConfig::from_toml(r#"
//!     [env]
//!     kind = "bit_flip"
//!     n = 4
//!     [algo]
//!     kind = "dqn"
//!     hidden = [32]
//!     [her]
//!     strategy = "future"
//!     [training]
//!     n_epochs = 2
//!     n_cycles = 5
//!     n_batches = 10
//!     batch_size = 32
//!     n_test_rollouts = 5
//! "#, std::path::Path::new("bitflip4.toml"))?;
//! let run = std::env::temp_dir().join(format!("herd-runner-readme-{}", std::process::id()));
//! let summary = train(&config, &run, &RunOptions::default())?;
//! assert_eq!(summary.epochs, 2);
//! assert!(run.join("progress.csv").is_file() && run.join("latest.safetensors").is_file());
//! std::fs::remove_dir_all(&run).ok();
//! # Ok::<(), herd_runner::RunError>(())
//! ```

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

pub mod agent;
pub mod checkpoint;
pub mod collective;
pub mod config;
pub mod demos;
mod envs;
mod error;
pub mod eval;
pub mod focus;
pub mod log;
pub mod plot;
pub mod probe;
pub mod record;
pub mod rollout;
pub mod summary;
pub mod train;
pub mod trainer;

pub use envs::{TEST_SEED_OFFSET, WORKER_SEED_STRIDE, make_env};
pub use error::RunError;
