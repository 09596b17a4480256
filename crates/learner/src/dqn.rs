//! DQN for discrete actions (bit flipping), with a target network and a double-DQN option.
//!
//! `Q(s, g, ·) = MLP([norm(o), norm(g)])` with one output per action. Target
//! `y = r + γ (1 − terminated) Q'(s', g, a*)` with `a* = argmax Q'(s', g, ·)` (or, for
//! double DQN, `a* = argmax Q(s', g, ·)` evaluated by `Q'`), clipped to `target_clip`.
//! Loss: mean squared or Huber (smooth L1, δ = 1) of `Q(s, g, a) − y`.

use faer::Par;
use herd_core::Batch;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::ddpg::NormSettings;
use crate::sync::{GradientSync, LocalSync};
use crate::tensors::{self, TensorMap};
use crate::{Adam, LearnerError, Mlp, MlpCache, Normalizer, OutputActivation};

/// Regression loss of the TD error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum TdLoss {
    /// Mean squared TD error.
    MeanSquared,
    /// Smooth L1 with δ = 1 (as in SB3's DQN).
    Huber,
}

/// Settings of a DQN learner.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DqnConfig {
    /// Length of an observation.
    pub observation_dim: usize,
    /// Length of a goal (0 for a task without goals).
    pub goal_dim: usize,
    /// Number of discrete actions (the network's outputs).
    pub n_actions: usize,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    pub lr: f32,
    /// Discount.
    pub gamma: f32,
    /// Target update `θ' ← polyak θ' + (1 − polyak) θ` (1 − τ).
    pub polyak: f32,
    /// Whether the target uses double DQN (online argmax, target value).
    pub double_dqn: bool,
    /// The TD loss.
    pub loss: TdLoss,
    /// Clip of the TD target; `None` for none.
    pub target_clip: Option<(f32, f32)>,
    /// Input normaliser settings.
    pub norm: NormSettings,
    /// Largest batch the preallocated workspace holds.
    pub batch_capacity: usize,
    /// Threads of faer's parallel products (1 for sequential).
    pub threads: usize,
    /// Seed of the network initialisation.
    pub seed: u64,
}

/// Figures of one update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DqnStats {
    /// The TD loss of the update.
    pub loss: f32,
    /// Mean Q of the batch's actions.
    pub mean_q: f32,
}

/// A DQN learner.
#[derive(Debug, Clone)]
pub struct Dqn {
    config: DqnConfig,
    q: Mlp,
    q_target: Mlp,
    adam: Adam,
    obs_norm: Normalizer,
    goal_norm: Normalizer,
    x: Vec<f32>,
    x_next: Vec<f32>,
    cache: MlpCache,
    cache_next: MlpCache,
    cache_target: MlpCache,
    d_out: Vec<f32>,
    grad: Vec<f32>,
    best_next: Vec<usize>,
    /// Buffers of [`Dqn::act`].
    act_x: Vec<f32>,
    act_cache: MlpCache,
    act_best: Vec<usize>,
    updates: u64,
    par: Par,
}

