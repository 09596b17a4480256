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
//! * [`bench`] — sampling throughput on Fetch-sized episodes for `cargo xtask bench`.
//!
//! Sampling appends to a caller-owned [`herd_core::Batch`] and does not allocate once the batch
//! has capacity, so several buffers can fill one batch.
//!
//! It depends only on `herd-core` and `rand`: never on a simulator, an environment or a learner.
//!
//! Limitations: no prioritised replay; single transitions of `D_good` / `D_best` are not
//! relabelled; episodes are stored as whole `Episode` values (one allocation per stored
//! episode), fine for Fetch-sized episodes but not tuned for very long ones.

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
