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
