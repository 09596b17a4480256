//! Sampling throughput of [`ReplayBuffer::sample`] with HER on Fetch-sized episodes, for
//! `cargo xtask bench`. Timing uses wall-clock time, so the figures (not the batches) vary
//! from run to run.

use std::time::Instant;

use herd_core::{Episode, GoalReward};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{BufferError, HerConfig, ReplayBuffer};

/// Fetch episode shape: 50 steps, observation 25, goal 3, action 4 (docs/fetch-tasks.md).
pub const FETCH_HORIZON: usize = 50;
/// Observation length of the Fetch tasks with one object.
pub const FETCH_OBSERVATION_DIM: usize = 25;
/// Goal length of the Fetch tasks.
pub const FETCH_GOAL_DIM: usize = 3;
/// Action length of the Fetch tasks (dx, dy, dz, gripper).
pub const FETCH_ACTION_DIM: usize = 4;

/// The Fetch sparse reward `-(d > threshold)` with `d` the Euclidean goal distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseDistanceReward {
    /// Length of a goal vector.
    pub goal_dim: usize,
    /// Success distance; 0.05 for Fetch.
    pub threshold: f32,
}

impl GoalReward for SparseDistanceReward {
    fn goal_dim(&self) -> usize {
        self.goal_dim
    }
    fn compute_reward(&self, achieved: &[f32], desired: &[f32], rewards: &mut [f32]) {
        let dim = self.goal_dim.max(1);
        for ((achieved, desired), reward) in
            achieved.chunks(dim).zip(desired.chunks(dim)).zip(rewards)
        {
            *reward = if self.is_success(achieved, desired) {
                0.0
            } else {
                -1.0
            };
        }
    }
    fn is_success(&self, achieved: &[f32], desired: &[f32]) -> bool {
        let squared: f32 = achieved
            .iter()
            .zip(desired)
            .map(|(a, d)| (a - d).powi(2))
            .sum();
        squared.sqrt() <= self.threshold
    }
}

/// A buffer of `episodes` synthetic Fetch-sized episodes (random observations and actions, an
/// achieved goal that drifts as a random walk, rewards from [`SparseDistanceReward`]).
pub fn fetch_like_buffer(episodes: usize, seed: u64) -> Result<ReplayBuffer, BufferError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let reward = SparseDistanceReward {
        goal_dim: FETCH_GOAL_DIM,
        threshold: 0.05,
    };
    let mut buffer = ReplayBuffer::new(
        (episodes * FETCH_HORIZON).max(1),
        FETCH_OBSERVATION_DIM,
        FETCH_GOAL_DIM,
        FETCH_ACTION_DIM,
    )?;
    for _ in 0..episodes {
        let horizon = FETCH_HORIZON;
        let mut episode = Episode {
            observation_dim: FETCH_OBSERVATION_DIM,
            goal_dim: FETCH_GOAL_DIM,
            action_dim: FETCH_ACTION_DIM,
            truncated: true,
            ..Default::default()
        };
        let desired: [f32; 3] = [
            rng.random_range(-0.15..0.15),
            rng.random_range(-0.15..0.15),
            0.42,
        ];
        let mut achieved = [0.0f32, 0.0, 0.42];
        for t in 0..=horizon {
            episode
                .observations
                .extend((0..FETCH_OBSERVATION_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
            episode.achieved_goals.extend_from_slice(&achieved);
            if t < horizon {
                episode.desired_goals.extend_from_slice(&desired);
                episode
                    .actions
                    .extend((0..FETCH_ACTION_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
                for value in &mut achieved[..2] {
                    *value += rng.random_range(-0.01f32..0.01);
                }
                let mut step_reward = [0.0];
                reward.compute_reward(&achieved, &desired, &mut step_reward);
                episode.rewards.push(step_reward[0]);
                episode.terminated.push(false);
                episode.is_success.push(step_reward[0] == 0.0);
            }
        }
        buffer.store_episode(episode)?;
    }
    Ok(buffer)
}

/// One throughput measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplingBench {
    /// Rows per batch.
    pub rows: usize,
    /// Batches drawn.
    pub batches: usize,
    /// Transitions held by the buffer sampled from.
    pub buffer_transitions: usize,
    /// Wall time of the sampling, seconds.
    pub seconds: f64,
    /// Rows drawn per second.
    pub samples_per_s: f64,
    /// Batches drawn per second.
    pub batches_per_s: f64,
}

/// Samples batches of `rows` rows with HER `future`, k = 4, from `buffer` for at least
/// `min_seconds` (after one warm-up batch) and reports the rate.
pub fn sampling_throughput(
    buffer: &ReplayBuffer,
    rows: usize,
    min_seconds: f64,
) -> Result<SamplingBench, BufferError> {
    let reward = SparseDistanceReward {
        goal_dim: buffer.goal_dim(),
        threshold: 0.05,
    };
    let her = HerConfig::future(4.0);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut batch = buffer.new_batch(rows);
    buffer.sample(&mut rng, rows, &her, Some(&reward), false, &mut batch)?;
    let start = Instant::now();
    let mut batches = 0;
    loop {
        batch.clear();
        buffer.sample(&mut rng, rows, &her, Some(&reward), false, &mut batch)?;
        batches += 1;
        let seconds = start.elapsed().as_secs_f64();
        if seconds >= min_seconds {
            return Ok(SamplingBench {
                rows,
                batches,
                buffer_transitions: buffer.len_transitions(),
                seconds,
                samples_per_s: (batches * rows) as f64 / seconds,
                batches_per_s: batches as f64 / seconds,
            });
        }
    }
}

/// The figures for `cargo xtask bench`: batches of 256 and 1024 rows from a buffer of 20,000
/// Fetch-sized episodes (1e6 transitions, the reference buffer size), about 1 s each.
pub fn run_default() -> Result<Vec<SamplingBench>, BufferError> {
    let buffer = fetch_like_buffer(20_000, 0)?;
    [256, 1024]
        .into_iter()
        .map(|rows| sampling_throughput(&buffer, rows, 1.0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_measures_and_fills_batches() {
        let buffer = fetch_like_buffer(20, 1).unwrap();
        assert_eq!(buffer.len_transitions(), 20 * FETCH_HORIZON);
        let result = sampling_throughput(&buffer, 64, 0.01).unwrap();
        assert!(result.batches >= 1 && result.samples_per_s > 0.0);
        assert_eq!(result.buffer_transitions, 1000);
    }
}
