//! # herd-core — the shared vocabulary
//!
//! This crate owns the words every other herd crate speaks, and nothing else:
//!
//! * [`GoalObs`] — a goal-conditioned observation (`observation`, `achieved_goal`,
//!   `desired_goal`), as in Gymnasium-Robotics. Tasks without goals use empty goal vectors.
//! * [`Step`] and [`Info`] — the result of one environment step, with `terminated` and
//!   `truncated` kept apart (only `terminated` stops bootstrapping) and `is_success` in the info.
//! * [`EnvSpec`] and [`ActionSpace`] — dimensions and action bounds of an environment.
//! * [`Episode`] — one stored episode in the layout of the HER reference (`T + 1` observations
//!   and achieved goals, `T` desired goals, actions and rewards).
//! * [`Batch`] — a training batch, row-major, with a per-row demo mask.
//! * The traits [`Env`], [`Policy`] and [`GoalReward`] (a batched `compute_reward`).
//!
//! It must not depend on any other herd crate nor on heavy libraries (no maths, physics or
//! file-format crates): buffers, learners, simulators and runners all build on it.
//!
//! Limitations: observations are `f32` vectors; a discrete action is carried as a one-element
//! action slice holding the index as `f32` (see [`ActionSpace::Discrete`]).
//!
//! ## Quick start
//!
//! ```
//! use herd_core::{ActionSpace, Env, EnvSpec, Episode, GoalObs, Info, Policy, Step};
//!
//! /// A 1-d walk toward a goal at 1.0; the action is the step length.
//! struct Walk { x: f32, t: usize, spec: EnvSpec }
//! impl Walk {
//!     fn obs(&self) -> GoalObs {
//!         GoalObs { observation: vec![self.x], achieved_goal: vec![self.x], desired_goal: vec![1.0] }
//!     }
//! }
//! impl Env for Walk {
//!     fn spec(&self) -> &EnvSpec { &self.spec }
//!     fn reset(&mut self, _seed: Option<u64>) -> GoalObs { self.x = 0.0; self.t = 0; self.obs() }
//!     fn step(&mut self, action: &[f32]) -> Step {
//!         self.x += action[0].clamp(-0.25, 0.25);
//!         self.t += 1;
//!         let success = (self.x - 1.0).abs() < 0.05;
//!         Step {
//!             obs: self.obs(),
//!             reward: if success { 0.0 } else { -1.0 },
//!             terminated: false,
//!             truncated: self.t == self.spec.max_episode_steps,
//!             info: Info { is_success: success, ..Info::default() },
//!         }
//!     }
//! }
//! /// Steps toward the desired goal.
//! struct Toward;
//! impl Policy for Toward {
//!     fn act(&mut self, obs: &GoalObs, action: &mut [f32]) {
//!         action[0] = obs.desired_goal[0] - obs.observation[0];
//!     }
//! }
//!
//! let spec = EnvSpec {
//!     name: "walk".into(), observation_dim: 1, goal_dim: 1,
//!     action: ActionSpace::Continuous { dim: 1, max_u: 0.25 }, max_episode_steps: 6,
//! };
//! let mut env = Walk { x: 0.0, t: 0, spec: spec.clone() };
//! let mut episode = Episode::start(&spec, &env.reset(Some(0)))?;
//! let (mut policy, mut action) = (Toward, [0.0f32]);
//! let mut obs = env.obs();
//! loop {
//!     policy.act(&obs, &mut action);
//!     let step = env.step(&action);
//!     episode.push(&obs.desired_goal, &action, &step)?;
//!     obs = step.obs.clone();
//!     if step.done() { break; }
//! }
//! assert_eq!(episode.len(), 6);
//! assert!(episode.success()); // at the goal after four steps, and still there at the end
//! assert_eq!(episode.episode_return(), -3.0);
//! # Ok::<(), herd_core::CoreError>(())
//! ```

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

mod batch;
mod env;
mod episode;
mod error;
mod obs;

pub use batch::Batch;
pub use env::{ActionSpace, Env, EnvSpec, GoalReward, Policy, RewardKind};
pub use episode::Episode;
pub use error::CoreError;
pub use obs::{GoalObs, Info, Step};
