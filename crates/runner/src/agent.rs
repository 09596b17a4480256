//! The learner behind a run, continuous (DDPG/TD3) or discrete (DQN), and its exploration.

use herd_core::{ActionSpace, Batch, EnvSpec};
use herd_learner::{
    Ddpg, DdpgConfig, Dqn, DqnConfig, GradientSync, NormSettings, Normalizer, Td3Options, TdLoss,
    TensorMap,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::RunError;
use crate::config::{AlgoConfig, Exploration, NoiseKind, TargetUpdate};
use crate::focus::StackFocus;

/// Figures of one update, common to both learners.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepStats {
    /// Mean squared TD error of the update.
    pub critic_loss: f32,
    /// Actor loss, where the update trained the actor.
    pub actor_loss: Option<f32>,
    /// Behaviour-cloning loss, with Nair et al.'s loss on.
    pub bc_loss: Option<f32>,
    /// Share of demo rows the Q-filter kept, with the Q-filter on.
    pub q_filter_accept: Option<f32>,
    /// Zuo et al.'s supervised critic loss, with it on.
    pub supervised_loss: Option<f32>,
    /// Mean Q of the batch.
    pub mean_q: f32,
}

/// Stack's focus features and the buffers the input rows with them are built in (kept, so
/// that acting and updating allocate only when a batch is larger than any before).
#[derive(Debug, Clone)]
pub struct Focus {
    features: StackFocus,
    /// Acting and Q-value input rows.
    rows: Vec<f32>,
    /// The update's batch with widened observations.
    batch: Batch,
}

impl Focus {
    fn new(features: StackFocus) -> Self {
        Focus {
            features,
            rows: Vec::new(),
            batch: Batch::with_capacity(features.input_dim(), 0, 0, 0),
        }
    }

    /// `batch` with the features appended to its observations and next observations (for
    /// the goal of each row, relabelled or not).
    fn batch(&mut self, batch: &Batch) -> &Batch {
        let (f, b) = (&self.features, &mut self.batch);
        let rows = batch.len();
        f.extend_rows(
            &batch.observations,
            &batch.desired_goals,
            rows,
            &mut b.observations,
        );
        f.extend_rows(
            &batch.next_observations,
            &batch.desired_goals,
            rows,
            &mut b.next_observations,
        );
        b.observation_dim = f.input_dim();
        b.goal_dim = batch.goal_dim;
        b.action_dim = batch.action_dim;
        for (dst, src) in [
            (&mut b.desired_goals, &batch.desired_goals),
            (&mut b.actions, &batch.actions),
            (&mut b.rewards, &batch.rewards),
            (&mut b.terminated, &batch.terminated),
        ] {
            dst.clear();
            dst.extend_from_slice(src);
        }
        b.is_demo.clear();
        b.is_demo.extend_from_slice(&batch.is_demo);
        b
    }
}

/// A learner.
#[derive(Debug, Clone)]
pub enum Agent {
    /// DDPG or TD3 (continuous actions).
    Ddpg {
        /// The learner.
        learner: Box<Ddpg>,
        /// When the target networks follow the online ones.
        target_update: TargetUpdate,
        /// Stack's focus features, appended to every input row (`[algo] focus_features`).
        focus: Option<Box<Focus>>,
    },
    /// DQN (discrete actions).
    Dqn(Box<Dqn>),
}

fn discount(gamma: Option<f32>, spec: &EnvSpec) -> f32 {
    gamma.unwrap_or(1.0 - 1.0 / spec.max_episode_steps as f32)
}

