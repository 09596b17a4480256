//! The public entry of training: [`train`] runs a [`Trainer`] in one process on a thread pool
//! of `training.threads` threads, [`train_workers`] the same as one of several workers. The loop itself lives in [`crate::trainer`].

use std::path::{Path, PathBuf};

use herd_buffers::{GoalStrategy, HerConfig};
use herd_core::Env;
use serde::Serialize;

use crate::RunError;
use crate::agent::Explorer;
use crate::checkpoint;
use crate::collective::{Collective, SingleProcess};
use crate::config::{Strategy, TrainConfig};
use crate::envs::{RunEnv, WORKER_SEED_STRIDE};
use crate::rollout::Rollouts;
use crate::trainer::Trainer;

/// Options of a run that are not part of the experiment.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Draw a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
    /// Start from the weights, optimiser and normaliser of this checkpoint.
    pub init_from: Option<PathBuf>,
    /// Data-parallel workers: seed every worker with `training.seed` instead of
    /// `training.seed + rank` (rank 0 is the same either way).
    pub same_seed_on_every_rank: bool,
}

/// The one-line summary of a run (`--json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TrainSummary {
    /// Test success rate of the last epoch.
    pub success_rate: f64,
    /// Mean test return of the last epoch.
    pub mean_return: f64,
    pub best_success_rate: f64,
    pub epochs: usize,
    /// Training episodes collected.
    pub episodes: u64,
    pub env_steps: u64,
    pub updates: u64,
    pub wall_s: f64,
    pub run_dir: PathBuf,
}

pub(crate) fn her_config(config: &TrainConfig) -> HerConfig {
    HerConfig {
        strategy: match config.her.strategy {
            Strategy::Future => GoalStrategy::Future,
            Strategy::Final => GoalStrategy::Final,
            Strategy::Episode => GoalStrategy::Episode,
            Strategy::None => GoalStrategy::None,
        },
        replay_k: config.her.replay_k,
        relabel_only_if_object_moved: config.her.relabel_only_if_moved,
    }
}

/// Builds `n` environments with the reference worker seeds `base + stride · rank`.
pub(crate) fn build_rollouts(
    config: &TrainConfig,
    n: usize,
    base_seed: u64,
) -> Result<Rollouts, RunError> {
    let envs = (0..n)
        .map(|rank| {
            RunEnv::new(
                &config.env,
                base_seed.wrapping_add(WORKER_SEED_STRIDE * rank as u64),
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let action = envs[0].spec().action;
    let explorers = (0..n)
        .map(|_| Explorer::new(&config.exploration, action))
        .collect();
    Ok(Rollouts::new(envs, explorers, config.training.threads > 1))
}

/// Trains as `config` says, writing everything into `run_dir`.
pub fn train(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
) -> Result<TrainSummary, RunError> {
    train_workers(config, run_dir, options, Box::new(SingleProcess))
}

/// [`train`] as the worker `collective.rank()` of `collective.size()` data-parallel workers
/// (every worker calls it with the same config); rank 0 alone creates and writes `run_dir`.
pub fn train_workers(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
    collective: Box<dyn Collective>,
) -> Result<TrainSummary, RunError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |e: std::io::Error| RunError::Io {
            path: path.clone(),
            message: e.to_string(),
        }
    };
    if collective.rank() == 0 {
        std::fs::create_dir_all(run_dir).map_err(io(run_dir))?;
        checkpoint::write_atomic(&run_dir.join("config.toml"), config.to_toml().as_bytes())?;
    }
    let t = &config.training;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(t.threads)
        .build()
        .map_err(|source| RunError::ThreadPool {
            threads: t.threads,
            source,
        })?;
    pool.install(|| Trainer::new(config, run_dir, options, collective)?.run())
}
