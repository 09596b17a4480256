//! DDPG as the HER reference implements it (docs/ddpg-her.md), with the options of the papers
//! herd reproduces: TD3 (twin critics, target smoothing, delayed actor), Nair et al.'s
//! behaviour-cloning loss and Q-filter, and Zuo et al.'s supervised margin loss on the critic.
//!
//! One update, top to bottom ([`Ddpg::update`]):
//! 1. normalise `[observation, desired_goal]` and `[next_observation, desired_goal]`;
//! 2. target `y = r + γ (1 − terminated) Q'(s', π'(s'))`, clipped to `target_clip`;
//! 3. critic loss `mean (Q(s, a) − y)²` (+ `λ · J_sup` on demo rows, Zuo et al.);
//! 4. actor loss `λ1 (−mean Q(s, π(s)) + action_l2 · mean (π / max_u)²) + λ2 · L_BC`;
//! 5. Adam on both, with both gradients computed from the same (pre-update) parameters, as
//!    the reference computes them in one graph evaluation.
//!
//! The target networks move only when the caller runs [`Ddpg::update_target`] (once per
//! cycle in the reference loop).

use faer::Par;
use herd_core::Batch;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::mlp::{InputGrad, RowSplit};
use crate::sync::{GradientSync, LocalSync};
use crate::tensors::{self, TensorMap};
use crate::{Adam, LearnerError, Mlp, MlpCache, Normalizer, OutputActivation};

/// Input normalisation settings (reference values in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct NormSettings {
    /// Std floor [0.01].
    pub norm_eps: f32,
    /// Clip after normalising \[5\].
    pub norm_clip: f32,
    /// Clip of raw inputs \[200\].
    pub clip_raw: f32,
    /// Normalise at all [true]; false only clips raw inputs.
    pub enabled: bool,
}

impl Default for NormSettings {
    fn default() -> Self {
        NormSettings {
            norm_eps: 0.01,
            norm_clip: 5.0,
            clip_raw: 200.0,
            enabled: true,
        }
    }
}

/// TD3 (Fujimoto et al.): twin critics, target policy smoothing, delayed actor updates.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Td3Options {
    /// Std of the target smoothing noise, as a fraction of `max_u` [0.2].
    pub policy_noise: f32,
    /// Clip of the smoothing noise, as a fraction of `max_u` [0.5].
    pub noise_clip: f32,
    /// The actor is updated every `policy_delay` critic updates \[2\].
    pub policy_delay: u32,
}

impl Default for Td3Options {
    fn default() -> Self {
        Td3Options {
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_delay: 2,
        }
    }
}

/// Nair et al.'s behaviour-cloning loss on demo rows. The default is the paper's weights with
/// the Q-filter on (docs/nair.md).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct BehaviourCloning {
    /// Weight of the RL actor loss [0.001].
    pub lambda1: f32,
    /// Weight of `L_BC = Σ ||π(s_i) − a_i||²` over demo rows [0.0078 ≈ 1/N_D].
    pub lambda2: f32,
    /// Keep a demo row only where `Q(s_i, a_i) > Q(s_i, π(s_i))` [true].
    pub q_filter: bool,
}

impl Default for BehaviourCloning {
    fn default() -> Self {
        BehaviourCloning {
            lambda1: 0.001,
            lambda2: 0.0078,
            q_filter: true,
        }
    }
}

/// Zuo et al.'s supervised critic loss on demo rows:
/// `J_sup = mean (Q_sup − Q(s_E, a_E))²`, `Q_sup = H(a_E, μ(s_E)) + Q'(s_E, μ(s_E))`, with
/// `H = 0` when `||μ(s_E) − a_E|| < epsilon` and `margin` otherwise. `Q_sup` is a fixed
/// target (no gradient flows through it), like the TD target, and like it is read from the
/// target critic `Q'`: with the online critic (the paper's `Q`), which generalises from
/// `a_E` to the nearby `μ(s_E)`, every update raised `Q(s_E, a_E)` by about the margin and
/// the target with it, and `J_sup` diverged (1e6 within 4 epochs on the driving track).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SupervisedCritic {
    /// Distance (in action units) below which the actor agrees with the demonstrator [0.1].
    pub epsilon: f32,
    /// Margin `H` added when it does not [0.5].
    pub margin: f32,
    /// Weight `λ` of `J_sup` in the critic loss [1.0].
    pub lambda: f32,
}

impl Default for SupervisedCritic {
    fn default() -> Self {
        SupervisedCritic {
            epsilon: 0.1,
            margin: 0.5,
            lambda: 1.0,
        }
    }
}

/// Settings of a DDPG learner.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DdpgConfig {
    /// Length of an observation.
    pub observation_dim: usize,
    /// Length of a goal (0 for a task without goals).
    pub goal_dim: usize,
    /// Length of an action.
    pub action_dim: usize,
    /// Hidden layer widths [256, 256, 256].
    pub hidden: Vec<usize>,
    /// Adam learning rate of the actor [0.001].
    pub actor_lr: f32,
    /// Adam learning rate of the critic [0.001].
    pub critic_lr: f32,
    /// Discount [1 − 1/T].
    pub gamma: f32,
    /// Target update `θ' ← polyak θ' + (1 − polyak) θ` [0.95].
    pub polyak: f32,
    /// Weight of `mean (π / max_u)²` in the actor loss [1.0].
    pub action_l2: f32,
    /// Clip of the critic target, `[−1/(1−γ), 0]` for the sparse goal tasks; `None` for none.
    pub target_clip: Option<(f32, f32)>,
    /// Action bound.
    pub max_u: f32,
    /// Input normaliser settings.
    pub norm: NormSettings,
    /// TD3's changes (twin critics, delayed actor, target smoothing); `None` for plain DDPG.
    pub td3: Option<Td3Options>,
    /// Nair et al.'s behaviour-cloning loss on demonstration rows; `None` for none.
    pub behaviour_cloning: Option<BehaviourCloning>,
    /// Zuo et al.'s supervised margin loss on the critic; `None` for none.
    pub supervised_critic: Option<SupervisedCritic>,
    /// Largest batch the preallocated workspace holds.
    pub batch_capacity: usize,
    /// Threads of the matrix products (1 = sequential).
    pub threads: usize,
    /// Seed of the initial weights and of the TD3 smoothing noise.
    pub seed: u64,
}