impl Agent {
    /// Builds the learner the config asks for, sized for `spec` (its input rows widened by
    /// `focus`'s features when given: [`StackFocus::of`] the run's config).
    pub fn new(
        algo: &AlgoConfig,
        spec: &EnvSpec,
        focus: Option<StackFocus>,
        batch_size: usize,
        threads: usize,
        seed: u64,
    ) -> Result<Self, RunError> {
        match (algo, spec.action) {
            (
                AlgoConfig::Ddpg {
                    hidden,
                    actor_lr,
                    critic_lr,
                    gamma,
                    polyak,
                    target_update,
                    action_l2,
                    clip_target,
                    normalize,
                    td3,
                    focus_features: _,
                    focus_below: _,
                },
                ActionSpace::Continuous { dim, max_u },
            ) => {
                let gamma = discount(*gamma, spec);
                let config = DdpgConfig {
                    observation_dim: focus.map_or(spec.observation_dim, |f| f.input_dim()),
                    goal_dim: spec.goal_dim,
                    action_dim: dim,
                    hidden: hidden.clone(),
                    actor_lr: *actor_lr,
                    critic_lr: *critic_lr,
                    gamma,
                    polyak: *polyak,
                    action_l2: *action_l2,
                    target_clip: clip_target.then(|| (-1.0 / (1.0 - gamma), 0.0)),
                    max_u,
                    norm: NormSettings {
                        enabled: *normalize,
                        ..NormSettings::default()
                    },
                    td3: td3.then(Td3Options::default),
                    behaviour_cloning: None,
                    supervised_critic: None,
                    batch_capacity: batch_size,
                    threads,
                    seed,
                };
                Ok(Agent::Ddpg {
                    learner: Box::new(Ddpg::new(config)?),
                    target_update: *target_update,
                    focus: focus.map(|f| Box::new(Focus::new(f))),
                })
            }
            (
                AlgoConfig::Dqn {
                    hidden,
                    lr,
                    gamma,
                    polyak,
                    double_dqn,
                    huber,
                    clip_target,
                    normalize,
                },
                ActionSpace::Discrete { n },
            ) if focus.is_none() => {
                let gamma = discount(*gamma, spec);
                let config = DqnConfig {
                    observation_dim: spec.observation_dim,
                    goal_dim: spec.goal_dim,
                    n_actions: n,
                    hidden: hidden.clone(),
                    lr: *lr,
                    gamma,
                    polyak: *polyak,
                    double_dqn: *double_dqn,
                    loss: if *huber {
                        TdLoss::Huber
                    } else {
                        TdLoss::MeanSquared
                    },
                    target_clip: clip_target.then(|| (-1.0 / (1.0 - gamma), 0.0)),
                    norm: NormSettings {
                        enabled: *normalize,
                        ..NormSettings::default()
                    },
                    batch_capacity: batch_size,
                    threads,
                    seed,
                };
                Ok(Agent::Dqn(Box::new(Dqn::new(config)?)))
            }
            _ => Err(RunError::Env(format!(
                "algorithm does not fit the action space of `{}`",
                spec.name
            ))),
        }
    }

    /// Replaces the behaviour-cloning weights of a learner that has them on (the schedule of
    /// `[demos.behaviour_cloning]`); allocation-free.
    pub fn set_behaviour_cloning(&mut self, bc: herd_learner::BehaviourCloning) {
        if let Agent::Ddpg { learner, .. } = self {
            learner.set_behaviour_cloning(Some(bc));
        }
    }

    /// Switches on Nair et al.'s behaviour cloning and Zuo et al.'s supervised critic loss.
    pub fn configure_demos(
        &mut self,
        bc: Option<herd_learner::BehaviourCloning>,
        supervised: Option<herd_learner::SupervisedCritic>,
    ) -> Result<(), RunError> {
        match self {
            Agent::Ddpg { learner, .. } => {
                learner.set_behaviour_cloning(bc);
                learner.set_supervised_critic(supervised);
                Ok(())
            }
            Agent::Dqn(_) if bc.is_none() && supervised.is_none() => Ok(()),
            Agent::Dqn(_) => Err(RunError::Env(
                "demonstration losses need a DDPG learner".into(),
            )),
        }
    }

    /// Deterministic actions for `rows` envs; `q` receives Q(s, π(s)) (or max Q) per row.
    pub fn act(
        &mut self,
        observations: &[f32],
        goals: &[f32],
        rows: usize,
        actions: &mut [f32],
        q: Option<&mut [f32]>,
    ) {
        match self {
            Agent::Ddpg {
                learner,
                focus: Some(f),
                ..
            } => {
                f.features
                    .extend_rows(observations, goals, rows, &mut f.rows);
                learner.act(&f.rows, goals, rows, actions, q)
            }
            Agent::Ddpg { learner, .. } => learner.act(observations, goals, rows, actions, q),
            Agent::Dqn(dqn) => dqn.act(observations, goals, rows, actions, q),
        }
    }

