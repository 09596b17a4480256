//! Test episodes whose values name where they came from, and a counting goal reward.
#![allow(dead_code)]

use std::sync::atomic::{AtomicUsize, Ordering};

use herd_core::{Episode, GoalReward};

/// Observation dimension of the test episodes: `[episode id, t]`.
pub const OBS_DIM: usize = 2;

/// An episode `id` of `len` steps: observation(t) = [id, t], achieved_goal(t) = [1000 id + t],
/// desired goal -1 - id (never achieved), action t, reward -1 (what [`EqualityReward`] gives),
/// `terminated` only on the last step when `terminal`.
pub fn episode(id: usize, len: usize, terminal: bool) -> Episode {
    let mut episode = Episode {
        observation_dim: OBS_DIM,
        goal_dim: 1,
        action_dim: 1,
        ..Default::default()
    };
    for t in 0..=len {
        episode
            .observations
            .extend_from_slice(&[id as f32, t as f32]);
        episode.achieved_goals.push(achieved(id, t));
        if t < len {
            episode.desired_goals.push(desired(id));
            episode.actions.push(t as f32);
            episode.rewards.push(-1.0);
            episode.terminated.push(terminal && t + 1 == len);
            episode.is_success.push(false);
        }
    }
    episode.truncated = !terminal;
    episode
}

pub fn achieved(id: usize, t: usize) -> f32 {
    (1000 * id + t) as f32
}

pub fn desired(id: usize) -> f32 {
    -1.0 - id as f32
}

/// Decodes row `i` of a batch of test episodes: (episode id, t).
pub fn row_origin(batch: &herd_core::Batch, i: usize) -> (usize, usize) {
    let observation = batch.observation(i);
    (observation[0] as usize, observation[1] as usize)
}

/// For a relabelled row, the index t' of the achieved goal that became its goal.
pub fn goal_index(batch: &herd_core::Batch, i: usize) -> Option<usize> {
    let (id, _) = row_origin(batch, i);
    let goal = batch.desired_goal(i)[0];
    if goal == desired(id) {
        None
    } else {
        Some((goal - achieved(id, 0)) as usize)
    }
}

/// Reward 0 when the goals are exactly equal, -1 otherwise; counts calls and rows.
#[derive(Default)]
pub struct EqualityReward {
    pub calls: AtomicUsize,
    pub rows: AtomicUsize,
}

impl EqualityReward {
    pub fn calls(&self) -> usize {
        self.calls.load(Ordering::Relaxed)
    }
    pub fn rows(&self) -> usize {
        self.rows.load(Ordering::Relaxed)
    }
}

impl GoalReward for EqualityReward {
    fn goal_dim(&self) -> usize {
        1
    }
    fn compute_reward(&self, achieved: &[f32], desired: &[f32], rewards: &mut [f32]) {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.rows.fetch_add(rewards.len(), Ordering::Relaxed);
        assert_eq!(achieved.len(), rewards.len());
        assert_eq!(desired.len(), rewards.len());
        for ((achieved, desired), reward) in achieved.iter().zip(desired).zip(rewards) {
            *reward = if achieved == desired { 0.0 } else { -1.0 };
        }
    }
    fn is_success(&self, achieved: &[f32], desired: &[f32]) -> bool {
        achieved == desired
    }
}

/// `4 * sqrt(n p (1 - p))`: a tolerance on a binomial count that a correct sampler exceeds with
/// probability below 1e-4.
pub fn binomial_tolerance(n: usize, p: f64) -> f64 {
    4.0 * (n as f64 * p * (1.0 - p)).sqrt()
}