impl DdpgConfig {
    /// Reference hyperparameters for the given dimensions and episode length.
    pub fn reference(
        observation_dim: usize,
        goal_dim: usize,
        action_dim: usize,
        episode_steps: usize,
    ) -> Self {
        let gamma = 1.0 - 1.0 / episode_steps as f32;
        DdpgConfig {
            observation_dim,
            goal_dim,
            action_dim,
            hidden: vec![256, 256, 256],
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            gamma,
            polyak: 0.95,
            action_l2: 1.0,
            target_clip: Some((-1.0 / (1.0 - gamma), 0.0)),
            max_u: 1.0,
            norm: NormSettings::default(),
            td3: None,
            behaviour_cloning: None,
            supervised_critic: None,
            batch_capacity: 256,
            threads: 1,
            seed: 0,
        }
    }

    fn validate(&self) -> Result<(), LearnerError> {
        let bad = |field, reason: &str| {
            Err(LearnerError::InvalidConfig {
                field,
                reason: reason.to_string(),
            })
        };
        if !(0.0..1.0).contains(&self.gamma) {
            return bad("gamma", "must be in [0, 1)");
        }
        if !(0.0..=1.0).contains(&self.polyak) {
            return bad("polyak", "must be in [0, 1]");
        }
        if self.max_u.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return bad("max_u", "must be positive");
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden", "needs at least one layer, all widths positive");
        }
        if self.batch_capacity == 0 {
            return bad("batch_capacity", "must be positive");
        }
        if self.threads == 0 {
            return bad("threads", "must be at least 1");
        }
        if self.action_dim == 0 || self.observation_dim == 0 {
            return bad(
                "action_dim",
                "observation and action dimensions must be positive",
            );
        }
        Ok(())
    }
}

/// Figures of one update, for the logs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateStats {
    /// Mean squared TD error of the (first) critic.
    pub critic_loss: f32,
    /// `None` when TD3 delayed the actor this step.
    pub actor_loss: Option<f32>,
    /// `L_BC` over accepted demo rows (0 without demo rows).
    pub bc_loss: f32,
    /// Fraction of demo rows the Q-filter kept (`None` without demo rows or Q-filter).
    pub q_filter_accept: Option<f32>,
    /// `J_sup` (0 when inactive).
    pub supervised_loss: f32,
    /// Mean `Q(s, a)` over the batch.
    pub mean_q: f32,
}

/// One critic (`Q(s, a)`) with its target and optimiser (its caches and gradient live in the
/// workspace, so that the update can read the networks from two threads at once).
#[derive(Debug, Clone)]
struct Critic {
    net: Mlp,
    target: Mlp,
    adam: Adam,
}

/// Rows per shard below which the batch is not split between threads: with fewer, the
/// matrix products of a half batch run so far below the kernel's peak that one thread on the
/// whole batch is as fast (measured with `cargo xtask bench`, see `docs/speed.md`).
pub const MIN_SHARD_ROWS: usize = 64;

/// Rows per shard above which the batch is cut into more shards than threads, each thread
/// running its shards one after the other: the matrix products of a 256-row block keep their
/// operands in the core's caches and run faster per row than those of a 1,024-row block (on
/// one thread, 109 against 93 GFLOP/s; `docs/speed.md`). Whether a shard count is reached
/// by threads or by size, the result is the same up to float rounding.
pub const MAX_SHARD_ROWS: usize = 256;

/// Preallocated buffers of one shard of the update: a block of consecutive batch rows whose
/// forward and backward passes one thread computes, into its own gradient buffers.
#[derive(Debug, Clone)]
struct Shard {
    capacity: usize,
    /// First batch row and number of rows of the block (set before every update).
    row0: usize,
    rows: usize,
    /// `[norm(o), norm(g)]`, column-major `rows × input` (the actor input).
    x_s: Vec<f32>,
    /// The critics' input, two blocks stacked (column-major, column stride `2 · rows` when
    /// stacked, `rows` otherwise): rows `0..rows` are `[s, a / max_u]`, rows `rows..2 rows`
    /// `[s, π(s) / max_u]`, so that the first critic evaluates `Q(s, a)` (critic loss,
    /// Q-filter) and `Q(s, π(s))` (actor loss, Q-filter) in one pass.
    x_q: Vec<f32>,
    /// `[norm(o'), norm(g), π'(s') / max_u]`.
    x_next: Vec<f32>,
    target_q: Vec<f32>,
    /// Per critic: dL/dQ over the cached rows; the first critic's second block is
    /// dL/dQ(s, π(s)) of the actor loss.
    d_q: Vec<Vec<f32>>,
    d_pi: Vec<f32>,
    /// π(s), column-major (copied out of the actor cache for the losses).
    pi: Vec<f32>,
    dq_da: Vec<f32>,
    /// Per critic: forward on `x_q` (the first critic on both blocks).
    cache_q: Vec<MlpCache>,
    /// Per critic: target forward on `[s', π'(s')]`.
    cache_target: Vec<MlpCache>,
    actor_cache: MlpCache,
    actor_target_cache: MlpCache,
    /// Q'(s, π(s)) per row from the first target critic (Zuo's Q_sup), and its forward cache.
    q_pi_target: Vec<f32>,
    target_pi_cache: MlpCache,
    /// Per critic: gradient of the critic loss (after the update, the first shard's holds the
    /// sum over shards).
    critic_grads: Vec<Vec<f32>>,
    actor_grad: Vec<f32>,
    sums: ShardSums,
}

/// Per-shard sums of the loss terms, combined in shard order.
#[derive(Debug, Clone, Copy, Default)]
struct ShardSums {
    /// Per critic: `Σ (Q − y)²` and `Σ_demo (Q_sup − Q)²`.
    critic_sq: [f32; 2],
    supervised_sq: [f32; 2],
    /// `Σ Q(s, a)` of the first critic.
    q_sa: f32,
    actor: ActorSums,
}

impl Shard {
    fn new(actor: &Mlp, critics: &[Critic], capacity: usize, input: usize, act: usize) -> Self {
        let width = input + act;
        Shard {
            capacity,
            row0: 0,
            rows: 0,
            x_s: vec![0.0; capacity * input],
            x_q: vec![0.0; 2 * capacity * width],
            x_next: vec![0.0; capacity * width],
            target_q: vec![0.0; capacity],
            d_q: (0..critics.len())
                .map(|i| vec![0.0; if i == 0 { 2 * capacity } else { capacity }])
                .collect(),
            d_pi: vec![0.0; capacity * act],
            pi: vec![0.0; capacity * act],
            dq_da: vec![0.0; capacity * act],
            cache_q: critics
                .iter()
                .enumerate()
                .map(|(i, c)| c.net.cache(if i == 0 { 2 * capacity } else { capacity }))
                .collect(),
            cache_target: critics.iter().map(|c| c.target.cache(capacity)).collect(),
            actor_cache: actor.cache(capacity),
            actor_target_cache: actor.cache(capacity),
            q_pi_target: vec![0.0; capacity],
            target_pi_cache: critics[0].target.cache(capacity),
            critic_grads: critics
                .iter()
                .map(|c| vec![0.0; c.net.n_params()])
                .collect(),
            actor_grad: vec![0.0; actor.n_params()],
            sums: ShardSums::default(),
        }
    }
}