    /// `Q(s, a)` of the critic for given actions (DDPG and TD3 only: DQN has no critic of
    /// continuous actions, and `None` comes back); also the discount the learner uses.
    pub fn q_values(
        &mut self,
        observations: &[f32],
        goals: &[f32],
        actions: &[f32],
        rows: usize,
        q: &mut [f32],
    ) -> Option<f32> {
        match self {
            Agent::Ddpg { learner, focus, .. } => {
                match focus {
                    Some(f) => {
                        f.features
                            .extend_rows(observations, goals, rows, &mut f.rows);
                        learner.q_values(&f.rows, goals, actions, rows, q);
                    }
                    None => learner.q_values(observations, goals, actions, rows, q),
                }
                Some(learner.config().gamma)
            }
            Agent::Dqn(_) => None,
        }
    }

    /// One update on `batch` in one process.
    pub fn update(
        &mut self,
        batch: &Batch,
        supervised_active: bool,
    ) -> Result<StepStats, herd_learner::LearnerError> {
        self.update_synced(batch, supervised_active, &mut herd_learner::LocalSync)
    }

    /// One update with every gradient passed through `sync` (averaged over workers).
    pub fn update_synced(
        &mut self,
        batch: &Batch,
        supervised_active: bool,
        sync: &mut dyn GradientSync,
    ) -> Result<StepStats, herd_learner::LearnerError> {
        match self {
            Agent::Ddpg {
                learner,
                target_update,
                focus,
            } => {
                let s = match focus {
                    Some(f) => learner.update_synced(f.batch(batch), supervised_active, sync)?,
                    None => learner.update_synced(batch, supervised_active, sync)?,
                };
                if *target_update == TargetUpdate::Update {
                    learner.update_target();
                }
                let has_demo = batch.is_demo.iter().any(|d| *d);
                let bc = learner.config().behaviour_cloning.is_some();
                Ok(StepStats {
                    critic_loss: s.critic_loss,
                    actor_loss: s.actor_loss,
                    bc_loss: (bc && has_demo).then_some(s.bc_loss),
                    q_filter_accept: s.q_filter_accept,
                    supervised_loss: (supervised_active
                        && learner.config().supervised_critic.is_some())
                    .then_some(s.supervised_loss),
                    mean_q: s.mean_q,
                })
            }
            Agent::Dqn(dqn) => {
                let s = dqn.update_synced(batch, sync)?;
                Ok(StepStats {
                    critic_loss: s.loss,
                    mean_q: s.mean_q,
                    ..Default::default()
                })
            }
        }
    }

    /// The once-per-cycle target update (no-op when targets move every update).
    pub fn end_of_cycle(&mut self) {
        match self {
            Agent::Ddpg {
                learner,
                target_update,
                ..
            } => {
                if *target_update == TargetUpdate::Cycle {
                    learner.update_target()
                }
            }
            Agent::Dqn(dqn) => dqn.update_target(),
        }
    }

