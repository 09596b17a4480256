//! # herd-learner — actor-critic and DQN learners on faer matrices
//!
//! This crate owns the numerical learning core of herd, in `f32`:
//!
//! * [`Mlp`] — dense ReLU networks with a linear or `max_u · tanh` output, Xavier init, and
//!   hand-written backward passes (parameter and input gradients); [`MlpCache`] holds the
//!   preallocated activations so updates do not allocate.
//! * [`Adam`] and the running input [`Normalizer`] (reference semantics: std floor
//!   `norm_eps`, clip `±norm_clip`, mergeable sums).
//! * [`Ddpg`] — DDPG exactly as the HER reference updates it (target clip, action L2, polyak
//!   target update), with [`Td3Options`], Nair et al.'s [`BehaviourCloning`] loss and Q-filter,
//!   and Zuo et al.'s [`SupervisedCritic`] loss.
//! * [`Dqn`] — DQN with a target network and a double-DQN option, for discrete actions.
//! * [`TensorMap`] — every learner exports and imports its state as named tensors; file
//!   formats are the runner's business.
//!
//! Batches are the row-major [`herd_core::Batch`]; internally a batch is a column-major
//! `rows × features` matrix so that narrow outputs stay fast. Parallelism is explicit: with
//! `threads = n` a DDPG update splits its batch into up to `n` shards of rows, one per rayon
//! thread of the caller's pool, and sums their gradients in a fixed order (the same bits for
//! a given thread count); DQN's `threads` selects faer's `Par::rayon(n)`.
//!
//! Cargo features: `rayon` (default: thread parallelism; without it every thread count runs
//! its shards one after the other, with the same result, and neither rayon nor faer's rayon
//! support is built), `bench` (the `bench` module, the update benchmark of
//! `cargo xtask bench`), `serde` (`Serialize` / `Deserialize` on [`DdpgConfig`],
//! [`NormSettings`], [`Td3Options`], [`BehaviourCloning`], [`SupervisedCritic`], [`DqnConfig`]
//! and [`TdLoss`]).
//!
//! It depends only on herd-core (never on buffers, environments or the simulator) and knows
//! no file format. Limitations: dense layers only; one process (no MPI-style gradient
//! averaging — the normaliser's sums can still be merged).
//!
//! ## Quick start
//!
//! ```
//! use herd_core::Batch;
//! use herd_learner::{Ddpg, DdpgConfig};
//!
//! // A one-step task: reward -(a - 0.5)², every row terminal. The actor should learn a ≈ 0.5.
//! let mut config = DdpgConfig::reference(2, 0, 1, 1);
//! (config.hidden, config.action_l2, config.target_clip) = (vec![32, 32], 0.0, None);
//! config.norm.enabled = false;
//! let mut ddpg = Ddpg::new(config)?;
//! let mut batch = Batch::with_capacity(2, 0, 1, 64);
//! for i in 0..64 {
//!     let a = -1.0 + 2.0 * i as f32 / 63.0;
//!     batch.observations.extend([0.3, -0.2]);
//!     batch.next_observations.extend([0.3, -0.2]);
//!     batch.actions.push(a);
//!     batch.rewards.push(-(a - 0.5) * (a - 0.5));
//!     batch.terminated.push(1.0);
//!     batch.is_demo.push(false);
//! }
//! for _ in 0..400 {
//!     let stats = ddpg.update(&batch, false)?;
//!     assert!(stats.critic_loss.is_finite());
//!     ddpg.update_target();
//! }
//! let mut action = [0.0f32];
//! ddpg.act(&[0.3, -0.2], &[], 1, &mut action, None);
//! assert!((action[0] - 0.5).abs() < 0.15, "learned action {}", action[0]);
//! // The whole state travels as named tensors (weights, optimiser moments, normalisers).
//! let state = ddpg.export_tensors();
//! assert!(!state.is_empty());
//! # Ok::<(), herd_learner::LearnerError>(())
//! ```

#![warn(missing_docs)]

mod adam;
#[cfg(feature = "bench")]
pub mod bench;
pub mod ddpg;
pub mod dqn;
mod error;
mod kernels;
mod mlp;
mod normalizer;
mod sync;
mod tensors;

pub use adam::Adam;
pub use ddpg::{
    BehaviourCloning, Ddpg, DdpgConfig, NormSettings, SupervisedCritic, Td3Options, UpdateStats,
};
pub use dqn::{Dqn, DqnConfig, DqnStats, TdLoss};
pub use error::LearnerError;
pub use mlp::{InputGrad, Mlp, MlpCache, OutputActivation, RowSplit};
pub use normalizer::{Normalizer, NormalizerStats};
pub use sync::{GradientSync, LocalSync};
pub use tensors::{Tensor, TensorData, TensorMap};