/// What every shard of one update reads.
struct UpdateInputs<'a> {
    config: &'a DdpgConfig,
    actor: &'a Mlp,
    actor_target: &'a Mlp,
    critics: &'a [Critic],
    obs_norm: &'a Normalizer,
    goal_norm: &'a Normalizer,
    batch: &'a Batch,
    /// TD3 smoothing noise, column-major `rows × action_dim` over the whole batch.
    noise: &'a [f32],
    rows: usize,
    n_demo: usize,
    actor_due: bool,
    supervised: Option<SupervisedCritic>,
}

/// A DDPG (or TD3) learner with its networks, optimisers, normalisers and workspace.
#[derive(Debug, Clone)]
pub struct Ddpg {
    config: DdpgConfig,
    actor: Mlp,
    actor_target: Mlp,
    actor_adam: Adam,
    critics: Vec<Critic>,
    obs_norm: Normalizer,
    goal_norm: Normalizer,
    /// The shards of the largest batch (see [`Ddpg::shards_for`]), each sized for the most
    /// rows it receives at any batch size up to the capacity.
    shards: Vec<Shard>,
    /// TD3 smoothing noise of the current update.
    noise: Vec<f32>,
    min_shard_rows: usize,
    max_shard_rows: usize,
    act_ws: ActWorkspace,
    rng: ChaCha8Rng,
    updates: u64,
}

#[derive(Debug, Clone)]
struct ActWorkspace {
    x: Vec<f32>,
    actor_cache: MlpCache,
    critic_cache: MlpCache,
    capacity: usize,
}

impl Ddpg {
    /// A learner with freshly initialised networks (seeded by `config.seed`); fails on an invalid config.
    pub fn new(config: DdpgConfig) -> Result<Self, LearnerError> {
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let input = config.observation_dim + config.goal_dim;
        let mut actor_sizes = vec![input];
        actor_sizes.extend(&config.hidden);
        actor_sizes.push(config.action_dim);
        let mut critic_sizes = vec![input + config.action_dim];
        critic_sizes.extend(&config.hidden);
        critic_sizes.push(1);
        let actor = Mlp::new(
            &actor_sizes,
            OutputActivation::Tanh {
                scale: config.max_u,
            },
            &mut rng,
        );
        let cap = config.batch_capacity;
        let n_critics = if config.td3.is_some() { 2 } else { 1 };
        let critics = (0..n_critics)
            .map(|_| {
                let net = Mlp::new(&critic_sizes, OutputActivation::Linear, &mut rng);
                Critic {
                    target: net.clone(),
                    adam: Adam::new(net.n_params(), config.critic_lr),
                    net,
                }
            })
            .collect::<Vec<_>>();
        let critic_width = input + config.action_dim;
        let act_cap = 16;
        let act_ws = ActWorkspace {
            x: vec![0.0; act_cap * critic_width],
            actor_cache: actor.cache(act_cap),
            critic_cache: critics[0].net.cache(act_cap),
            capacity: act_cap,
        };

        let mut ddpg = Ddpg {
            actor_target: actor.clone(),
            actor_adam: Adam::new(actor.n_params(), config.actor_lr),
            actor,
            critics,
            obs_norm: Normalizer::from_settings(config.observation_dim, &config.norm),
            goal_norm: Normalizer::from_settings(config.goal_dim, &config.norm),
            shards: Vec::new(),
            noise: vec![
                0.0;
                if config.td3.is_some() {
                    cap * config.action_dim
                } else {
                    0
                }
            ],
            min_shard_rows: MIN_SHARD_ROWS,
            max_shard_rows: MAX_SHARD_ROWS,
            act_ws,
            rng,
            updates: 0,
            config,
        };
        ddpg.allocate_shards();
        Ok(ddpg)
    }

    /// Allocates the shards' buffers for every batch size up to the capacity: as many shards
    /// as the capacity is split into, each sized for the most rows [`Ddpg::shards_for`] ever
    /// gives it.
    fn allocate_shards(&mut self) {
        let cap = self.config.batch_capacity;
        let mut capacity = vec![0usize; self.shards_for(cap)];
        for rows in 1..=cap {
            let k = self.shards_for(rows);
            let (base, extra) = (rows / k, rows % k);
            for (i, c) in capacity.iter_mut().take(k).enumerate() {
                *c = (*c).max(base + usize::from(i < extra));
            }
        }
        let input = self.config.observation_dim + self.config.goal_dim;
        self.shards = capacity
            .into_iter()
            .map(|c| Shard::new(&self.actor, &self.critics, c, input, self.config.action_dim))
            .collect();
    }

