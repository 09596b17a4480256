//! Bit flipping with `n` bits and its batched goal reward (docs/light-envs.md).

use herd_core::{ActionSpace, Env, EnvSpec, GoalObs, GoalReward, Info, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::EnvError;
use crate::state::{EnvState, check_values};

/// Bit flipping with `n` bits (Andrychowicz et al.'s HER toy task; docs/light-envs.md).
///
/// * observation = achieved_goal = the current bits (`n` values 0.0 / 1.0), desired_goal = the
///   target bits. Both are drawn uniformly at reset; the target is redrawn while it equals the
///   start, so no episode starts solved.
/// * action: the index of the bit to flip ([`ActionSpace::Discrete`] with `n` actions; the
///   action slice holds the index as f32). It is rounded to the nearest integer and clipped into
///   `0..n`; a non-finite index is read as 0.
/// * reward -1 per step, 0 when the bits equal the target after the step; `is_success` then.
/// * An episode lasts at most `n` steps: reaching the target ends it (`terminated`, as in SB3's
///   `BitFlippingEnv` and the HER paper), otherwise it is `truncated` after step `n`. Without
///   the terminal state "success on the last step" would be ill-posed: there is no no-op
///   action, so every step leaves the goal again.
#[derive(Debug, Clone)]
pub struct BitFlip {
    spec: EnvSpec,
    rng: ChaCha8Rng,
    bits: Vec<f32>,
    target: Vec<f32>,
    steps: usize,
}

impl BitFlip {
    /// `n >= 1` bits, generator seeded with `seed` (used by `reset(None)`).
    pub fn new(n: usize, seed: u64) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::InvalidConfig {
                env: "bit_flip",
                field: "n",
                value: 0.0,
                expected: "at least 1 bit",
            });
        }
        Ok(BitFlip {
            spec: EnvSpec {
                name: "bit_flip".into(),
                observation_dim: n,
                goal_dim: n,
                action: ActionSpace::Discrete { n },
                max_episode_steps: n,
            },
            rng: ChaCha8Rng::seed_from_u64(seed),
            bits: vec![0.0; n],
            target: vec![1.0; n],
            steps: 0,
        })
    }

    /// Number of bits.
    pub fn n(&self) -> usize {
        self.bits.len()
    }

    /// The state: generator, values `bits ++ target` (0.0 / 1.0), steps.
    pub fn export_state(&self) -> EnvState {
        EnvState {
            rng: self.rng.clone(),
            values: self
                .bits
                .iter()
                .chain(&self.target)
                .map(|&b| b as f64)
                .collect(),
            steps: self.steps,
        }
    }

    /// Restores a state of [`BitFlip::export_state`] for the same `n`; every bit must be 0 or
    /// 1 and `steps <= n`.
    pub fn import_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        let n = self.n();
        check_values("bit_flip", state, 2 * n)?;
        if let Some(i) = state.values.iter().position(|&v| v != 0.0 && v != 1.0) {
            return Err(EnvError::InvalidState {
                env: "bit_flip",
                reason: format!("value {i} is {}, not a bit", state.values[i]),
            });
        }
        if state.steps > n {
            return Err(EnvError::InvalidState {
                env: "bit_flip",
                reason: format!("steps {} exceed the episode limit {n}", state.steps),
            });
        }
        self.rng = state.rng.clone();
        for (dst, &v) in self
            .bits
            .iter_mut()
            .chain(&mut self.target)
            .zip(&state.values)
        {
            *dst = v as f32;
        }
        self.steps = state.steps;
        Ok(())
    }

    fn observe(&self) -> GoalObs {
        GoalObs {
            observation: self.bits.clone(),
            achieved_goal: self.bits.clone(),
            desired_goal: self.target.clone(),
        }
    }

    fn draw_bits(rng: &mut ChaCha8Rng, bits: &mut [f32]) {
        for bit in bits {
            *bit = if rng.random_bool(0.5) { 1.0 } else { 0.0 };
        }
    }
}

impl Env for BitFlip {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> GoalObs {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        Self::draw_bits(&mut self.rng, &mut self.bits);
        loop {
            Self::draw_bits(&mut self.rng, &mut self.target);
            if self.target != self.bits {
                break;
            }
        }
        self.steps = 0;
        self.observe()
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let n = self.bits.len();
        let index = action
            .first()
            .copied()
            .filter(|a| a.is_finite())
            .unwrap_or(0.0);
        let index = (index.round().max(0.0) as usize).min(n - 1);
        self.bits[index] = 1.0 - self.bits[index];
        self.steps += 1;
        let at_goal = self.bits == self.target;
        Step {
            obs: self.observe(),
            reward: if at_goal { 0.0 } else { -1.0 },
            terminated: at_goal,
            truncated: !at_goal && self.steps >= n,
            info: Info {
                is_success: at_goal,
                diverged: false,
            },
        }
    }

