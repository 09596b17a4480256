//! Helpers shared by the learner's integration tests (each test binary includes this module
//! with `mod common;`).

use herd_core::Batch;
use herd_learner::DdpgConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A batch of `rows` random transitions sized for `c`, the first `demo_rows` marked as demo
/// rows: observations and goals uniform in `[-1, 1)`, actions uniform in `[-max_u, max_u)`,
/// sparse rewards (0 with probability 0.3, else −1), 10 % terminal rows. Same `seed`, same
/// batch.
pub fn random_batch(rows: usize, demo_rows: usize, c: &DdpgConfig, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut b = Batch::with_capacity(c.observation_dim, c.goal_dim, c.action_dim, rows);
    for r in 0..rows {
        for _ in 0..c.observation_dim {
            b.observations.push(rng.random_range(-1.0..1.0));
            b.next_observations.push(rng.random_range(-1.0..1.0));
        }
        for _ in 0..c.goal_dim {
            b.desired_goals.push(rng.random_range(-1.0..1.0));
        }
        for _ in 0..c.action_dim {
            b.actions.push(rng.random_range(-c.max_u..c.max_u));
        }
        b.rewards
            .push(if rng.random_bool(0.3) { 0.0 } else { -1.0 });
        b.terminated
            .push(if rng.random_bool(0.1) { 1.0 } else { 0.0 });
        b.is_demo.push(r < demo_rows);
    }
    b
}