    /// The settings the learner was built with.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }
    /// The actor network.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }
    /// The (first) critic network.
    pub fn critic(&self) -> &Mlp {
        &self.critics[0].net
    }
    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }
    /// Both normalisers at once (observation, goal).
    pub fn normalizers_mut(&mut self) -> (&mut Normalizer, &mut Normalizer) {
        (&mut self.obs_norm, &mut self.goal_norm)
    }
    /// The observation normaliser, mutably (to feed it new data).
    pub fn obs_normalizer_mut(&mut self) -> &mut Normalizer {
        &mut self.obs_norm
    }
    /// The goal normaliser, mutably.
    pub fn goal_normalizer_mut(&mut self) -> &mut Normalizer {
        &mut self.goal_norm
    }
    /// The observation normaliser.
    pub fn obs_normalizer(&self) -> &Normalizer {
        &self.obs_norm
    }
    /// The goal normaliser.
    pub fn goal_normalizer(&self) -> &Normalizer {
        &self.goal_norm
    }

    /// Floating-point operations of one update on `rows` rows (for the benchmark's GFLOP/s).
    pub fn flops_per_update(&self, rows: usize) -> f64 {
        let a = self.actor.macs_per_row() as f64;
        let c = self.critics[0].net.macs_per_row() as f64;
        let k = self.critics.len() as f64;
        // Target: actor' + k critic'. Critic loss: k × (forward + backward ≈ 2 forward).
        // Actor loss: actor forward, critic forward, critic input-gradient backward (≈ 1 forward),
        // actor backward (≈ 2 forwards). 2 flops per multiply-accumulate.
        2.0 * rows as f64 * (a + k * c + k * 3.0 * c + a + c + c + 2.0 * a)
    }

    fn check_batch(&self, batch: &Batch) -> Result<usize, LearnerError> {
        let c = &self.config;
        let rows = batch.len();
        if rows > c.batch_capacity {
            return Err(LearnerError::BatchTooLarge {
                rows,
                capacity: c.batch_capacity,
            });
        }
        let dims = [
            (
                "batch observation_dim",
                c.observation_dim,
                batch.observation_dim,
            ),
            ("batch goal_dim", c.goal_dim, batch.goal_dim),
            ("batch action_dim", c.action_dim, batch.action_dim),
        ];
        for (what, expected, found) in dims {
            if expected != found {
                return Err(LearnerError::Dimension {
                    what,
                    expected,
                    found,
                });
            }
        }
        Ok(rows)
    }

    /// Number of shards (blocks of consecutive rows) an update of `rows` rows is split into.
    /// Between threads: the configured thread count, as long as every shard keeps at least
    /// [`MIN_SHARD_ROWS`] rows. By size: enough shards that none exceeds [`MAX_SHARD_ROWS`]
    /// rows, rounded up to a multiple of the threads in use so that every thread gets as many.
    /// The count depends on `rows` and the thread count only, so the result is bit-identical
    /// from run to run.
    pub fn shards_for(&self, rows: usize) -> usize {
        let threads = self.config.threads.min(rows / self.min_shard_rows).max(1);
        let by_size = rows.div_ceil(self.max_shard_rows).max(1);
        by_size.div_ceil(threads) * threads
    }

    /// Changes the smallest shard from [`MIN_SHARD_ROWS`] (for benchmarks that measure where
    /// splitting starts to pay; any value gives the same result up to float rounding).
    /// Reallocates the shards, so it is not for the training loop.
    pub fn set_min_shard_rows(&mut self, rows: usize) {
        self.min_shard_rows = rows.max(1);
        self.allocate_shards();
    }

    /// Changes the largest shard from [`MAX_SHARD_ROWS`] (for benchmarks; any value gives the
    /// same result up to float rounding). Reallocates the shards.
    pub fn set_max_shard_rows(&mut self, rows: usize) {
        self.max_shard_rows = rows.max(1);
        self.allocate_shards();
    }

    /// Computes both losses and their gradients (left in the first shard's gradient buffers)
    /// without changing any parameter.
    ///
    /// The batch is split into [`Ddpg::shards_for`] blocks of consecutive rows; each block's
    /// forward and backward passes run on one thread (rayon::join), sequentially inside, into
    /// the block's own gradient buffers, which are then summed in block order. Every loss is
    /// a sum over rows divided by batch-wide counts, so the sum of the blocks' gradients is
    /// the whole batch's gradient: equal to the one-thread result up to float rounding, and
    /// bit-identical from run to run for a given thread count.
    fn losses_and_gradients(
        &mut self,
        batch: &Batch,
        supervised_active: bool,
    ) -> Result<(UpdateStats, bool), LearnerError> {
        let rows = self.check_batch(batch)?;
        let n_shards = self.shards_for(rows);
        let Ddpg {
            config: c,
            actor,
            actor_target,
            critics,
            obs_norm,
            goal_norm,
            shards,
            noise,
            rng,
            updates,
            ..
        } = self;
        let act = c.action_dim;
        if let Some(td3) = c.td3 {
            // Target policy smoothing noise, drawn for the whole batch in a fixed order (action
            // column by column) whatever the split.
            for v in &mut noise[..rows * act] {
                let n: f32 = StandardNormal.sample(rng);
                *v = (n * td3.policy_noise).clamp(-td3.noise_clip, td3.noise_clip) * c.max_u;
            }
        }
        let actor_due = match c.td3 {
            Some(td3) => *updates % td3.policy_delay.max(1) as u64 == 0,
            None => true,
        };
        let inputs = UpdateInputs {
            config: c,
            actor,
            actor_target,
            critics,
            obs_norm,
            goal_norm,
            batch,
            noise: &noise[..],
            rows,
            n_demo: batch.is_demo.iter().filter(|d| **d).count(),
            actor_due,
            supervised: if supervised_active {
                c.supervised_critic
            } else {
                None
            },
        };
        let shards = &mut shards[..n_shards];
        let (base, extra) = (rows / n_shards, rows % n_shards);
        let mut row0 = 0;
        for (i, shard) in shards.iter_mut().enumerate() {
            shard.row0 = row0;
            shard.rows = base + usize::from(i < extra);
            debug_assert!(shard.rows <= shard.capacity);
            row0 += shard.rows;
        }
        run_shards(shards, &inputs);

        // Sums in shard order: the critics' gradients on one thread, the actor's on another.
        let (first, rest) = shards.split_first_mut().expect("at least one shard");
        let mut sums = first.sums;
        for shard in rest.iter() {
            sums.add(&shard.sums);
        }
        if !rest.is_empty() {
            let (critic_grads, actor_grad) = (&mut first.critic_grads, &mut first.actor_grad);
            let rest = &*rest;
            join(
                || {
                    for shard in rest {
                        for (g, o) in critic_grads.iter_mut().zip(&shard.critic_grads) {
                            crate::kernels::add_assign(g, o);
                        }
                    }
                },
                || {
                    if actor_due {
                        for shard in rest {
                            crate::kernels::add_assign(actor_grad, &shard.actor_grad);
                        }
                    }
                },
            );
        }
        let n = rows as f32;
        let mut stats = UpdateStats {
            mean_q: sums.q_sa / n,
            ..UpdateStats::default()
        };
        for i in 0..critics.len() {
            let mut loss = sums.critic_sq[i] / n;
            if inputs.supervised.is_some() && inputs.n_demo > 0 {
                let j_sup = sums.supervised_sq[i] / inputs.n_demo as f32;
                loss += inputs.supervised.map_or(0.0, |s| s.lambda) * j_sup;
                if i == 0 {
                    stats.supervised_loss = j_sup;
                }
            }
            stats.critic_loss += loss;
        }
        if actor_due {
            let (lambda1, lambda2, q_filter) = actor_weights(c);
            let out = sums
                .actor
                .finish(lambda1, lambda2, c.action_l2, q_filter, rows, act);
            stats.actor_loss = Some(out.loss);
            stats.bc_loss = out.bc_loss;
            stats.q_filter_accept = out.q_filter_accept;
        }
        Ok((stats, actor_due))
    }

    /// Switches Nair et al.'s behaviour cloning (and Q-filter) on or off.
    pub fn set_behaviour_cloning(&mut self, bc: Option<BehaviourCloning>) {
        self.config.behaviour_cloning = bc;
    }

    /// Sets Zuo et al.'s supervised critic loss (active only in updates that ask for it).
    pub fn set_supervised_critic(&mut self, sup: Option<SupervisedCritic>) {
        self.config.supervised_critic = sup;
    }

    /// Computes the losses and gradients of an update without applying them (diagnostics and
    /// gradient checks); [`Ddpg::critic_gradient`] and [`Ddpg::actor_gradient`] read them.
    pub fn compute_gradients(
        &mut self,
        batch: &Batch,
        supervised_active: bool,
    ) -> Result<UpdateStats, LearnerError> {
        self.losses_and_gradients(batch, supervised_active)
            .map(|(stats, _)| stats)
    }

    /// Gradient of the last computed critic loss w.r.t. the first critic's parameters.
    pub fn critic_gradient(&self) -> &[f32] {
        &self.shards[0].critic_grads[0]
    }

    /// Gradient of the last computed actor loss w.r.t. the actor's parameters.
    pub fn actor_gradient(&self) -> &[f32] {
        &self.shards[0].actor_grad
    }

    /// Mutable actor (tests and checkpoint surgery).
    pub fn actor_mut(&mut self) -> &mut Mlp {
        &mut self.actor
    }

    /// Mutable first critic (tests and checkpoint surgery).
    pub fn critic_mut(&mut self) -> &mut Mlp {
        &mut self.critics[0].net
    }

    /// One gradient step on `batch`. `supervised_active` switches Zuo et al.'s critic loss on
    /// (the caller turns it off after the first `xi` episodes). On a non-finite loss or
    /// gradient nothing changes and an error is returned.
    pub fn update(
        &mut self,
        batch: &Batch,
        supervised_active: bool,
    ) -> Result<UpdateStats, LearnerError> {
        self.update_synced(batch, supervised_active, &mut LocalSync)
    }

    /// [`Ddpg::update`] with the gradients passed through `sync` (averaged over workers)
    /// before the finiteness checks and the Adam steps: each critic's gradient in order, then
    /// the actor's when it is due.
    pub fn update_synced(
        &mut self,
        batch: &Batch,
        supervised_active: bool,
        sync: &mut dyn GradientSync,
    ) -> Result<UpdateStats, LearnerError> {
        let (stats, actor_due) = self.losses_and_gradients(batch, supervised_active)?;
        let grads = &mut self.shards[0];
        for grad in &mut grads.critic_grads {
            sync.average(grad);
        }
        if actor_due {
            sync.average(&mut grads.actor_grad);
        }
        let grads = &self.shards[0];
        let update = self.updates;
        let finite = |what, ok: bool| {
            if ok {
                Ok(())
            } else {
                Err(LearnerError::NonFinite { what, update })
            }
        };
        finite("critic loss", stats.critic_loss.is_finite())?;
        for grad in &grads.critic_grads {
            finite("critic gradient", all_finite(grad))?;
        }
        if actor_due {
            finite("actor loss", stats.actor_loss.is_some_and(f32::is_finite))?;
            finite("actor gradient", all_finite(&grads.actor_grad))?;
        }
        // The critics' Adam steps and the actor's on two threads when the update was split
        // (element-wise, so the result does not depend on it).
        let split = self.shards_for(batch.len()) > 1;
        let (critics, actor, actor_adam) =
            (&mut self.critics, &mut self.actor, &mut self.actor_adam);
        let mut step_critics = move || {
            for (critic, grad) in critics.iter_mut().zip(&grads.critic_grads) {
                critic.adam.step(critic.net.params_mut(), grad);
            }
        };
        let mut step_actor = move || {
            if actor_due {
                actor_adam.step(actor.params_mut(), &grads.actor_grad);
            }
        };
        if split {
            join(step_critics, step_actor);
        } else {
            step_critics();
            step_actor();
        }
        self.updates += 1;
        Ok(stats)
    }

    /// Moves the target networks toward the main ones by `polyak`.
    pub fn update_target(&mut self) {
        let polyak = self.config.polyak;
        self.actor_target.polyak_from(&self.actor, polyak);
        for critic in &mut self.critics {
            critic.target.polyak_from(&critic.net, polyak);
        }
    }

    /// The acting workspace's input matrix (taken out of it; put it back after use), grown to
    /// `rows` if needed, with the normalised observations and goals in its first columns.
    fn normalised_act_inputs(
        &mut self,
        observations: &[f32],
        goals: &[f32],
        rows: usize,
    ) -> Vec<f32> {
        let c = &self.config;
        let input = c.observation_dim + c.goal_dim;
        let width = input + c.action_dim;
        if rows > self.act_ws.capacity {
            self.act_ws = ActWorkspace {
                x: vec![0.0; rows * width],
                actor_cache: self.actor.cache(rows),
                critic_cache: self.critics[0].net.cache(rows),
                capacity: rows,
            };
        }
        let mut x = std::mem::take(&mut self.act_ws.x);
        normalise_inputs(
            &self.obs_norm,
            &self.goal_norm,
            observations,
            goals,
            rows,
            &mut x[..rows * input],
        );
        x
    }

    /// Deterministic actions for `rows` rows (row-major observations and goals); writes
    /// row-major actions to `actions` and, if given, `Q(s, π(s))` per row to `q_values`.
    pub fn act(
        &mut self,
        observations: &[f32],
        goals: &[f32],
        rows: usize,
        actions: &mut [f32],
        q_values: Option<&mut [f32]>,
    ) {
        let mut x = self.normalised_act_inputs(observations, goals, rows);
        let c = &self.config;
        let input = c.observation_dim + c.goal_dim;
        let width = input + c.action_dim;
        let pi = self.actor.forward(
            &x[..rows * input],
            rows,
            &mut self.act_ws.actor_cache,
            Par::Seq,
        );
        let act = c.action_dim;
        for r in 0..rows {
            for k in 0..act {
                actions[r * act + k] = pi[k * rows + r];
            }
        }
        if let Some(q_out) = q_values {
            for k in 0..act {
                for r in 0..rows {
                    x[(input + k) * rows + r] = pi[k * rows + r] / c.max_u;
                }
            }
            let q = self.critics[0].net.forward(
                &x[..rows * width],
                rows,
                &mut self.act_ws.critic_cache,
                Par::Seq,
            );
            q_out[..rows].copy_from_slice(q);
        }
        self.act_ws.x = x;
    }

    /// `Q(s, a)` of the (first) critic for `rows` given actions (row-major observations, goals
    /// and actions, actions in the environment's units); writes one value per row to
    /// `q_values`. The Q-filter compares these values for the demonstrator's actions with
    /// the ones [`Ddpg::act`] reports for the policy's.
    pub fn q_values(
        &mut self,
        observations: &[f32],
        goals: &[f32],
        actions: &[f32],
        rows: usize,
        q_values: &mut [f32],
    ) {
        let mut x = self.normalised_act_inputs(observations, goals, rows);
        let c = &self.config;
        let input = c.observation_dim + c.goal_dim;
        let width = input + c.action_dim;
        let act = c.action_dim;
        for k in 0..act {
            for r in 0..rows {
                x[(input + k) * rows + r] = actions[r * act + k] / c.max_u;
            }
        }
        let q = self.critics[0].net.forward(
            &x[..rows * width],
            rows,
            &mut self.act_ws.critic_cache,
            Par::Seq,
        );
        q_values[..rows].copy_from_slice(q);
        self.act_ws.x = x;
    }

    /// The generator of the TD3 target-smoothing noise (also the one that drew the initial
    /// weights): with [`Ddpg::export_tensors`], everything a resumed run needs to continue
    /// bit for bit. It is not a tensor, so checkpoints do not carry it.
    pub fn noise_rng(&self) -> &ChaCha8Rng {
        &self.rng
    }

    /// Restores the generator saved from [`Ddpg::noise_rng`].
    pub fn set_noise_rng(&mut self, rng: ChaCha8Rng) {
        self.rng = rng;
    }

    /// Every parameter, optimiser moment and normaliser sum, by name.
    pub fn export_tensors(&self) -> TensorMap {
        let mut map = TensorMap::new();
        tensors::export_mlp(&mut map, "actor", &self.actor);
        tensors::export_mlp(&mut map, "actor_target", &self.actor_target);
        tensors::export_adam(&mut map, "actor.adam", &self.actor_adam);
        for (i, critic) in self.critics.iter().enumerate() {
            let name = if i == 0 {
                "critic".to_string()
            } else {
                format!("critic{}", i + 1)
            };
            tensors::export_mlp(&mut map, &name, &critic.net);
            tensors::export_mlp(&mut map, &format!("{name}_target"), &critic.target);
            tensors::export_adam(&mut map, &format!("{name}.adam"), &critic.adam);
        }
        tensors::export_norm(&mut map, "obs_norm", &self.obs_norm);
        tensors::export_norm(&mut map, "goal_norm", &self.goal_norm);
        tensors::put_f64(&mut map, "updates".into(), vec![1], &[self.updates as f64]);
        map
    }

    /// Restores the state written by [`Ddpg::export_tensors`]; every tensor must fit.
    pub fn import_tensors(&mut self, map: &TensorMap) -> Result<(), LearnerError> {
        let mut next = self.clone();
        tensors::import_mlp(map, "actor", &mut next.actor)?;
        tensors::import_mlp(map, "actor_target", &mut next.actor_target)?;
        tensors::import_adam(map, "actor.adam", &mut next.actor_adam)?;
        for (i, critic) in next.critics.iter_mut().enumerate() {
            let name = if i == 0 {
                "critic".to_string()
            } else {
                format!("critic{}", i + 1)
            };
            tensors::import_mlp(map, &name, &mut critic.net)?;
            tensors::import_mlp(map, &format!("{name}_target"), &mut critic.target)?;
            tensors::import_adam(map, &format!("{name}.adam"), &mut critic.adam)?;
        }
        tensors::import_norm(map, "obs_norm", &mut next.obs_norm)?;
        tensors::import_norm(map, "goal_norm", &mut next.goal_norm)?;
        next.updates = tensors::get_f64(map, "updates", &[1])?[0] as u64;
        *self = next;
        Ok(())
    }
}

