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
use crate::record::{recording_meta, write_episodes};
use crate::rollout::{Acting, Start};
use crate::train::{build_rollouts, thread_pool};
use herd_demos::episode_seed;

/// The one-line summary of an evaluation (`--json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EvalSummary {
    /// Share of successful episodes.
    pub success_rate: f64,
    /// Mean undiscounted return.
    pub mean_return: f64,
    /// Episodes run.
    pub episodes: usize,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// The checkpoint evaluated.
    pub checkpoint: PathBuf,
    /// Directory of the checkpoint's run.
    pub run_dir: PathBuf,
    /// The goal distance success was judged at when it is not the checkpoint's own
    /// ([`EvalOptions::distance_threshold`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance_threshold: Option<f64>,
    /// On the driving track: where and how fast the policy drives (Zuo et al. report that
    /// their agent adopts the demonstrator's lane and beats its speed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub driving: Option<DrivingStyle>,
}

/// Lane and speed of a driving policy, averaged over every step of the scored episodes.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct DrivingStyle {
    /// Mean track position (lateral offset / half width; +0.5 is the left half's middle).
    pub mean_track_pos: f64,
    /// Standard deviation of the track position over the steps.
    pub std_track_pos: f64,
    /// Mean speed along the car's axis, km/h.
    pub mean_speed_kmh: f64,
}

impl DrivingStyle {
    /// Over every observation (`T + 1` per episode) of `episodes` of the driving track.
    pub fn of(episodes: &[herd_core::Episode]) -> Option<DrivingStyle> {
        use herd_envs::driving::{OBS_SPEED_X, OBS_TRACK_POS, SPEED_SCALE};
        let (mut n, mut pos, mut pos2, mut speed) = (0usize, 0.0f64, 0.0f64, 0.0f64);
        for e in episodes {
            for t in 0..=e.len() {
                let o = e.observation(t);
                let p = o[OBS_TRACK_POS] as f64;
                pos += p;
                pos2 += p * p;
                speed += o[OBS_SPEED_X] as f64 * SPEED_SCALE * 3.6;
                n += 1;
            }
        }
        (n > 0).then(|| {
            let mean = pos / n as f64;
            DrivingStyle {
                mean_track_pos: mean,
                std_track_pos: (pos2 / n as f64 - mean * mean).max(0.0).sqrt(),
                mean_speed_kmh: speed / n as f64,
            }
        })
    }
}

/// The learner of a loaded checkpoint, sized for `spec`, with the checkpoint's weights and
/// normalisers; a tensor that does not fit is an error naming `path`.
pub(crate) fn policy_of(
    ckpt: &checkpoint::Checkpoint,
    path: &Path,
    spec: &herd_core::EnvSpec,
) -> Result<Agent, RunError> {
    let config = &ckpt.config;
    let focus = crate::focus::StackFocus::of(config, spec)?;
    let mut agent = Agent::new(&config.algo, spec, focus, config.training.batch_size, 1, 0)?;
    agent
        .import_tensors(&ckpt.tensors)
        .map_err(|e| RunError::CheckpointData {
            file: path.to_path_buf(),
            what: "tensors",
            source: Box::new(e),
        })?;
    Ok(agent)
}

/// How [`evaluate_with`] scores a checkpoint besides the episodes and the seed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EvalOptions {
    /// Also write the episodes to this MCAP file.
    pub record: Option<PathBuf>,
    /// Judge success and reward at this goal distance, metres (arm tasks only), instead of the
    /// checkpoint's own `env.distance_threshold`: to compare runs trained at different
    /// thresholds on one scale. The policy acts as trained (its inputs, e.g. the focus
    /// features' "block at its goal", keep the checkpoint's threshold); only the scoring
    /// changes. Finite and > 0.
    pub distance_threshold: Option<f64>,
    /// Threads stepping the environments, 1..=256; `None`: the checkpoint's
    /// `training.threads`. The scores do not depend on it.
    pub threads: Option<usize>,
}

/// Runs `episodes` deterministic episodes of the checkpoint's policy; episode `k` starts from
/// a reset with [`episode_seed`]`(seed, k)` (herd-demos' splitmix64 mix, the seeds demo
/// generation uses).
pub fn evaluate(
    checkpoint_path: &Path,
    episodes: usize,
    seed: u64,
) -> Result<EvalSummary, RunError> {
    evaluate_with(checkpoint_path, episodes, seed, &EvalOptions::default())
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
    let options = EvalOptions {
        record: record.map(Path::to_path_buf),
        ..EvalOptions::default()
    };
    evaluate_with(checkpoint_path, episodes, seed, &options)
}

