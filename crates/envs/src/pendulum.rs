use std::f64::consts::PI;

use herd_core::{ActionSpace, Env, EnvSpec, GoalObs, Info, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::EnvError;
use crate::state::{EnvState, check_values};

/// Gravity, m/s² (Gymnasium's default `g = 10`).
pub const GRAVITY: f64 = 10.0;
/// Pendulum mass, kg.
pub const MASS: f64 = 1.0;
/// Pendulum length, m.
pub const LENGTH: f64 = 1.0;
/// Step time, s.
pub const DT: f64 = 0.05;
/// Angular speed limit, rad/s.
pub const MAX_SPEED: f64 = 8.0;
/// Torque limit, N m.
pub const MAX_TORQUE: f32 = 2.0;
/// Time limit of Pendulum-v1, steps.
pub const MAX_EPISODE_STEPS: usize = 200;

/// Gymnasium's Pendulum-v1: swing a pendulum up and hold it upright.
///
/// State `(theta, theta_dot)` in f64, `theta = 0` upright. One step with torque `u` clipped to
/// `±2`:
///
/// ```text
/// reward    = -(angle_normalize(theta)² + 0.1 theta_dot² + 0.001 u²)   (state before the step)
/// theta_dot = clip(theta_dot + (3 g / (2 l) sin theta + 3 / (m l²) u) dt, ±8)
/// theta     = theta + theta_dot dt                                       (new theta_dot)
/// ```
///
/// Observation `(cos theta, sin theta, theta_dot)` as f32, no goals. Episodes start at
/// `theta ~ U[-π, π)`, `theta_dot ~ U[-1, 1)`, are never `terminated` and are `truncated` at
/// 200 steps. A non-finite torque is treated as 0; only the first action element is read (a
/// missing one is 0).
#[derive(Debug, Clone)]
pub struct Pendulum {
    spec: EnvSpec,
    rng: ChaCha8Rng,
    theta: f64,
    theta_dot: f64,
    steps: usize,
}

/// Wraps an angle into `[-π, π)`, as Gymnasium's `angle_normalize`.
pub fn angle_normalize(angle: f64) -> f64 {
    (angle + PI).rem_euclid(2.0 * PI) - PI
}

impl Pendulum {
    /// A pendulum whose generator is seeded with `seed` (used by `reset(None)`).
    pub fn new(seed: u64) -> Self {
        Pendulum {
            spec: EnvSpec {
                name: "pendulum".into(),
                observation_dim: 3,
                goal_dim: 0,
                action: ActionSpace::Continuous {
                    dim: 1,
                    max_u: MAX_TORQUE,
                },
                max_episode_steps: MAX_EPISODE_STEPS,
            },
            rng: ChaCha8Rng::seed_from_u64(seed),
            theta: 0.0,
            theta_dot: 0.0,
            steps: 0,
        }
    }

    /// The state `(theta, theta_dot)`.
    pub fn state(&self) -> (f64, f64) {
        (self.theta, self.theta_dot)
    }

    /// Puts the pendulum in a state (for tests and resets to recorded states); restarts the
    /// step count. Returns the observation of that state.
    pub fn set_state(&mut self, theta: f64, theta_dot: f64) -> GoalObs {
        self.theta = theta;
        self.theta_dot = theta_dot;
        self.steps = 0;
        self.observe()
    }

    /// The whole state: generator, values `[theta, theta_dot]`, steps.
    pub fn export_state(&self) -> EnvState {
        EnvState {
            rng: self.rng.clone(),
            values: vec![self.theta, self.theta_dot],
            steps: self.steps,
        }
    }

    /// Restores a state of [`Pendulum::export_state`] (finite values, `steps` within the
    /// episode limit).
    pub fn import_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        check_values("pendulum", state, 2)?;
        if state.steps > MAX_EPISODE_STEPS {
            return Err(EnvError::InvalidState {
                env: "pendulum",
                reason: format!(
                    "steps {} exceed the episode limit {MAX_EPISODE_STEPS}",
                    state.steps
                ),
            });
        }
        self.rng = state.rng.clone();
        self.theta = state.values[0];
        self.theta_dot = state.values[1];
        self.steps = state.steps;
        Ok(())
    }

    fn observe(&self) -> GoalObs {
        GoalObs {
            observation: vec![
                self.theta.cos() as f32,
                self.theta.sin() as f32,
                self.theta_dot as f32,
            ],
            achieved_goal: Vec::new(),
            desired_goal: Vec::new(),
        }
    }
}

