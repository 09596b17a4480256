//! # herd-buffers — experience replay
//!
//! This crate owns where transitions live between collection and update, and how a training
//! batch is drawn from them:
//!
//! * [`ReplayBuffer`] — an episode ring buffer sized in transitions (oldest episodes dropped
//!   when full, variable episode lengths), sampled uniformly over transitions with hindsight
//!   relabelling ([`HerConfig`], [`GoalStrategy`]: `future`, `final`, `episode`, `none`) and
//!   rewards recomputed through [`herd_core::GoalReward`]. The exact convention is written on
//!   [`ReplayBuffer`] and pinned by unit tests.
//! * A demonstration buffer (Nair et al.) is a second `ReplayBuffer`: [`demo_buffer_from`].
//! * [`IntegratedReplay`] — Zuo et al.'s `D_replay`, `D_demo`, `D_good` (by reward threshold)
//!   and `D_best` (best transition per episode) with the switch rule and [`MixProportions`].
//! * [`BatchSource`] — the composition of a run's batches in one type (own replay; own
//!   replay + demo rows; integrated replay), with [`relabelled_transitions`], the normaliser
//!   feed of new episodes.
//! * `bench` (feature `bench`) — sampling throughput on Fetch-sized episodes for `cargo xtask bench`.
//! * Feature `serde` — `Serialize` / `Deserialize` on the settings ([`HerConfig`],
//!   [`GoalStrategy`], [`MixProportions`], [`IntegratedConfig`]): a missing key takes its
//!   `Default`, an unknown key is refused.
//!
//! Sampling appends to a caller-owned [`herd_core::Batch`] and does not allocate once the batch
//! has capacity, so several buffers can fill one batch.
//!
//! It depends only on `herd-core` and `rand`: never on a simulator, an environment or a learner.
//!
//! Limitations: no prioritised replay; single transitions of `D_good` / `D_best` are not
//! relabelled; episodes are stored as whole `Episode` values (one allocation per stored
//! episode), fine for Fetch-sized episodes but not tuned for very long ones.
//!
//! ## Quick start
//!
//! ```
//! use herd_buffers::{GoalStrategy, HerConfig, ReplayBuffer};
//! use herd_core::{Batch, Episode, GoalReward};
//! use rand::SeedableRng;
//!
//! /// 0 when the 1-d achieved goal is within 0.05 of the desired one, else -1.
//! struct Near;
//! impl GoalReward for Near {
//!     fn goal_dim(&self) -> usize { 1 }
//!     fn compute_reward(&self, achieved: &[f32], desired: &[f32], rewards: &mut [f32]) {
//!         for ((a, d), r) in achieved.iter().zip(desired).zip(rewards) {
//!             *r = if (a - d).abs() < 0.05 { 0.0 } else { -1.0 };
//!         }
//!     }
//!     fn is_success(&self, achieved: &[f32], desired: &[f32]) -> bool {
//!         (achieved[0] - desired[0]).abs() < 0.05
//!     }
//! }
//!
//! // One failed episode: the state (= achieved goal) walks 0.0 -> 0.4, the goal was 1.0.
//! let states = [0.0f32, 0.1, 0.2, 0.3, 0.4];
//! let episode = Episode {
//!     observation_dim: 1, goal_dim: 1, action_dim: 1,
//!     observations: states.to_vec(), achieved_goals: states.to_vec(),
//!     desired_goals: vec![1.0; 4], actions: vec![0.1; 4], rewards: vec![-1.0; 4],
//!     terminated: vec![false; 4], is_success: vec![false; 4], truncated: true, is_demo: false,
//! };
//! let mut buffer = ReplayBuffer::new(1_000, 1, 1, 1)?;
//! buffer.store_episode(episode)?;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let her = HerConfig { strategy: GoalStrategy::Future, replay_k: 4.0, ..HerConfig::default() };
//! let mut batch = Batch::with_capacity(1, 1, 1, 256);
//! buffer.sample(&mut rng, 256, &her, Some(&Near), false, &mut batch)?;
//! assert_eq!(batch.rewards.len(), 256);
//! // Without relabelling every row would say -1; about 0.8 of the rows get a later achieved goal
//! // as their goal, and those relabelled to the very next state are successes.
//! let successes = batch.rewards.iter().filter(|&&r| r == 0.0).count();
//! assert!(successes > 20, "{successes} of 256 rows relabelled to a success");
//! # Ok::<(), herd_buffers::BufferError>(())
//! ```

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

#[cfg(feature = "bench")]
pub mod bench;
mod error;
mod her;
mod integrated;
mod replay;
mod source;
mod transition_ring;

pub use error::BufferError;
pub use her::{GoalStrategy, HerConfig};
pub use integrated::{GoodSource, IntegratedConfig, IntegratedReplay, MixProportions, MixRows};
pub use replay::{ReplayBuffer, demo_buffer_from};
pub use source::{BatchSource, relabelled_transitions};
pub use transition_ring::{RingState, TransitionRing};
