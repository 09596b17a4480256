//! # herd-envs — light environments without a physics engine
//!
//! This crate owns the small tasks that prove the learners before any robot exists, each an
//! implementation of [`herd_core::Env`]:
//!
//! * [`Pendulum`] — Gymnasium's Pendulum-v1, dynamics, reward and limits exactly (seed 002).
//! * [`BitFlip`] — flip `n` bits to reach a goal; goal-conditioned with the batched
//!   [`BitFlipReward`] (HER's toy task: DQN fails from n ≈ 15, DQN + HER solves it).
//! * [`DrivingTrack`] — a 2-D stand-in for Zuo et al.'s TORCS testbed: kinematic bicycle car
//!   with a grip limit on a rounded-rectangle track, TORCS-like sensors (angle, 19 range
//!   finders, track position, speeds, yaw rate, wheel speeds), reward `V_x cos θ`; and
//!   [`HandCodedDriver`], the one-side, low-speed demonstrator.
//!
//! Every environment is seeded explicitly (`reset(Some(seed))` reproduces an episode bit for
//! bit), tolerates non-finite actions (documented per type, never a panic) and fills its
//! [`herd_core::EnvSpec`]. It depends only on `herd-core` and `rand`: no physics engine, no
//! learner, no buffer.
//!
//! Limitations: the driving track is kinematic (no tyre model, no other cars, one track
//! shape); its observation has 28 values (TORCS's 29 less speed Z and rpm, plus yaw rate).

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