impl Env for Pendulum {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> GoalObs {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let theta = self.rng.random_range(-PI..PI);
        let theta_dot = self.rng.random_range(-1.0..1.0);
        self.set_state(theta, theta_dot)
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let torque = action
            .first()
            .copied()
            .filter(|u| u.is_finite())
            .unwrap_or(0.0);
        let torque = f64::from(torque.clamp(-MAX_TORQUE, MAX_TORQUE));
        let cost = angle_normalize(self.theta).powi(2)
            + 0.1 * self.theta_dot.powi(2)
            + 0.001 * torque.powi(2);
        let angular_acceleration = 3.0 * GRAVITY / (2.0 * LENGTH) * self.theta.sin()
            + 3.0 / (MASS * LENGTH * LENGTH) * torque;
        self.theta_dot = (self.theta_dot + angular_acceleration * DT).clamp(-MAX_SPEED, MAX_SPEED);
        self.theta += self.theta_dot * DT;
        self.steps += 1;
        Step {
            obs: self.observe(),
            reward: -cost as f32,
            terminated: false,
            truncated: self.steps >= MAX_EPISODE_STEPS,
            info: Info::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden numbers from the Pendulum-v1 formulas in plain Python (float64):
    ///
    /// ```python
    /// import math
    /// th, thd = 1.0, 0.5
    /// norm = lambda x: ((x + math.pi) % (2 * math.pi)) - math.pi
    /// for u in [1.0, 3.0, -0.5]:
    ///     u = max(-2, min(2, u))
    ///     cost = norm(th)**2 + 0.1 * thd**2 + 0.001 * u * u
    ///     thd = max(-8, min(8, thd + (3 * 10 / 2 * math.sin(th) + 3.0 * u) * 0.05))
    ///     th = th + thd * 0.05
    ///     print(-cost, math.cos(th), math.sin(th), thd)
    /// ```
    #[test]
    fn matches_gymnasium_step_by_step() {
        let golden = [
            (
                -1.0259999999999998,
                0.48533052923081726,
                0.8743307597222775,
                1.2811032386059225,
            ),
            (
                -1.3003359384271678,
                0.3847145944659437,
                0.9230355793819134,
                2.2368513083976307,
            ),
            (
                -1.8833358427753313,
                0.2495274126891128,
                0.9683677350659083,
                2.8541279929340657,
            ),
        ];
        let mut env = Pendulum::new(0);
        env.set_state(1.0, 0.5);
        for (torque, (reward, cos, sin, theta_dot)) in [1.0f32, 3.0, -0.5].into_iter().zip(golden) {
            let step = env.step(&[torque]);
            assert!(
                (f64::from(step.reward) - reward).abs() < 1e-6,
                "{} vs {reward}",
                step.reward
            );
            for (found, expected) in step.obs.observation.iter().zip([cos, sin, theta_dot]) {
                assert!(
                    (f64::from(*found) - expected).abs() < 1e-6,
                    "{found} vs {expected}"
                );
            }
            assert!(!step.terminated && !step.truncated);
        }
    }

    #[test]
    fn reward_wraps_the_angle_and_speed_is_clipped() {
        let mut env = Pendulum::new(0);
        env.set_state(4.0, -7.9);
        let step = env.step(&[-5.0]);
        // angle_normalize(4) = 4 - 2π; the torque counts clipped to -2.
        let expected = -((4.0 - 2.0 * PI).powi(2) + 0.1 * 7.9f64.powi(2) + 0.001 * 4.0);
        assert!((f64::from(step.reward) - expected).abs() < 1e-5);
        // -7.9 + (15 sin 4 - 6) 0.05 = -8.77 is clipped to -8.
        assert_eq!(env.state().1, -MAX_SPEED);
        assert!((env.state().0 - (4.0 - 8.0 * DT)).abs() < 1e-12);
        assert_eq!(angle_normalize(PI), -PI);
        assert!((angle_normalize(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn truncates_at_200_steps_and_never_terminates() {
        let mut env = Pendulum::new(3);
        let first = env.reset(None);
        let (theta, theta_dot) = env.state();
        assert!((-PI..PI).contains(&theta) && (-1.0..1.0).contains(&theta_dot));
        assert_eq!(first.observation.len(), env.spec().observation_dim);
        for t in 1..=MAX_EPISODE_STEPS {
            let step = env.step(&[0.3]);
            assert!(!step.terminated);
            assert_eq!(step.truncated, t == MAX_EPISODE_STEPS, "step {t}");
        }
    }

    #[test]
    fn same_seed_same_trajectory_and_nan_is_zero_torque() {
        let run = |seed| {
            let mut env = Pendulum::new(99);
            let mut trajectory = vec![env.reset(Some(seed)).observation];
            for t in 0..50 {
                trajectory.push(env.step(&[(t as f32 * 0.37).sin() * 2.0]).obs.observation);
            }
            trajectory
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));

        let mut nan = Pendulum::new(0);
        let mut zero = Pendulum::new(0);
        nan.set_state(0.7, 0.1);
        zero.set_state(0.7, 0.1);
        assert_eq!(nan.step(&[f32::NAN]), zero.step(&[0.0]));
        assert_eq!(nan.step(&[]), zero.step(&[0.0]));
    }
}