    /// The observation rows the learner takes for `observations` and their `goals`: with
    /// focus features these are wider than the environment's (what the observation
    /// normaliser is fed with), otherwise `observations` itself.
    pub fn input_observations<'a>(
        &self,
        observations: &'a [f32],
        goals: &[f32],
        rows: usize,
    ) -> std::borrow::Cow<'a, [f32]> {
        match self {
            Agent::Ddpg { focus: Some(f), .. } => {
                let mut out = Vec::new();
                f.features.extend_rows(observations, goals, rows, &mut out);
                std::borrow::Cow::Owned(out)
            }
            _ => std::borrow::Cow::Borrowed(observations),
        }
    }

    /// The observation and goal normalisers, mutably.
    pub fn normalizers_mut(&mut self) -> (&mut Normalizer, &mut Normalizer) {
        match self {
            Agent::Ddpg { learner, .. } => learner.normalizers_mut(),
            Agent::Dqn(dqn) => dqn.normalizers_mut(),
        }
    }

    /// The learner's whole state as named tensors (for a checkpoint).
    pub fn export_tensors(&self) -> TensorMap {
        match self {
            Agent::Ddpg { learner, .. } => learner.export_tensors(),
            Agent::Dqn(dqn) => dqn.export_tensors(),
        }
    }

    /// The learner's own generator, when it draws during updates (TD3's target noise);
    /// `None` for DQN, whose updates draw nothing.
    pub fn learner_rng(&self) -> Option<&ChaCha8Rng> {
        match self {
            Agent::Ddpg { learner, .. } => Some(learner.noise_rng()),
            Agent::Dqn(_) => None,
        }
    }

    /// Restores the generator of [`Agent::learner_rng`] (ignored by DQN).
    pub fn set_learner_rng(&mut self, rng: ChaCha8Rng) {
        if let Agent::Ddpg { learner, .. } = self {
            learner.set_noise_rng(rng)
        }
    }

    /// Restores a state exported by `export_tensors`.
    pub fn import_tensors(&mut self, map: &TensorMap) -> Result<(), herd_learner::LearnerError> {
        match self {
            Agent::Ddpg { learner, .. } => learner.import_tensors(map),
            Agent::Dqn(dqn) => dqn.import_tensors(map),
        }
    }
}

/// Per-environment exploration state (the OU process needs memory).
#[derive(Debug, Clone)]
pub struct Explorer {
    settings: Exploration,
    action: ActionSpace,
    ou_state: Vec<f32>,
}

impl Explorer {
    /// The exploration noise of `settings` for an action space; OU noise starts at zero.
    pub fn new(settings: &Exploration, action: ActionSpace) -> Self {
        Explorer {
            settings: settings.clone(),
            action,
            ou_state: vec![0.0; action.slice_len()],
        }
    }

    /// The noise process's state (OU; zeros for the other kinds).
    pub fn noise_state(&self) -> &[f32] {
        &self.ou_state
    }

    /// Restores a state of [`Explorer::noise_state`]; it must have one finite value per
    /// action entry.
    pub fn set_noise_state(&mut self, state: &[f32]) -> Result<(), String> {
        if state.len() != self.ou_state.len() || state.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "noise state of {} values, expected {} finite values",
                state.len(),
                self.ou_state.len()
            ));
        }
        self.ou_state.copy_from_slice(state);
        Ok(())
    }

    /// Resets the noise process at the start of an episode.
    pub fn reset(&mut self) {
        self.ou_state.fill(0.0);
    }

    /// Uniform random action.
    pub fn random_action(&self, rng: &mut ChaCha8Rng, action: &mut [f32]) {
        match self.action {
            ActionSpace::Continuous { max_u, .. } => action
                .iter_mut()
                .for_each(|a| *a = rng.random_range(-max_u..=max_u)),
            ActionSpace::Discrete { n } => action[0] = rng.random_range(0..n) as f32,
        }
    }

    /// Turns a deterministic action into an exploratory one, in place.
    ///
    /// Continuous: `a + noise`, clipped to `±max_u`, then with probability `random_eps` a
    /// uniform random action (reference). Discrete: ε-greedy with `ε = random_eps`.
    pub fn explore(&mut self, rng: &mut ChaCha8Rng, action: &mut [f32]) {
        match self.action {
            ActionSpace::Continuous { max_u, .. } => {
                let s = &self.settings;
                for (k, a) in action.iter_mut().enumerate() {
                    let n: f32 = StandardNormal.sample(rng);
                    let noise = match s.noise {
                        NoiseKind::Gaussian => s.noise_eps * max_u * n,
                        NoiseKind::Ou => {
                            // dx = θ (0 − x) dt + σ √dt N(0, 1), dt = 1 step.
                            let x = &mut self.ou_state[k];
                            *x += -s.ou_theta * *x + s.noise_eps * n;
                            *x * max_u
                        }
                    };
                    *a = (*a + noise).clamp(-max_u, max_u);
                }
                if rng.random::<f32>() < s.random_eps {
                    self.random_action(rng, action);
                }
            }
            ActionSpace::Discrete { .. } => {
                if rng.random::<f32>() < self.settings.random_eps {
                    self.random_action(rng, action);
                }
            }
        }
    }
}