    fn goal_reward(&self) -> Option<Box<dyn GoalReward>> {
        Some(Box::new(BitFlipReward { n: self.bits.len() }))
    }
}

/// The bit-flipping reward: 0 when every bit of the achieved goal equals the desired goal
/// exactly, -1 otherwise; batched over rows of `n` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BitFlipReward {
    /// Number of bits (the goal length).
    pub n: usize,
}

impl GoalReward for BitFlipReward {
    fn goal_dim(&self) -> usize {
        self.n
    }

    fn compute_reward(&self, achieved: &[f32], desired: &[f32], rewards: &mut [f32]) {
        let n = self.n.max(1);
        for ((achieved, desired), reward) in achieved
            .chunks_exact(n)
            .zip(desired.chunks_exact(n))
            .zip(rewards)
        {
            *reward = if achieved == desired { 0.0 } else { -1.0 };
        }
    }

    fn is_success(&self, achieved: &[f32], desired: &[f32]) -> bool {
        achieved == desired
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flipping_the_differing_bits_reaches_the_goal_and_terminates() {
        let n = 8;
        let mut env = BitFlip::new(n, 1).unwrap();
        let start = env.reset(Some(4));
        assert_ne!(start.achieved_goal, start.desired_goal);
        assert_eq!(start.observation, start.achieved_goal);
        let differing: Vec<usize> = (0..n)
            .filter(|&i| start.achieved_goal[i] != start.desired_goal[i])
            .collect();
        let mut last = None;
        for (k, &i) in differing.iter().enumerate() {
            let step = env.step(&[i as f32]);
            let done = k + 1 == differing.len();
            assert_eq!(step.reward, if done { 0.0 } else { -1.0 });
            assert_eq!(step.info.is_success, done);
            last = Some(step);
        }
        let last = last.unwrap();
        assert_eq!(last.obs.achieved_goal, start.desired_goal);
        // Reaching the goal is a terminal state, not a truncation.
        assert!(last.terminated && !last.truncated);
    }

    #[test]
    fn episodes_last_n_steps() {
        let n = 5;
        let mut env = BitFlip::new(n, 2).unwrap();
        env.reset(None);
        let start = env.reset(Some(4));
        // Flip bits the target already agrees with, so the goal is never reached.
        let same: Vec<usize> = (0..n)
            .filter(|&i| start.achieved_goal[i] == start.desired_goal[i])
            .collect();
        assert!(!same.is_empty(), "seed 4 must leave an agreeing bit");
        for t in 1..=n {
            // Flip the same agreeing bit on odd steps and back on even steps: the distance
            // to the goal alternates between d + 1 and d ≥ 1, never 0.
            let step = env.step(&[same[0] as f32]);
            assert_eq!(step.truncated, t == n, "step {t}");
            assert!(!step.terminated);
        }
    }

    #[test]
    fn bad_indices_are_clipped() {
        let mut env = BitFlip::new(4, 3).unwrap();
        let start = env.reset(Some(1));
        let flipped = |before: &GoalObs, after: &Step| {
            (0..4)
                .filter(|&i| before.observation[i] != after.obs.observation[i])
                .collect::<Vec<_>>()
        };
        let step = env.step(&[f32::NAN]);
        assert_eq!(flipped(&start, &step), vec![0]);
        let before = step.obs.clone();
        let step = env.step(&[17.0]);
        assert_eq!(flipped(&before, &step), vec![3]);
        let before = step.obs.clone();
        let step = env.step(&[-3.0]);
        assert_eq!(flipped(&before, &step), vec![0]);
        let before = step.obs.clone();
        let step = env.step(&[]);
        assert_eq!(flipped(&before, &step), vec![0]);
        assert!(BitFlip::new(0, 0).is_err());
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let mut env = BitFlip::new(30, 0).unwrap();
            let mut trajectory = vec![env.reset(Some(seed))];
            for t in 0..30 {
                trajectory.push(env.step(&[((t * 7) % 30) as f32]).obs);
            }
            trajectory
        };
        assert_eq!(run(11), run(11));
        assert_ne!(run(11), run(12));
    }

    #[test]
    fn batched_reward_is_exact_equality() {
        let reward = BitFlipReward { n: 3 };
        let achieved = [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let desired = [1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        let mut rewards = [9.0; 3];
        reward.compute_reward(&achieved, &desired, &mut rewards);
        assert_eq!(rewards, [0.0, -1.0, 0.0]);
        assert!(reward.is_success(&achieved[..3], &desired[..3]));
        let env = BitFlip::new(3, 0).unwrap();
        assert_eq!(env.goal_reward().unwrap().goal_dim(), 3);
    }
}