impl Dqn {
    /// A learner with freshly initialised networks (seeded by `config.seed`); fails on an invalid config.
    pub fn new(config: DqnConfig) -> Result<Self, LearnerError> {
        if !(0.0..1.0).contains(&config.gamma) {
            return Err(LearnerError::InvalidConfig {
                field: "gamma",
                reason: "must be in [0, 1)".into(),
            });
        }
        if config.n_actions == 0 || config.batch_capacity == 0 || config.threads == 0 {
            return Err(LearnerError::InvalidConfig {
                field: "n_actions",
                reason: "actions, batch capacity and threads must be positive".into(),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let input = config.observation_dim + config.goal_dim;
        let mut sizes = vec![input];
        sizes.extend(&config.hidden);
        sizes.push(config.n_actions);
        let q = Mlp::new(&sizes, OutputActivation::Linear, &mut rng);
        let cap = config.batch_capacity;
        Ok(Dqn {
            q_target: q.clone(),
            adam: Adam::new(q.n_params(), config.lr),
            obs_norm: Normalizer::from_settings(config.observation_dim, &config.norm),
            goal_norm: Normalizer::from_settings(config.goal_dim, &config.norm),
            x: vec![0.0; cap * input],
            x_next: vec![0.0; cap * input],
            cache: q.cache(cap),
            cache_next: q.cache(cap),
            cache_target: q.cache(cap),
            d_out: vec![0.0; cap * config.n_actions],
            grad: vec![0.0; q.n_params()],
            best_next: vec![0; cap],
            act_x: Vec::new(),
            act_cache: q.cache(1),
            act_best: Vec::new(),
            updates: 0,
            par: threads_par(config.threads),
            q,
            config,
        })
    }

    /// The settings the learner was built with.
    pub fn config(&self) -> &DqnConfig {
        &self.config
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
    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// One gradient step. Batch actions hold the action index as `f32`.
    pub fn update(&mut self, batch: &Batch) -> Result<DqnStats, LearnerError> {
        self.update_synced(batch, &mut LocalSync)
    }

    /// [`Dqn::update`] with the gradient passed through `sync` (averaged over workers) before
    /// the finiteness check and the Adam step.
    pub fn update_synced(
        &mut self,
        batch: &Batch,
        sync: &mut dyn GradientSync,
    ) -> Result<DqnStats, LearnerError> {
        let rows = batch.len();
        let c = &self.config;
        if rows > c.batch_capacity {
            return Err(LearnerError::BatchTooLarge {
                rows,
                capacity: c.batch_capacity,
            });
        }
        if batch.action_dim != 1 {
            return Err(LearnerError::Dimension {
                what: "batch action_dim (discrete)",
                expected: 1,
                found: batch.action_dim,
            });
        }
        let input = c.observation_dim + c.goal_dim;
        let n_act = c.n_actions;
        let par = self.par;
        for (src, dst) in [
            (&batch.observations, &mut self.x),
            (&batch.next_observations, &mut self.x_next),
        ] {
            self.obs_norm.normalize_into_columns(src, rows, dst, 0);
            self.goal_norm.normalize_into_columns(
                &batch.desired_goals,
                rows,
                dst,
                c.observation_dim,
            );
        }
        let x_next = &self.x_next[..rows * input];
        if c.double_dqn {
            let q_online = self.q.forward(x_next, rows, &mut self.cache_next, par);
            argmax_rows(q_online, rows, n_act, &mut self.best_next);
        }
        let q_next = self
            .q_target
            .forward(x_next, rows, &mut self.cache_target, par);
        if !c.double_dqn {
            argmax_rows(q_next, rows, n_act, &mut self.best_next);
        }
        let q = self
            .q
            .forward(&self.x[..rows * input], rows, &mut self.cache, par);
        self.d_out[..rows * n_act].fill(0.0);
        let (mut loss, mut mean_q) = (0.0f32, 0.0f32);
        for r in 0..rows {
            let a = batch.actions[r] as usize;
            if a >= n_act {
                return Err(LearnerError::Dimension {
                    what: "discrete action index",
                    expected: n_act,
                    found: a,
                });
            }
            let mut y = batch.rewards[r]
                + c.gamma * (1.0 - batch.terminated[r]) * q_next[self.best_next[r] * rows + r];
            if let Some((lo, hi)) = c.target_clip {
                y = y.clamp(lo, hi);
            }
            let qa = q[a * rows + r];
            mean_q += qa;
            let e = qa - y;
            let (l, g) = match c.loss {
                TdLoss::MeanSquared => (e * e, 2.0 * e),
                TdLoss::Huber if e.abs() <= 1.0 => (0.5 * e * e, e),
                TdLoss::Huber => (e.abs() - 0.5, e.signum()),
            };
            loss += l;
            self.d_out[a * rows + r] = g / rows as f32;
        }
        loss /= rows as f32;
        if !loss.is_finite() {
            return Err(LearnerError::NonFinite {
                what: "DQN loss",
                update: self.updates,
            });
        }
        self.q.backward(
            &self.x[..rows * input],
            &mut self.cache,
            &self.d_out[..rows * n_act],
            Some(&mut self.grad),
            None,
            par,
        );
        sync.average(&mut self.grad);
        if !self.grad.iter().all(|g| g.is_finite()) {
            return Err(LearnerError::NonFinite {
                what: "DQN gradient",
                update: self.updates,
            });
        }
        self.adam.step(self.q.params_mut(), &self.grad);
        self.updates += 1;
        Ok(DqnStats {
            loss,
            mean_q: mean_q / rows as f32,
        })
    }

    /// Moves the target network toward the online one.
    pub fn update_target(&mut self) {
        self.q_target.polyak_from(&self.q, self.config.polyak);
    }

    /// Greedy actions (as `f32` indices) for `rows` row-major observations and goals; the
    /// largest Q-value per row goes to `max_q` if given.
    pub fn act(
        &mut self,
        observations: &[f32],
        goals: &[f32],
        rows: usize,
        actions: &mut [f32],
        max_q: Option<&mut [f32]>,
    ) {
        let input = self.config.observation_dim + self.config.goal_dim;
        let n_act = self.config.n_actions;
        // Rollouts call this every environment step: reuse the buffers, growing them only
        // for a larger batch of environments.
        if rows > self.act_cache.capacity() {
            self.act_cache = self.q.cache(rows);
        }
        self.act_x.resize(rows * input, 0.0);
        self.act_best.resize(rows, 0);
        let x = &mut self.act_x[..rows * input];
        self.obs_norm
            .normalize_into_columns(observations, rows, x, 0);
        self.goal_norm
            .normalize_into_columns(goals, rows, x, self.config.observation_dim);
        let q = self.q.forward(x, rows, &mut self.act_cache, Par::Seq);
        let best = &mut self.act_best[..rows];
        argmax_rows(q, rows, n_act, best);
        for r in 0..rows {
            actions[r] = best[r] as f32;
        }
        if let Some(out) = max_q {
            for r in 0..rows {
                out[r] = q[best[r] * rows + r];
            }
        }
    }

    /// The learner's whole state (networks, target, Adam moments, normalisers, counters) as named tensors.
    pub fn export_tensors(&self) -> TensorMap {
        let mut map = TensorMap::new();
        tensors::export_mlp(&mut map, "q", &self.q);
        tensors::export_mlp(&mut map, "q_target", &self.q_target);
        tensors::export_adam(&mut map, "q.adam", &self.adam);
        tensors::export_norm(&mut map, "obs_norm", &self.obs_norm);
        tensors::export_norm(&mut map, "goal_norm", &self.goal_norm);
        tensors::put_f64(&mut map, "updates".into(), vec![1], &[self.updates as f64]);
        map
    }

    /// Restores a state exported by `export_tensors`; fails on a missing tensor or a shape that does not fit.
    pub fn import_tensors(&mut self, map: &TensorMap) -> Result<(), LearnerError> {
        let mut next = self.clone();
        tensors::import_mlp(map, "q", &mut next.q)?;
        tensors::import_mlp(map, "q_target", &mut next.q_target)?;
        tensors::import_adam(map, "q.adam", &mut next.adam)?;
        tensors::import_norm(map, "obs_norm", &mut next.obs_norm)?;
        tensors::import_norm(map, "goal_norm", &mut next.goal_norm)?;
        next.updates = tensors::get_f64(map, "updates", &[1])?[0] as u64;
        *self = next;
        Ok(())
    }
}

/// Index of the largest value per row of a column-major `rows × cols` matrix (first on ties).
fn argmax_rows(values: &[f32], rows: usize, cols: usize, out: &mut [usize]) {
    for r in 0..rows {
        let mut best = 0;
        for k in 1..cols {
            if values[k * rows + r] > values[best * rows + r] {
                best = k;
            }
        }
        out[r] = best;
    }
}

/// faer's parallelism for `threads` threads (sequential without the `rayon` feature).
fn threads_par(threads: usize) -> Par {
    #[cfg(feature = "rayon")]
    if threads > 1 {
        return Par::rayon(threads);
    }
    let _ = threads;
    Par::Seq
}
