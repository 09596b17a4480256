//! # herd-envs — light environments without a physics engine
//!
//! This crate owns the small tasks that prove the learners before any robot exists, each an
//! implementation of [`herd_core::Env`]:
//!
//! * [`Pendulum`] — Gymnasium's Pendulum-v1, dynamics, reward and limits exactly (docs/light-envs.md).
//! * [`BitFlip`] — flip `n` bits to reach a goal; goal-conditioned with the batched
//!   [`BitFlipReward`] (HER's toy task: DQN fails from n ≈ 15, DQN + HER solves it).
//! * [`DrivingTrack`] — a 2-D stand-in for Zuo et al.'s TORCS testbed: kinematic bicycle car
//!   with a grip limit on a rounded-rectangle track, TORCS-like sensors (angle, 19 range
//!   finders, track position, speeds, yaw rate, wheel speeds), reward `V_x cos θ`; and
//!   [`HandCodedDriver`], the one-side, low-speed demonstrator.
//!
//! Every environment is seeded explicitly (`reset(Some(seed))` reproduces an episode bit for
//! bit), tolerates non-finite actions (documented per type, never a panic), fills its
//! [`herd_core::EnvSpec`] and exports its whole state ([`EnvState`]: generator, numbers,
//! steps) so that a stopped training run continues bit for bit. It depends only on `herd-core` and `rand`: no physics engine, no
//! learner, no buffer.
//!
//! Limitations: the driving track is kinematic (no tyre model, no other cars, one track
//! shape); its observation has 28 values (TORCS's 29 less speed Z and rpm, plus yaw rate).
//!
//! ## Quick start
//!
//! ```
//! use herd_core::{Env, GoalReward};
//! use herd_envs::{BitFlip, BitFlipReward, Pendulum};
//!
//! let mut pendulum = Pendulum::new(0);
//! let obs = pendulum.reset(Some(1));
//! assert_eq!(obs.observation.len(), 3); // cos θ, sin θ, θ'
//! let step = pendulum.step(&[2.0]);
//! assert!(step.reward <= 0.0 && !step.terminated);
//! assert_eq!(Pendulum::new(9).reset(Some(1)), obs); // the seed fixes the episode
//!
//! let mut bits = BitFlip::new(8, 0)?;
//! let start = bits.reset(Some(3));
//! let step = bits.step(&[0.0]); // flip bit 0
//! assert_ne!(step.obs.observation[0], start.observation[0]);
//! let reward = BitFlipReward { n: 8 };
//! let mut r = [0.0f32; 2];
//! let goal = start.desired_goal.repeat(2);
//! reward.compute_reward(&[goal[..8].to_vec(), start.observation.clone()].concat(), &goal, &mut r);
//! assert_eq!(r, [0.0, if start.observation == start.desired_goal { 0.0 } else { -1.0 }]);
//! # Ok::<(), herd_envs::EnvError>(())
//! ```

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

mod bit_flip;
pub mod driving;
mod error;
mod pendulum;
mod state;

pub use bit_flip::{BitFlip, BitFlipReward};
pub use driving::{CarState, DrivingConfig, DrivingTrack, HandCodedDriver, TrackGeometry};
pub use error::EnvError;
pub use pendulum::{Pendulum, angle_normalize};
pub use state::EnvState;
