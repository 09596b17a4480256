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
//!   channel for Foxglove). [`record::policy_episodes`] makes demo files from any policy
//!   (the driving track's hand-coded driver).
//! * [`agent::Agent`] — DDPG/TD3 or DQN behind one interface, with [`agent::Explorer`]
//!   (Gaussian or OU noise plus random actions, ε-greedy).
//! * [`rollout::Rollouts`] — lockstep collection from several environments.
//! * [`summary`] — groups of runs (a directory of seeds) and the Markdown table of a report:
//!   the metric at fixed epochs (mean ± std, min–max), first epoch reaching a threshold.
//!
//! * [`collective`] — what the workers of a data-parallel run exchange; with the `mpi`
//!   feature, [`collective::mpi::MpiCollective`] makes the ranks of an MPI job the workers.
//!
//! It may depend on every library crate of herd (herd-demos for the arm's scene drawing); nothing depends on it but xtask and the
//! workspace tests. Limitations: workers are MPI ranks only (no other transport); the default
//! build is one process.

pub mod agent;
pub mod checkpoint;
pub mod collective;
pub mod config;
pub mod demos;
mod envs;
mod error;
pub mod eval;
pub mod log;
pub mod plot;
pub mod record;
pub mod rollout;
pub mod summary;
pub mod train;
pub mod trainer;

pub use envs::{TEST_SEED_OFFSET, WORKER_SEED_STRIDE, make_env};
pub use error::RunError;
