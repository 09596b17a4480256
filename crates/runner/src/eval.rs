//! Scoring a checkpoint: deterministic episodes with seeded environments.

use std::path::{Path, PathBuf};
use std::time::Instant;

use herd_record::EpisodeKind;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::RunError;
use crate::agent::Agent;
use crate::checkpoint;
use crate::record::{episode_seed, recording_meta, write_episodes};
use crate::rollout::{ActionMode, Start};
use crate::train::build_rollouts;

/// The one-line summary of an evaluation (`--json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EvalSummary {
    pub success_rate: f64,
    pub mean_return: f64,
    pub episodes: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    pub checkpoint: PathBuf,
    /// Directory of the checkpoint's run.
    pub run_dir: PathBuf,
}

/// Runs `episodes` deterministic episodes of the checkpoint's policy; episode `k` starts from
/// a reset with [`episode_seed`]`(seed, k)` = `seed + 1e6 · k`.
pub fn evaluate(
    checkpoint_path: &Path,
    episodes: usize,
    seed: u64,
) -> Result<EvalSummary, RunError> {
    evaluate_and_record(checkpoint_path, episodes, seed, None)
}

/// [`evaluate`], and with `record` also writes the episodes to that MCAP file (herd-record's
/// format, kind `recording`, with the scene channel for the arm), openable in Foxglove and
/// readable by `cargo xtask inspect`.
pub fn evaluate_and_record(
    checkpoint_path: &Path,
    episodes: usize,
    seed: u64,
    record: Option<&Path>,
) -> Result<EvalSummary, RunError> {
    let start = Instant::now();
    let ckpt = checkpoint::load(checkpoint_path)?;
    let config = &ckpt.config;
    let n_envs = episodes.clamp(1, 10);
    let mut rollouts = build_rollouts(config, n_envs, seed)?;
    let spec = rollouts.spec().clone();
    let mut agent = Agent::new(&config.algo, &spec, config.training.batch_size, 1, 0)?;
    agent
        .import_tensors(&ckpt.tensors)
        .map_err(|e| RunError::Checkpoint {
            file: checkpoint_path.to_path_buf(),
            message: e.to_string(),
        })?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut success, mut ret, mut steps, mut done) = (0.0f64, 0.0f64, 0u64, 0usize);
    let mut kept = Vec::new();
    while done < episodes {
        let starts: Vec<Start> = (0..n_envs)
            .map(|i| Start::Seeded(episode_seed(seed, done + i)))
            .collect();
        let round =
            rollouts.round_from(&mut agent, ActionMode::Deterministic, &mut rng, &starts)?;
        for e in round.episodes.into_iter().take(episodes - done) {
            success += e.success() as u8 as f64;
            ret += e.episode_return() as f64;
            steps += e.len() as u64;
            done += 1;
            if record.is_some() {
                kept.push(e);
            }
        }
    }
    if let Some(path) = record {
        let meta = recording_meta(&config.env, &spec, EpisodeKind::Recording, seed)?;
        let seeds: Vec<u64> = (0..kept.len()).map(|k| episode_seed(seed, k)).collect();
        write_episodes(path, &config.env, &meta, &kept, &seeds)?;
    }
    Ok(EvalSummary {
        success_rate: success / episodes.max(1) as f64,
        mean_return: ret / episodes.max(1) as f64,
        episodes,
        env_steps: steps,
        wall_s: start.elapsed().as_secs_f64(),
        checkpoint: checkpoint_path.to_path_buf(),
        run_dir: checkpoint_path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    })
}