/// Writes `[norm(o), norm(g)]` of `rows` row-major rows into the first columns of `dst`.
fn normalise_inputs(
    obs_norm: &Normalizer,
    goal_norm: &Normalizer,
    observations: &[f32],
    goals: &[f32],
    rows: usize,
    dst: &mut [f32],
) {
    obs_norm.normalize_into_columns(observations, rows, dst, 0);
    goal_norm.normalize_into_columns(goals, rows, dst, obs_norm.size());
}

/// `(λ1, λ2, q_filter)` of the actor loss (`(1, 0, false)` without behaviour cloning).
fn actor_weights(c: &DdpgConfig) -> (f32, f32, bool) {
    match c.behaviour_cloning {
        Some(bc) => (bc.lambda1, bc.lambda2, bc.q_filter),
        None => (1.0, 0.0, false),
    }
}

/// Runs every shard, splitting the slice in halves between the threads (rayon::join does not
/// allocate, so the update stays allocation-free).
fn run_shards(shards: &mut [Shard], inputs: &UpdateInputs<'_>) {
    match shards {
        [] => {}
        [one] => one.run(inputs),
        _ => {
            let (left, right) = shards.split_at_mut(shards.len() / 2);
            join(|| run_shards(left, inputs), || run_shards(right, inputs));
        }
    }
}