/// [`evaluate`] with the [`EvalOptions`]: a recording, another success threshold, a thread
/// count.
pub fn evaluate_with(
    checkpoint_path: &Path,
    episodes: usize,
    seed: u64,
    options: &EvalOptions,
) -> Result<EvalSummary, RunError> {
    let start = Instant::now();
    let ckpt = checkpoint::load(checkpoint_path)?;
    let mut config = ckpt.config.clone();
    if let Some(threads) = options.threads {
        if !(1..=crate::config::MAX_THREADS).contains(&threads) {
            return Err(RunError::EvalOption {
                option: "threads",
                message: format!("{threads}: must be in 1..={}", crate::config::MAX_THREADS),
            });
        }
        config.training.threads = threads;
    }
    let scorer = match options.distance_threshold {
        None => None,
        Some(d) => Some(scorer(&config, checkpoint_path, d, seed)?),
    };
    let pool = thread_pool(&config)?;
    let n_envs = episodes.clamp(1, 10);
    let mut rollouts = build_rollouts(&config, n_envs, seed)?;
    let spec = rollouts.spec().clone();
    let mut agent = policy_of(&ckpt, checkpoint_path, &spec)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut success, mut ret, mut steps, mut done) = (0.0f64, 0.0f64, 0u64, 0usize);
    let driving = matches!(config.env, crate::config::EnvConfig::Driving { .. });
    let record = options.record.as_deref();
    let keep = record.is_some() || driving;
    let mut kept = Vec::new();
    while done < episodes {
        let starts: Vec<Start> = (0..n_envs)
            .map(|i| Start::Seeded(episode_seed(seed, (done + i) as u64)))
            .collect();
        let round = pool.install(|| {
            rollouts.round_from(&mut agent, Acting::Deterministic, &mut rng, &starts)
        })?;
        for e in round.episodes.into_iter().take(episodes - done) {
            let (won, got) = match &scorer {
                None => (e.success(), e.episode_return() as f64),
                Some(reward) => rescore(reward.as_ref(), &e),
            };
            success += won as u8 as f64;
            ret += got;
            steps += e.len() as u64;
            done += 1;
            if keep {
                kept.push(e);
            }
        }
    }
    if let Some(path) = record {
        let meta = recording_meta(&config.env, &spec, EpisodeKind::Recording, seed)?;
        let seeds: Vec<u64> = (0..kept.len())
            .map(|k| episode_seed(seed, k as u64))
            .collect();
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
        distance_threshold: options.distance_threshold,
        driving: if driving {
            DrivingStyle::of(&kept)
        } else {
            None
        },
    })
}

/// The goal reward of the checkpoint's task with its success at `threshold`: the judge of
/// [`EvalOptions::distance_threshold`].
fn scorer(
    config: &crate::config::TrainConfig,
    checkpoint_path: &Path,
    threshold: f64,
    seed: u64,
) -> Result<Box<dyn herd_core::GoalReward>, RunError> {
    let crate::config::EnvConfig::Arm(arm) = &config.env else {
        let env = crate::envs::make_env(&config.env, seed)?;
        return Err(RunError::EvalOption {
            option: "distance_threshold",
            message: format!(
                "applies to the arm's goal tasks; {} scores {}",
                checkpoint_path.display(),
                env.spec().name
            ),
        });
    };
    if !(threshold.is_finite() && threshold > 0.0) {
        return Err(RunError::EvalOption {
            option: "distance_threshold",
            message: format!("{threshold}: must be a finite distance > 0 (metres)"),
        });
    }
    let mut arm = arm.clone();
    arm.distance_threshold = threshold;
    let env = crate::envs::make_env(&crate::config::EnvConfig::Arm(arm), seed)?;
    env.goal_reward().ok_or_else(|| RunError::EvalOption {
        option: "distance_threshold",
        message: format!("{} has no goal reward", env.spec().name),
    })
}

/// Success (the last step's) and return of `episode` judged by `reward`: step `t`'s reward is
/// that of the goal reached after it, `achieved_goal(t + 1)`, against the goal of step `t`, as
/// the environment computes it.
fn rescore(reward: &dyn herd_core::GoalReward, episode: &herd_core::Episode) -> (bool, f64) {
    let t_end = episode.len();
    if t_end == 0 {
        return (false, 0.0);
    }
    let mut rewards = vec![0.0f32; t_end];
    reward.compute_reward(
        &episode.achieved_goals[episode.goal_dim..],
        &episode.desired_goals,
        &mut rewards,
    );
    let won = reward.is_success(
        episode.achieved_goal(t_end),
        episode.desired_goal(t_end - 1),
    );
    (won, rewards.iter().map(|&r| r as f64).sum())
}