#[cfg(feature = "rayon")]
fn join(a: impl FnOnce() + Send, b: impl FnOnce() + Send) {
    rayon::join(a, b);
}

/// Without the `rayon` feature the shards run one after the other, with the same result.
#[cfg(not(feature = "rayon"))]
fn join(a: impl FnOnce() + Send, b: impl FnOnce() + Send) {
    a();
    b();
}

impl ShardSums {
    fn add(&mut self, o: &ShardSums) {
        for i in 0..2 {
            self.critic_sq[i] += o.critic_sq[i];
            self.supervised_sq[i] += o.supervised_sq[i];
        }
        self.q_sa += o.q_sa;
        self.actor.add(&o.actor);
    }
}

impl Shard {
    /// Forward and backward passes of this shard's rows, sequential (`Par::Seq`).
    fn run(&mut self, u: &UpdateInputs<'_>) {
        let c = u.config;
        let par = Par::Seq;
        let (r0, n) = (self.row0, self.rows);
        let (od, gd, act) = (c.observation_dim, c.goal_dim, c.action_dim);
        let input = od + gd;
        let width = input + act;
        let max_u = c.max_u;
        let batch = u.batch;
        // π(s) is needed by the actor loss, and by Zuo's Q_sup.
        let need_pi = u.actor_due || u.supervised.is_some();
        let stride = if need_pi { 2 * n } else { n };
        self.sums = ShardSums::default();

        // 0. Inputs.
        let goals = &batch.desired_goals[r0 * gd..(r0 + n) * gd];
        normalise_inputs(
            u.obs_norm,
            u.goal_norm,
            &batch.observations[r0 * od..(r0 + n) * od],
            goals,
            n,
            &mut self.x_s[..n * input],
        );
        normalise_inputs(
            u.obs_norm,
            u.goal_norm,
            &batch.next_observations[r0 * od..(r0 + n) * od],
            goals,
            n,
            &mut self.x_next[..n * width],
        );
        let x_q = &mut self.x_q[..stride * width];
        for j in 0..input {
            let src = &self.x_s[j * n..(j + 1) * n];
            x_q[j * stride..j * stride + n].copy_from_slice(src);
            if need_pi {
                x_q[j * stride + n..(j + 1) * stride].copy_from_slice(src);
            }
        }
        let actions = &batch.actions[r0 * act..(r0 + n) * act];
        for k in 0..act {
            let col = &mut x_q[(input + k) * stride..][..n];
            for (r, x) in col.iter_mut().enumerate() {
                *x = actions[r * act + k] / max_u;
            }
        }

        // 1. The target y = r + γ (1 − terminated) Q'(s', π'(s')) (truncation keeps
        // bootstrapping).
        let x_next = &mut self.x_next[..n * width];
        let pi_next =
            u.actor_target
                .forward(&x_next[..n * input], n, &mut self.actor_target_cache, par);
        for k in 0..act {
            for r in 0..n {
                let mut a = pi_next[k * n + r];
                if c.td3.is_some() {
                    a = (a + u.noise[k * u.rows + r0 + r]).clamp(-max_u, max_u);
                }
                x_next[(input + k) * n + r] = a / max_u;
            }
        }
        let target_q = &mut self.target_q[..n];
        for (i, critic) in u.critics.iter().enumerate() {
            let q_next = critic
                .target
                .forward(x_next, n, &mut self.cache_target[i], par);
            for (target, &q) in target_q.iter_mut().zip(q_next) {
                // TD3 takes the smaller of the twin targets.
                *target = if i == 0 { q } else { target.min(q) };
            }
        }
        for (r, y) in target_q.iter_mut().enumerate() {
            let row = r0 + r;
            let mut v = batch.rewards[row] + c.gamma * (1.0 - batch.terminated[row]) * *y;
            if let Some((lo, hi)) = c.target_clip {
                // The reference clips the target to the range of attainable returns.
                v = v.clamp(lo, hi);
            }
            *y = v;
        }

        // 2. π(s) into the second block of the critic input.
        if need_pi {
            let pi = u
                .actor
                .forward(&self.x_s[..n * input], n, &mut self.actor_cache, par);
            self.pi[..n * act].copy_from_slice(pi);
            for k in 0..act {
                let col = &mut x_q[(input + k) * stride + n..][..n];
                for (x, p) in col.iter_mut().zip(&pi[k * n..(k + 1) * n]) {
                    *x = p / max_u;
                }
            }
        }
        let x_q = &self.x_q[..stride * width];

        // 3. Q(s, a) of every critic, and Q(s, π(s)) of the first in the same pass; Zuo's
        // Q'(s, π(s)) with the first target critic.
        for (i, critic) in u.critics.iter().enumerate() {
            let q_rows = if i == 0 { stride } else { n };
            critic
                .net
                .forward_strided(x_q, q_rows, stride, &mut self.cache_q[i], par);
        }
        if u.supervised.is_some() {
            let q = u.critics[0].target.forward_strided(
                &x_q[n..],
                n,
                stride,
                &mut self.target_pi_cache,
                par,
            );
            self.q_pi_target[..n].copy_from_slice(q);
        }

        // 4. Critic losses and their gradients (the first critic's backward also carries the
        // actor loss's dL/dQ(s, π(s)) down to its action inputs).
        let demo = &batch.is_demo[r0..r0 + n];
        let (lambda1, lambda2, q_filter) = actor_weights(c);
        for (i, critic) in u.critics.iter().enumerate() {
            let q = &critic.net.output(&self.cache_q[i])[..n];
            let d_q = &mut self.d_q[i];
            let (sq, sup) = critic_loss_block(
                q,
                target_q,
                u.supervised.map(|s| SupervisedTerms {
                    settings: s,
                    is_demo: demo,
                    q_pi_target: &self.q_pi_target[..n],
                    pi: &self.pi[..n * act],
                    actions,
                    action_dim: act,
                }),
                u.rows,
                u.n_demo,
                &mut d_q[..n],
            );
            self.sums.critic_sq[i] = sq;
            self.sums.supervised_sq[i] = sup;
            if i == 0 {
                self.sums.q_sa = q.iter().sum();
            }
            let actor_block = i == 0 && u.actor_due;
            let rows = if actor_block { 2 * n } else { n };
            if actor_block {
                // dL/dQ(s, π(s)) = −λ1 / rows.
                d_q[n..2 * n].fill(-lambda1 / u.rows as f32);
            }
            critic.net.backward_rows(
                x_q,
                &mut self.cache_q[i],
                &d_q[..rows],
                RowSplit {
                    col_stride: stride,
                    rows,
                    param_rows: n,
                    input_grad_first_row: n,
                },
                Some(&mut self.critic_grads[i]),
                actor_block.then(|| InputGrad {
                    first_col: input,
                    out: &mut self.dq_da[..n * act],
                }),
                par,
            );
        }

        // 5. The actor loss (TD3 delays it) and its gradient.
        if u.actor_due {
            let q0 = u.critics[0].net.output(&self.cache_q[0]);
            let terms = ActorTerms {
                lambda1,
                lambda2,
                action_l2: c.action_l2,
                max_u,
                q_filter,
                is_demo: demo,
                q_sa: &q0[..n],
                q_pi: &q0[n..2 * n],
                actions,
            };
            self.sums.actor = actor_loss_block(
                &self.pi[..n * act],
                &self.dq_da[..n * act],
                &terms,
                u.rows,
                &mut self.d_pi[..n * act],
            );
            u.actor.backward(
                &self.x_s[..n * input],
                &mut self.actor_cache,
                &self.d_pi[..n * act],
                Some(&mut self.actor_grad),
                None,
                par,
            );
        }
    }
}

fn all_finite(values: &[f32]) -> bool {
    crate::kernels::all_finite(values)
}

/// Inputs of Zuo et al.'s supervised critic term.
pub struct SupervisedTerms<'a> {
    /// The loss's settings.
    pub settings: SupervisedCritic,
    /// Per row, whether it is a demonstration row.
    pub is_demo: &'a [bool],
    /// `Q'(s, μ(s))` per row, from the target critic.
    pub q_pi_target: &'a [f32],
    /// `μ(s)`, column-major `rows × action_dim`.
    pub pi: &'a [f32],
    /// Demo actions, row-major.
    pub actions: &'a [f32],
    /// Length of an action.
    pub action_dim: usize,
}

/// Critic loss `mean (q − y)² + λ · mean_demo (Q_sup − q)²`; writes `dL/dq` into `d_q` and
/// returns `(total loss, J_sup)`.
pub fn critic_loss(
    q: &[f32],
    y: &[f32],
    supervised: Option<SupervisedTerms<'_>>,
    d_q: &mut [f32],
) -> (f32, f32) {
    let rows = q.len();
    let n_demo = supervised
        .as_ref()
        .map_or(0, |s| s.is_demo.iter().filter(|d| **d).count());
    let lambda = supervised.as_ref().map_or(0.0, |s| s.settings.lambda);
    let (sq, sup) = critic_loss_block(q, y, supervised, rows, n_demo, d_q);
    let mut loss = sq / rows as f32;
    let mut j_sup = 0.0;
    if n_demo > 0 {
        j_sup = sup / n_demo as f32;
        loss += lambda * j_sup;
    }
    (loss, j_sup)
}

/// The critic loss over a block of the batch's rows, for a batch of `total_rows` rows with
/// `n_demo` demo rows: writes `dL/dq` of the block into `d_q` and returns the block's sums
/// `(Σ (q − y)², Σ_demo (Q_sup − q)²)`.
fn critic_loss_block(
    q: &[f32],
    y: &[f32],
    supervised: Option<SupervisedTerms<'_>>,
    total_rows: usize,
    n_demo: usize,
    d_q: &mut [f32],
) -> (f32, f32) {
    let rows = q.len();
    let mut sq = 0.0f32;
    for r in 0..rows {
        let e = q[r] - y[r];
        sq += e * e;
        d_q[r] = 2.0 * e / total_rows as f32;
    }
    let mut sup_sq = 0.0;
    if let Some(s) = supervised
        && n_demo > 0
    {
        for r in (0..rows).filter(|r| s.is_demo[*r]) {
            let dist2: f32 = (0..s.action_dim)
                .map(|k| {
                    let d = s.pi[k * rows + r] - s.actions[r * s.action_dim + k];
                    d * d
                })
                .sum();
            let h = if dist2.sqrt() < s.settings.epsilon {
                0.0
            } else {
                s.settings.margin
            };
            let q_sup = h + s.q_pi_target[r];
            let e = q_sup - q[r];
            sup_sq += e * e;
            d_q[r] += -2.0 * s.settings.lambda * e / n_demo as f32;
        }
    }
    (sq, sup_sq)
}

/// Inputs of the actor loss besides `π` and `dQ/da`.
pub struct ActorTerms<'a> {
    /// Weight of the policy-gradient term.
    pub lambda1: f32,
    /// Weight of the behaviour-cloning term.
    pub lambda2: f32,
    /// Weight of `mean (π / max_u)²`.
    pub action_l2: f32,
    /// Action bound.
    pub max_u: f32,
    /// Whether the Q-filter masks demo rows where `Q(s, a) <= Q(s, π(s))`.
    pub q_filter: bool,
    /// Per row, whether it is a demonstration row.
    pub is_demo: &'a [bool],
    /// `Q(s, a)` with the batch's action.
    pub q_sa: &'a [f32],
    /// `Q(s, π(s))`.
    pub q_pi: &'a [f32],
    /// Batch actions, row-major.
    pub actions: &'a [f32],
}

/// Actor loss value and components.
pub struct ActorLossOutput {
    /// The total actor loss.
    pub loss: f32,
    /// The behaviour-cloning part (0 without demonstration rows).
    pub bc_loss: f32,
    /// Share of demonstration rows the Q-filter kept; `None` without a Q-filter or demo rows.
    pub q_filter_accept: Option<f32>,
}

/// The actor loss `λ1 (−mean Q(s, π) + action_l2 · mean (π/max_u)²) + λ2 Σ_demo ||π − a||²`
/// and its gradient w.r.t. `π` (column-major `rows × action_dim`), given `dq_da`, the gradient
/// of `−λ1 · mean Q` w.r.t. the critic's action input `π / max_u`.
pub fn actor_loss_output_grad(
    pi: &[f32],
    dq_da: &[f32],
    t: &ActorTerms<'_>,
    d_pi: &mut [f32],
) -> ActorLossOutput {
    let rows = t.q_pi.len();
    let act = pi.len() / rows;
    actor_loss_block(pi, dq_da, t, rows, d_pi).finish(
        t.lambda1,
        t.lambda2,
        t.action_l2,
        t.q_filter,
        rows,
        act,
    )
}

/// Sums of the actor loss over a block of rows.
#[derive(Debug, Clone, Copy, Default)]
struct ActorSums {
    q_pi: f32,
    l2: f32,
    bc: f32,
    demo_rows: usize,
    accepted: usize,
}

impl ActorSums {
    fn add(&mut self, o: &ActorSums) {
        self.q_pi += o.q_pi;
        self.l2 += o.l2;
        self.bc += o.bc;
        self.demo_rows += o.demo_rows;
        self.accepted += o.accepted;
    }

    fn finish(
        &self,
        lambda1: f32,
        lambda2: f32,
        action_l2: f32,
        q_filter: bool,
        rows: usize,
        act: usize,
    ) -> ActorLossOutput {
        let mean_q = self.q_pi / rows as f32;
        let l2 = self.l2 / (rows * act) as f32;
        ActorLossOutput {
            loss: lambda1 * (-mean_q + action_l2 * l2) + lambda2 * self.bc,
            bc_loss: self.bc,
            q_filter_accept: (q_filter && self.demo_rows > 0)
                .then(|| self.accepted as f32 / self.demo_rows as f32),
        }
    }
}

/// The actor loss over a block of the rows of a `total_rows`-row batch: writes its gradient
/// w.r.t. `π` into `d_pi` and returns the block's sums.
fn actor_loss_block(
    pi: &[f32],
    dq_da: &[f32],
    t: &ActorTerms<'_>,
    total_rows: usize,
    d_pi: &mut [f32],
) -> ActorSums {
    let rows = t.q_pi.len();
    let act = pi.len() / rows.max(1);
    let mut sums = ActorSums {
        q_pi: t.q_pi.iter().sum::<f32>(),
        ..ActorSums::default()
    };
    let elems = (total_rows * act) as f32;
    for i in 0..rows * act {
        let p = pi[i] / t.max_u;
        sums.l2 += p * p;
        // The critic sees π / max_u, hence the chain factor 1 / max_u.
        d_pi[i] = dq_da[i] / t.max_u + t.lambda1 * t.action_l2 * 2.0 * p / (t.max_u * elems);
    }
    if t.lambda2 != 0.0 {
        for r in (0..rows).filter(|r| t.is_demo[*r]) {
            sums.demo_rows += 1;
            // Q-filter: clone the demonstrator only where its action looks better than π's.
            if t.q_filter && t.q_sa[r] <= t.q_pi[r] {
                continue;
            }
            sums.accepted += 1;
            for k in 0..act {
                let d = pi[k * rows + r] - t.actions[r * act + k];
                sums.bc += d * d;
                d_pi[k * rows + r] += t.lambda2 * 2.0 * d;
            }
        }
    }
    sums
}
