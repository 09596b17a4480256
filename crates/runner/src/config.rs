//! Experiment configuration: plain structs loaded from `configs/*.toml`, unknown keys
//! rejected. Every field documents its unit and where its default comes from. The settings a
//! library defines are that library's structs (herd-buffers' [`HerConfig`] and
//! [`MixProportions`], herd-learner's [`BehaviourCloning`] and [`SupervisedCritic`], with
//! their `serde` feature), so each default is written once, in the library; where the runner
//! adds keys of its own to such a table, [`Extended`] reads both from it.

use std::path::{Path, PathBuf};

pub use herd_buffers::{GoalStrategy, HerConfig, MixProportions};
pub use herd_learner::{BehaviourCloning, SupervisedCritic};
use herd_learner::{DdpgConfig, NormSettings};
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::RunError;

/// A whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The environment.
    pub env: EnvConfig,
    /// The learner and its settings.
    pub algo: AlgoConfig,
    /// Hindsight relabelling.
    #[serde(default)]
    pub her: HerConfig,
    /// Exploration noise.
    #[serde(default)]
    pub exploration: Exploration,
    /// Schedule, batch sizes, buffer size, seeds and threads.
    #[serde(default)]
    pub training: Training,
    /// Learning from demonstrations; absent = pure RL.
    #[serde(default)]
    pub demos: Option<DemoSettings>,
}

/// Learning from demonstrations: Nair et al. (demo buffer, behaviour cloning, Q-filter, resets
/// to demo states) and Zuo et al. (supervised critic loss, integrated replay). Each piece is
/// one key away from off, so ablations are config edits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoSettings {
    /// Demo file: MCAP (`herd-record` format) or the reference's `.npz`.
    pub file: PathBuf,
    /// Use the first `n_demos` episodes of the file \[all\]; 1..=1,000,000.
    #[serde(default)]
    pub n_demos: Option<usize>,
    /// Demo rows in each batch, N_D [batch_size / 8, as Nair et al.'s 128 of 1024]; 0 keeps
    /// demos out of the batches (they still feed the normaliser and resets); below
    /// `training.batch_size`.
    #[serde(default)]
    pub demo_batch_size: Option<usize>,
    /// Behaviour-cloning loss on demo rows; absent = none.
    #[serde(default)]
    pub behaviour_cloning: Option<BehaviourCloningSettings>,
    /// Fraction of training episodes that start from a state of a demo with that demo's final
    /// achieved goal as the goal \[0\]; in [0, 1]. Needs demo seeds (MCAP files from `gen-demos`).
    #[serde(default)]
    pub reset_fraction: f32,
    /// The part of each demo the reset states are drawn from, as fractions of its length: a
    /// reset replays a demo for `t` steps with `t` uniform in `[lo · T, hi · T)` \[`[0, 1]`,
    /// the whole demo\]; `0 <= lo < hi <= 1`. `[0.5, 1]` starts only in the second half (for
    /// Stack, the second block).
    #[serde(default = "whole_demo")]
    pub reset_window: [f32; 2],
    /// Whether hindsight relabelling applies to the demo rows as to the agent's own
    /// \[true, as Nair et al. do\]. `false`: every demo row keeps the goal its demonstration
    /// was made for, so behaviour cloning and the critic's demo rows show only the
    /// demonstrated task (the agent's own rows are relabelled as `[her]` says). Not with
    /// `integrated_replay`.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub relabel: bool,
    /// How the demo file was made on purpose imperfect or varied (herd-demos' `DemoOptions`,
    /// `cargo xtask gen-demos --action-noise …`); absent = not checked. `train` generates a
    /// missing file with these settings, and refuses an existing file whose recorded
    /// `generator.*` settings differ, or that herd's scripted demonstrator made at another
    /// revision than this build's (`generator.revision`; docs/demo-format.md): the file then
    /// holds other demos than the config means. Files of other demonstrators are not checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<DemoGenerator>,
    /// Zuo et al.'s supervised margin loss on the critic; absent = none.
    #[serde(default)]
    pub supervised_critic: Option<SupervisedCriticSettings>,
    /// Zuo et al.'s integrated replay (`D_replay`, `D_demo`, `D_good` / `D_best` mixed in
    /// fixed proportions) in place of the plain replay + N_D demo rows; absent = none.
    #[serde(default)]
    pub integrated_replay: Option<IntegratedReplaySettings>,
}

/// `[demos.generator]`: the scripted demonstrator's spoiling and variation settings a demo file
/// is made with (herd-demos' `DemoOptions`; each 0 by default, the clean demonstrator).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoGenerator {
    /// Gaussian noise std added to every action \[0\]; finite, >= 0.
    #[serde(default)]
    pub action_noise: f32,
    /// Std (m) of per-episode waypoint offsets \[0\]; finite, >= 0.
    #[serde(default)]
    pub waypoint_jitter: f32,
    /// Std (m) of a per-episode horizontal offset of the grasp point alone (blocks held off
    /// centre, placed where they belong all the same) \[0\]; finite, >= 0.
    #[serde(default)]
    pub grasp_jitter: f32,
    /// Fraction of deliberately poor episodes \[0\]; in [0, 1].
    #[serde(default)]
    pub poor_fraction: f32,
    /// Only successful episodes kept \[false\].
    #[serde(default)]
    pub only_successful: bool,
    /// Each step records the action the demonstrator meant before `action_noise`, not the
    /// executed one (DART's labels, docs/demo-format.md) \[false\].
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub record_intended: bool,
}

impl DemoGenerator {
    /// The demonstrator options these settings stand for (what generates the file, and
    /// whose `DemoOptions::metadata` an existing file must have recorded).
    pub fn options(&self) -> herd_demos::DemoOptions {
        herd_demos::DemoOptions {
            action_noise: self.action_noise,
            waypoint_jitter: self.waypoint_jitter,
            grasp_jitter: self.grasp_jitter,
            poor_fraction: self.poor_fraction,
            only_successful: self.only_successful,
            record_intended: self.record_intended,
            ..Default::default()
        }
    }
}

/// The default `demos.reset_window`: reset states from anywhere in a demo.
fn whole_demo() -> [f32; 2] {
    [0.0, 1.0]
}

/// Zuo et al.'s integrated replay: each batch takes `replay`, `demo` and `good` fractions of
/// its rows from the three buffers (herd-buffers' [`MixProportions`]; `D_best`, the best
/// transition of each episode, stands in for `D_good` until `D_good` holds more), and the
/// runner's [`GoodThreshold`].
pub type IntegratedReplaySettings = Extended<MixProportions, GoodThreshold>;

/// Which self-generated transitions go to `D_good` (a key of `[demos.integrated_replay]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoodThreshold {
    /// A transition is good when its reward is above this (task units; −0.5 separates the
    /// sparse tasks' 0 from −1) [−0.5]; finite.
    pub reward_threshold: f32,
}

impl Default for GoodThreshold {
    fn default() -> Self {
        GoodThreshold {
            reward_threshold: -0.5,
        }
    }
}

/// Nair et al.'s behaviour cloning: herd-learner's [`BehaviourCloning`] (the weights and the
/// Q-filter) and the runner's [`BcSchedule`] (when λ2 decays and the filter starts).
pub type BehaviourCloningSettings = Extended<BehaviourCloning, BcSchedule>;

/// How behaviour cloning changes over a run (runner keys of `[demos.behaviour_cloning]`,
/// docs/nair.md): the demos teach the first grasps, and later they can hold back a policy
/// that has become better than them. The defaults keep λ2 and the filter fixed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BcSchedule {
    /// λ2 halves every `lambda2_half_life` epochs from epoch `decay_from` on, smoothly (it is
    /// set before every cycle); absent = constant λ2; finite, in (0, 1e6].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda2_half_life: Option<f32>,
    /// The epoch λ2 starts to decay at \[0\]; at most 1e9.
    pub decay_from: u64,
    /// With `q_filter = true`, the Q-filter acts from this epoch on; before it every demo row
    /// is cloned, while the critic is still learning what demo actions are worth \[0\]; at most
    /// 1e9.
    pub q_filter_from: u64,
}

impl BehaviourCloningSettings {
    /// The loss weights in force at `epoch` plus `fraction` (in [0, 1)) of the next epoch.
    pub fn at(&self, epoch: u64, fraction: f64) -> BehaviourCloning {
        let BcSchedule {
            lambda2_half_life,
            decay_from,
            q_filter_from,
        } = self.runner;
        let mut bc = self.library;
        if let Some(half_life) = lambda2_half_life {
            let elapsed = (epoch as f64 + fraction) - decay_from as f64;
            if elapsed > 0.0 {
                bc.lambda2 =
                    (f64::from(bc.lambda2) * 0.5f64.powf(elapsed / f64::from(half_life))) as f32;
            }
        }
        bc.q_filter &= epoch >= q_filter_from;
        bc
    }
}

/// Zuo et al.'s supervised critic loss: herd-learner's [`SupervisedCritic`] and the runner's
/// [`SupervisedSchedule`].
pub type SupervisedCriticSettings = Extended<SupervisedCritic, SupervisedSchedule>;

/// How long the supervised critic loss stays on (a key of `[demos.supervised_critic]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupervisedSchedule {
    /// Active during the first `xi_episodes` training episodes \[500\]; at most 1e9.
    pub xi_episodes: u64,
}

impl Default for SupervisedSchedule {
    fn default() -> Self {
        SupervisedSchedule { xi_episodes: 500 }
    }
}

/// A library's settings `L` and the runner's own keys `R`, read from and written to one TOML
/// table. serde's `flatten` would let unknown keys through (it cannot be combined with
/// `deny_unknown_fields`), so the table is split by hand: the keys `R` declares go to `R`,
/// every other key to `L`, and both refuse what they do not know.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extended<L, R> {
    /// The library's settings.
    pub library: L,
    /// The runner's keys.
    pub runner: R,
}

impl<L: Default, R: Default> Default for Extended<L, R> {
    fn default() -> Self {
        Extended {
            library: L::default(),
            runner: R::default(),
        }
    }
}

impl<'de, L: DeserializeOwned, R: DeserializeOwned> Deserialize<'de> for Extended<L, R> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let mut table = toml::Table::deserialize(deserializer)?;
        let own = struct_fields::<R>();
        let runner: toml::Table = own
            .iter()
            .filter_map(|key| table.remove(*key).map(|v| (key.to_string(), v)))
            .collect();
        let library = L::deserialize(table).map_err(|e| {
            let message = e.to_string();
            let message = message.trim_end();
            if message.starts_with("unknown field") {
                D::Error::custom(format!("{message}, or the runner's `{}`", own.join("`, `")))
            } else {
                D::Error::custom(message)
            }
        })?;
        let runner =
            R::deserialize(runner).map_err(|e| D::Error::custom(e.to_string().trim_end()))?;
        Ok(Extended { library, runner })
    }
}

impl<L: Serialize, R: Serialize> Serialize for Extended<L, R> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error as _;
        let mut table = toml::Table::try_from(&self.library).map_err(S::Error::custom)?;
        table.extend(toml::Table::try_from(&self.runner).map_err(S::Error::custom)?);
        table.serialize(serializer)
    }
}

/// The field names the struct `T` deserialises (what serde's derive hands to
/// `deserialize_struct`), read by a deserializer that only records them.
fn struct_fields<T: DeserializeOwned>() -> &'static [&'static str] {
    struct Probe(Option<&'static [&'static str]>);
    impl<'de> Deserializer<'de> for &mut Probe {
        type Error = serde::de::value::Error;
        fn deserialize_any<V: serde::de::Visitor<'de>>(
            self,
            _: V,
        ) -> Result<V::Value, Self::Error> {
            Err(Self::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: serde::de::Visitor<'de>>(
            self,
            _name: &'static str,
            fields: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            self.0 = Some(fields);
            Err(Self::Error::custom("fields recorded"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
            ignored_any
        }
    }
    let mut probe = Probe(None);
    // The probe always fails; what it recorded is the answer.
    let _ = T::deserialize(&mut probe);
    probe.0.unwrap_or(&[])
}

/// Which environment, with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
// One value per run, read once: the arm variant's size costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
pub enum EnvConfig {
    /// Gymnasium Pendulum-v1.
    Pendulum,
    /// Bit flipping with `n` bits, 1..=1024.
    BitFlip {
        /// Number of bits, 1..=1024.
        n: usize,
    },
    /// The 2-D driving track (Zuo et al.'s testbed stand-in), `max_steps` per episode
    /// (1..=100,000).
    Driving {
        /// Time limit of an episode, steps.
        #[serde(default = "default_driving_steps")]
        max_steps: usize,
    },
    /// The simulated arm (herd-sim): `task = "pick_place"` etc., every other key of
    /// `herd_sim::ArmEnvConfig` allowed. The runner bounds its sizes: the episode limit
    /// (`max_episode_steps` plus Stack's extra steps) 1..=100,000 steps,
    /// `physics.substeps` and `physics.solver_iterations` 1..=1000.
    Arm(herd_sim::ArmEnvConfig),
}

/// Episode length of the driving track when a config or `gen-demos --task driving` gives none.
pub const DEFAULT_DRIVING_STEPS: usize = 1000;

fn default_driving_steps() -> usize {
    DEFAULT_DRIVING_STEPS
}

/// The learner and its hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AlgoConfig {
    /// DDPG (optionally TD3) for continuous actions.
    Ddpg {
        /// Hidden widths [256, 256, 256] (reference); at most 8 layers of 1..=4096 units.
        #[serde(default = "default_hidden")]
        hidden: Vec<usize>,
        /// Actor Adam learning rate [1e-3]; finite, in (0, 1].
        #[serde(default = "default_actor_lr")]
        actor_lr: f32,
        /// Critic Adam learning rate [1e-3]; finite, in (0, 1].
        #[serde(default = "default_critic_lr")]
        critic_lr: f32,
        /// Discount; default `1 − 1/T` with T the episode length (reference); in (0, 1).
        gamma: Option<f32>,
        /// Target update factor [0.95 per cycle] (reference); in [0, 1].
        #[serde(default = "default_polyak")]
        polyak: f32,
        /// When the targets move \[cycle\] (reference); `update` for SB3-style soft updates.
        #[serde(default)]
        target_update: TargetUpdate,
        /// Weight of `mean (π/max_u)²` in the actor loss [1.0] (reference); in [0, 1e6].
        #[serde(default = "default_action_l2")]
        action_l2: f32,
        /// Clip the critic target to `[−1/(1−γ), 0]` [true] (reference, sparse rewards).
        #[serde(default = "default_clip_target")]
        clip_target: bool,
        /// Normalise inputs [true] (reference); false only clips at ±200.
        #[serde(default = "default_normalize")]
        normalize: bool,
        /// Use TD3's twin critics, target smoothing and delayed actor [false].
        #[serde(default)]
        td3: bool,
        /// Stack only: append to every input row the position of the first block not at its
        /// goal relative to the gripper, and its goal relative to it, computed for the goal
        /// the row is trained or acted with (after relabelling) [false] (docs/harder-tasks.md).
        #[serde(default)]
        focus_features: bool,
        /// With `focus_features`: also append the focus block's position relative to the top
        /// of the block beneath it in the tower (zeros for the bottom block) [false]
        /// (docs/harder-tasks.md).
        #[serde(default)]
        focus_below: bool,
    },
    /// DQN for discrete actions.
    Dqn {
        /// Hidden widths \[256\] (HER paper's bit-flipping network); at most 8 layers of
        /// 1..=4096 units.
        #[serde(default = "default_dqn_hidden")]
        hidden: Vec<usize>,
        /// Adam learning rate [1e-3]; finite, in (0, 1].
        #[serde(default = "default_dqn_lr")]
        lr: f32,
        /// Discount; default `1 − 1/T`; in (0, 1).
        gamma: Option<f32>,
        /// Target update factor per cycle [0.95]; in [0, 1].
        #[serde(default = "default_dqn_polyak")]
        polyak: f32,
        /// Double DQN [true].
        #[serde(default = "yes")]
        double_dqn: bool,
        /// Huber loss instead of squared error [true].
        #[serde(default = "yes")]
        huber: bool,
        /// Clip the target to `[−1/(1−γ), 0]` [true].
        #[serde(default = "yes")]
        clip_target: bool,
        /// Normalise inputs [true].
        #[serde(default = "yes")]
        normalize: bool,
    },
}

/// When target networks are moved toward the main networks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TargetUpdate {
    /// Once per cycle, after the cycle's updates (reference).
    #[default]
    Cycle,
    /// After every update.
    Update,
}

/// herd-learner's reference DDPG settings, the source of the `[algo] kind = "ddpg"` defaults
/// (the dimensions and episode length given here do not reach any of them).
fn reference_ddpg() -> DdpgConfig {
    DdpgConfig::reference(1, 0, 1, 2)
}
fn default_hidden() -> Vec<usize> {
    reference_ddpg().hidden
}
fn default_actor_lr() -> f32 {
    reference_ddpg().actor_lr
}
fn default_critic_lr() -> f32 {
    reference_ddpg().critic_lr
}
fn default_polyak() -> f32 {
    reference_ddpg().polyak
}
fn default_action_l2() -> f32 {
    reference_ddpg().action_l2
}
fn default_clip_target() -> bool {
    reference_ddpg().target_clip.is_some()
}
fn default_normalize() -> bool {
    NormSettings::default().enabled
}
fn default_dqn_hidden() -> Vec<usize> {
    vec![256]
}
fn default_dqn_lr() -> f32 {
    1e-3
}
fn default_dqn_polyak() -> f32 {
    0.95
}
fn yes() -> bool {
    true
}
fn is_true(value: &bool) -> bool {
    *value
}

/// Exploration during training rollouts (evaluation is always noise-free).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exploration {
    /// `gaussian` (reference) or `ou` (Ornstein–Uhlenbeck).
    #[serde(default)]
    pub noise: NoiseKind,
    /// Noise scale as a fraction of `max_u` [0.2] (reference `noise_eps`; OU's σ); in [0, 10].
    #[serde(default = "default_noise_eps")]
    pub noise_eps: f32,
    /// Probability of a uniform random action [0.3] (reference `random_eps`; DQN's ε); in
    /// [0, 1].
    #[serde(default = "default_random_eps")]
    pub random_eps: f32,
    /// OU mean-reversion rate θ [0.15]; in [0, 1].
    #[serde(default = "default_ou_theta")]
    pub ou_theta: f32,
    /// Uniform random actions for the first `warmup_steps` environment steps \[0\]; at most 1e9.
    #[serde(default)]
    pub warmup_steps: u64,
}

impl Default for Exploration {
    fn default() -> Self {
        Exploration {
            noise: NoiseKind::Gaussian,
            noise_eps: default_noise_eps(),
            random_eps: default_random_eps(),
            ou_theta: default_ou_theta(),
            warmup_steps: 0,
        }
    }
}

fn default_noise_eps() -> f32 {
    0.2
}
fn default_random_eps() -> f32 {
    0.3
}
fn default_ou_theta() -> f32 {
    0.15
}

/// Exploration noise process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    /// Independent Gaussian noise each step.
    #[default]
    Gaussian,
    /// Ornstein–Uhlenbeck noise (temporally correlated), as Zuo et al. use.
    Ou,
}

/// Epoch / cycle / batch accounting (reference loop).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Training {
    /// Epochs \[50\]; 1..=100,000.
    #[serde(default = "default_epochs")]
    pub n_epochs: usize,
    /// Cycles per epoch \[50\]; 1..=10,000.
    #[serde(default = "default_cycles")]
    pub n_cycles: usize,
    /// Parallel environments; each cycle collects `rollouts_per_env` episodes from each \[2\];
    /// 1..=256.
    #[serde(default = "default_n_envs")]
    pub n_envs: usize,
    /// Episodes per environment per cycle (reference `rollout_batch_size`) \[1\]; 1..=256.
    #[serde(default = "one")]
    pub rollouts_per_env: usize,
    /// Gradient updates per cycle \[40\]; 1..=100,000.
    #[serde(default = "default_batches")]
    pub n_batches: usize,
    /// Rows per update \[256\]; 1..=65,536.
    #[serde(default = "default_batch_size")]
    pub batch_size: usize,
    /// Replay capacity in transitions \[1e6\]; 1..=10,000,000.
    #[serde(default = "default_buffer")]
    pub buffer_size: usize,
    /// Deterministic test episodes per epoch \[10\]; 1..=10,000 (at least one: `best` is
    /// chosen on their success rate).
    #[serde(default = "default_test")]
    pub n_test_rollouts: usize,
    /// Seed of everything \[0\]; `--seed` overrides it.
    #[serde(default)]
    pub seed: u64,
    /// Threads for the matrix products and the environment steps \[1\]; 1..=256.
    #[serde(default = "one")]
    pub threads: usize,
    /// A checkpoint every `save_every` epochs besides `latest` and `best` \[5\] (reference);
    /// 1..=100,000.
    #[serde(default = "default_save_every")]
    pub save_every: usize,
    /// The resume state (`state.herd`) is written every `state_every` epochs \[1\]; 0 writes
    /// it only at the start and when the run is stopped.
    #[serde(default = "one")]
    pub state_every: usize,
}

impl Default for Training {
    fn default() -> Self {
        toml::from_str("").expect("every training field has a default")
    }
}

fn default_epochs() -> usize {
    50
}
fn default_cycles() -> usize {
    50
}
fn default_n_envs() -> usize {
    2
}
fn one() -> usize {
    1
}
fn default_batches() -> usize {
    40
}
fn default_batch_size() -> usize {
    256
}
fn default_buffer() -> usize {
    1_000_000
}
fn default_test() -> usize {
    10
}
fn default_save_every() -> usize {
    5
}

/// Where the bundled robot lived before it moved into herd-sim (`crates/sim/robots/`). Configs
/// and checkpoints written before name this path; the file moved byte for byte (its
/// `robot_sha256` is unchanged), so when nothing exists at such a path any more it means the
/// bundled robot.
const LEGACY_ROBOT_PATH: &str = "configs/robots/panda.urdf";

impl TrainConfig {
    /// Parses TOML text; `source` names the file in errors.
    pub fn from_toml(text: &str, source: &Path) -> Result<Self, RunError> {
        let mut config: TrainConfig = toml::from_str(text).map_err(|e| RunError::ConfigSource {
            file: source.to_path_buf(),
            context: String::new(),
            source: Box::new(e),
        })?;
        if let EnvConfig::Arm(arm) = &mut config.env
            && arm
                .robot
                .urdf
                .as_deref()
                .is_some_and(|p| p.ends_with(LEGACY_ROBOT_PATH) && !p.exists())
        {
            arm.robot.urdf = None;
        }
        config.validate(source)?;
        Ok(config)
    }

    /// Reads and parses a config file. A top-level `base = "other.toml"` (relative to the
    /// file) names a config this one inherits from: the base is loaded first (it may have a
    /// base of its own; a cycle is refused, naming the files), then this file's keys are merged
    /// in table by table, a value replacing the base's value of the same key. An arm
    /// `[env.robot] urdf` is resolved relative to the file that names it.
    pub fn load(path: &Path) -> Result<Self, RunError> {
        let text = read_config_text(path)?;
        let table = parse_table(&text, path)?;
        if !table.contains_key("base") && robot_urdf(&table).is_none() {
            // Nothing to merge or resolve: parse the text itself, so that errors quote it.
            return Self::from_toml(&text, path);
        }
        let merged = load_table(path, &mut Vec::new())?;
        let text = toml::to_string(&merged).map_err(|e| RunError::ConfigSource {
            file: path.to_path_buf(),
            context: "the config merged with its base does not serialise: ".into(),
            source: Box::new(e),
        })?;
        const RESOLVED: &str = "(in the config as resolved from its `base` files)";
        Self::from_toml(&text, path).map_err(|e| match e {
            RunError::Config { file, message } => RunError::Config {
                file,
                message: format!("{message} {RESOLVED}"),
            },
            RunError::ConfigSource {
                file,
                context,
                source,
            } => RunError::ConfigSource {
                file,
                context: format!("{RESOLVED} {context}"),
                source,
            },
            other => other,
        })
    }

    /// The config as TOML (stored in run directories and checkpoints).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("configs serialise")
    }

    /// Checks every value against its documented range, after parsing: sizes have an upper
    /// bound (see each field's doc comment and the `MAX_*` constants), rates and factors are
    /// finite and in range. An error names the file, the section, the key and its value, e.g.
    /// `configs/x.toml: [training] batch_size = 0: must be in 1..=65536`.
    pub fn validate(&self, source: &Path) -> Result<(), RunError> {
        let fail = |field: &str, value: String, reason: String| -> Result<(), RunError> {
            let (section, key) = field.rsplit_once('.').unwrap_or(("", field));
            Err(RunError::Config {
                file: source.to_path_buf(),
                message: format!("[{section}] {key} = {value}: {reason}"),
            })
        };
        let size = |field: &str, value: usize, max: usize| {
            if (1..=max).contains(&value) {
                Ok(())
            } else {
                fail(field, value.to_string(), format!("must be in 1..={max}"))
            }
        };
        let at_most = |field: &str, value: u64, max: u64| {
            if value <= max {
                Ok(())
            } else {
                fail(field, value.to_string(), format!("must be at most {max}"))
            }
        };
        // `lo` and `hi` bound `value`; `open` excludes `lo` (e.g. a learning rate of 0).
        let real = |field: &str, value: f32, lo: f32, hi: f32, open: bool| {
            let inside =
                value.is_finite() && value <= hi && if open { value > lo } else { value >= lo };
            if inside {
                Ok(())
            } else {
                let low = if open { "(" } else { "[" };
                fail(
                    field,
                    value.to_string(),
                    format!("must be a finite number in {low}{lo}, {hi}]"),
                )
            }
        };

        // [env]
        match &self.env {
            EnvConfig::Pendulum => {}
            EnvConfig::BitFlip { n } => {
                size("env.n", *n, MAX_BITS)?;
            }
            EnvConfig::Driving { max_steps } => {
                size("env.max_steps", *max_steps, MAX_EPISODE_STEPS)?;
            }
            EnvConfig::Arm(arm) => {
                size(
                    "env.max_episode_steps",
                    arm.max_episode_steps,
                    MAX_EPISODE_STEPS,
                )?;
                at_most(
                    "env.extra_steps_per_block",
                    arm.extra_steps_per_block as u64,
                    MAX_EPISODE_STEPS as u64,
                )?;
                size("env.physics.substeps", arm.physics.substeps, MAX_SUBSTEPS)?;
                size(
                    "env.physics.solver_iterations",
                    arm.physics.solver_iterations,
                    MAX_SUBSTEPS,
                )?;
                arm.validate().map_err(|e| RunError::ConfigSource {
                    file: source.to_path_buf(),
                    context: "[env] ".into(),
                    source: Box::new(e),
                })?;
                let steps = arm.episode_steps();
                if steps > MAX_EPISODE_STEPS {
                    return fail(
                        "env.max_episode_steps",
                        arm.max_episode_steps.to_string(),
                        format!(
                            "with extra_steps_per_block = {} the episode limit is {steps} steps, more than {MAX_EPISODE_STEPS}",
                            arm.extra_steps_per_block
                        ),
                    );
                }
            }
        }

        // [algo]
        let hidden_ok = |hidden: &[usize]| {
            if hidden.len() > MAX_DEPTH {
                return fail(
                    "algo.hidden",
                    format!("{hidden:?}"),
                    format!("at most {MAX_DEPTH} hidden layers"),
                );
            }
            match hidden.iter().find(|w| !(1..=MAX_WIDTH).contains(*w)) {
                Some(w) => fail(
                    "algo.hidden",
                    format!("{hidden:?}"),
                    format!("width {w}: every width must be in 1..={MAX_WIDTH}"),
                ),
                None => Ok(()),
            }
        };
        let gamma_ok = |gamma: Option<f32>| match gamma {
            Some(g) if !(g.is_finite() && g > 0.0 && g < 1.0) => fail(
                "algo.gamma",
                g.to_string(),
                "must be a finite number in (0, 1)".into(),
            ),
            _ => Ok(()),
        };
        match &self.algo {
            AlgoConfig::Ddpg {
                hidden,
                actor_lr,
                critic_lr,
                gamma,
                polyak,
                action_l2,
                focus_features,
                focus_below,
                ..
            } => {
                hidden_ok(hidden)?;
                real("algo.actor_lr", *actor_lr, 0.0, 1.0, true)?;
                real("algo.critic_lr", *critic_lr, 0.0, 1.0, true)?;
                gamma_ok(*gamma)?;
                real("algo.polyak", *polyak, 0.0, 1.0, false)?;
                real("algo.action_l2", *action_l2, 0.0, MAX_WEIGHT, false)?;
                let stack =
                    matches!(&self.env, EnvConfig::Arm(arm) if arm.task == herd_sim::Task::Stack);
                if *focus_features && !stack {
                    return fail(
                        "algo.focus_features",
                        "true".into(),
                        "needs the stack task ([env] task = \"stack\")".into(),
                    );
                }
                if *focus_below && !*focus_features {
                    return fail(
                        "algo.focus_below",
                        "true".into(),
                        "adds to the focus features ([algo] focus_features = true)".into(),
                    );
                }
            }
            AlgoConfig::Dqn {
                hidden,
                lr,
                gamma,
                polyak,
                ..
            } => {
                hidden_ok(hidden)?;
                real("algo.lr", *lr, 0.0, 1.0, true)?;
                gamma_ok(*gamma)?;
                real("algo.polyak", *polyak, 0.0, 1.0, false)?;
            }
        }

        // [her]
        real("her.replay_k", self.her.replay_k, 0.0, MAX_REPLAY_K, false)?;
        if let Some(moved) = self.her.relabel_only_if_object_moved {
            real("her.relabel_only_if_moved", moved, 0.0, f32::MAX, false)?;
        }

        // [exploration]
        let x = &self.exploration;
        real("exploration.noise_eps", x.noise_eps, 0.0, MAX_NOISE, false)?;
        real("exploration.random_eps", x.random_eps, 0.0, 1.0, false)?;
        real("exploration.ou_theta", x.ou_theta, 0.0, 1.0, false)?;
        at_most("exploration.warmup_steps", x.warmup_steps, MAX_STEPS)?;

        // [training]
        let t = &self.training;
        size("training.n_epochs", t.n_epochs, MAX_EPOCHS)?;
        size("training.n_cycles", t.n_cycles, MAX_CYCLES)?;
        size("training.n_envs", t.n_envs, MAX_ENVS)?;
        size("training.rollouts_per_env", t.rollouts_per_env, MAX_ENVS)?;
        size("training.n_batches", t.n_batches, MAX_BATCHES)?;
        size("training.batch_size", t.batch_size, MAX_BATCH_SIZE)?;
        size("training.buffer_size", t.buffer_size, MAX_BUFFER_SIZE)?;
        size(
            "training.n_test_rollouts",
            t.n_test_rollouts,
            MAX_TEST_ROLLOUTS,
        )?;
        size("training.threads", t.threads, MAX_THREADS)?;
        size("training.save_every", t.save_every, MAX_EPOCHS)?;

        // [demos]
        if let Some(d) = &self.demos {
            if matches!(self.algo, AlgoConfig::Dqn { .. }) {
                return fail(
                    "demos.file",
                    format!("{:?}", d.file.display().to_string()),
                    "learning from demonstrations needs `[algo] kind = \"ddpg\"`".into(),
                );
            }
            if let Some(n) = d.n_demos {
                size("demos.n_demos", n, MAX_DEMOS)?;
            }
            if let Some(n) = d.demo_batch_size
                && n >= t.batch_size
            {
                return fail(
                    "demos.demo_batch_size",
                    n.to_string(),
                    format!(
                        "must be smaller than [training] batch_size = {}",
                        t.batch_size
                    ),
                );
            }
            real("demos.reset_fraction", d.reset_fraction, 0.0, 1.0, false)?;
            if let Some(g) = &d.generator {
                if !matches!(self.env, EnvConfig::Arm(_)) {
                    return fail(
                        "demos.generator",
                        "{ … }".into(),
                        "the demonstrator settings apply to the arm's scripted demonstrator only"
                            .into(),
                    );
                }
                if let Err(herd_demos::DemoError::Option {
                    field,
                    expected,
                    found,
                }) = g.options().validate()
                {
                    return fail(
                        &format!("demos.generator.{field}"),
                        found,
                        format!("expected {expected}"),
                    );
                }
            }
            let [lo, hi] = d.reset_window;
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 1.0) {
                return fail(
                    "demos.reset_window",
                    format!("{:?}", d.reset_window),
                    "must be [lo, hi] with 0 <= lo < hi <= 1".into(),
                );
            }
            if let Some(Extended {
                library: bc,
                runner: schedule,
            }) = &d.behaviour_cloning
            {
                real(
                    "demos.behaviour_cloning.lambda1",
                    bc.lambda1,
                    0.0,
                    MAX_WEIGHT,
                    false,
                )?;
                real(
                    "demos.behaviour_cloning.lambda2",
                    bc.lambda2,
                    0.0,
                    MAX_WEIGHT,
                    false,
                )?;
                if let Some(half_life) = schedule.lambda2_half_life {
                    real(
                        "demos.behaviour_cloning.lambda2_half_life",
                        half_life,
                        0.0,
                        MAX_WEIGHT,
                        true,
                    )?;
                }
                at_most(
                    "demos.behaviour_cloning.decay_from",
                    schedule.decay_from,
                    MAX_STEPS,
                )?;
                at_most(
                    "demos.behaviour_cloning.q_filter_from",
                    schedule.q_filter_from,
                    MAX_STEPS,
                )?;
                if schedule.q_filter_from > 0 && !bc.q_filter {
                    return fail(
                        "demos.behaviour_cloning.q_filter_from",
                        schedule.q_filter_from.to_string(),
                        "needs q_filter = true (it says when the filter starts)".into(),
                    );
                }
                if schedule.lambda2_half_life.is_none() && schedule.decay_from > 0 {
                    return fail(
                        "demos.behaviour_cloning.decay_from",
                        schedule.decay_from.to_string(),
                        "needs lambda2_half_life (it says when λ2 starts to decay)".into(),
                    );
                }
            }
            if !d.relabel && d.integrated_replay.is_some() {
                return fail(
                    "demos.relabel",
                    "false".into(),
                    "applies to the demo rows of the plain demo buffer, not to integrated_replay"
                        .into(),
                );
            }
            if let Some(sc) = &d.supervised_critic {
                real(
                    "demos.supervised_critic.epsilon",
                    sc.library.epsilon,
                    0.0,
                    MAX_WEIGHT,
                    false,
                )?;
                real(
                    "demos.supervised_critic.margin",
                    sc.library.margin,
                    0.0,
                    MAX_WEIGHT,
                    false,
                )?;
                real(
                    "demos.supervised_critic.lambda",
                    sc.library.lambda,
                    0.0,
                    MAX_WEIGHT,
                    false,
                )?;
                at_most(
                    "demos.supervised_critic.xi_episodes",
                    sc.runner.xi_episodes,
                    MAX_STEPS,
                )?;
            }
            if let Some(Extended {
                library: mix,
                runner: good,
            }) = &d.integrated_replay
            {
                real(
                    "demos.integrated_replay.replay",
                    mix.replay,
                    0.0,
                    1.0,
                    false,
                )?;
                real("demos.integrated_replay.demo", mix.demo, 0.0, 1.0, false)?;
                real("demos.integrated_replay.good", mix.good, 0.0, 1.0, false)?;
                let sum = mix.replay + mix.demo + mix.good;
                if (sum - 1.0).abs() > 1e-4 {
                    return fail(
                        "demos.integrated_replay.replay",
                        mix.replay.to_string(),
                        format!("replay + demo + good must be 1, found {sum}"),
                    );
                }
                real(
                    "demos.integrated_replay.reward_threshold",
                    good.reward_threshold,
                    f32::MIN,
                    f32::MAX,
                    false,
                )?;
            }
        }

        match (&self.env, &self.algo) {
            (EnvConfig::BitFlip { .. }, AlgoConfig::Ddpg { .. }) => fail(
                "algo.kind",
                "\"ddpg\"".into(),
                "bit flipping has discrete actions: use `dqn`".into(),
            ),
            (
                EnvConfig::Pendulum | EnvConfig::Driving { .. } | EnvConfig::Arm(_),
                AlgoConfig::Dqn { .. },
            ) => fail(
                "algo.kind",
                "\"dqn\"".into(),
                "this environment has continuous actions: use `ddpg`".into(),
            ),
            _ => Ok(()),
        }
    }
}

fn read_config_text(path: &Path) -> Result<String, RunError> {
    std::fs::read_to_string(path).map_err(|source| RunError::Io {
        path: path.to_path_buf(),
        action: "reading the config",
        source,
    })
}

fn parse_table(text: &str, path: &Path) -> Result<toml::Table, RunError> {
    text.parse::<toml::Table>()
        .map_err(|e| RunError::ConfigSource {
            file: path.to_path_buf(),
            context: String::new(),
            source: Box::new(e),
        })
}

/// `env.robot.urdf` of a config table, if it names one.
fn robot_urdf(table: &toml::Table) -> Option<&toml::Value> {
    table.get("env")?.get("robot")?.get("urdf")
}

/// The table of the config file `path` with its `base` chain merged in and its robot path
/// resolved against its directory; `chain` holds the files being loaded (cycle check).
fn load_table(path: &Path, chain: &mut Vec<PathBuf>) -> Result<toml::Table, RunError> {
    let config_error = |message: String| RunError::Config {
        file: path.to_path_buf(),
        message,
    };
    // Canonical paths identify a file however it is reached; a file that cannot be
    // canonicalised does not exist, which reading it reports.
    let identity = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    if let Some(first) = chain.iter().position(|p| *p == identity) {
        let cycle: Vec<String> = chain[first..]
            .iter()
            .chain(std::iter::once(&identity))
            .map(|p| p.display().to_string())
            .collect();
        return Err(config_error(format!(
            "`base` files form a cycle: {}",
            cycle.join(" -> ")
        )));
    }
    let text = read_config_text(path)?;
    let mut table = parse_table(&text, path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    if let Some(toml::Value::Table(env)) = table.get_mut("env")
        && let Some(toml::Value::Table(robot)) = env.get_mut("robot")
        && let Some(urdf) = robot.get_mut("urdf")
    {
        let toml::Value::String(name) = urdf else {
            return Err(config_error(
                "field `env.robot.urdf`: expected a path string".into(),
            ));
        };
        let resolved = dir.join(&*name);
        *name = resolved.to_str().map(str::to_string).ok_or_else(|| {
            config_error("field `env.robot.urdf`: the resolved path is not UTF-8".into())
        })?;
    }
    let Some(base) = table.remove("base") else {
        return Ok(table);
    };
    let toml::Value::String(base) = base else {
        return Err(config_error(
            "field `base`: expected the path of a config file, relative to this one".into(),
        ));
    };
    chain.push(identity);
    let mut merged = load_table(&dir.join(base), chain)?;
    chain.pop();
    merge_tables(&mut merged, table);
    Ok(merged)
}

/// Merges `over` into `base`: a table merges with a table key by key (recursively), any other
/// value replaces the base's value.
fn merge_tables(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(into)), toml::Value::Table(from)) => merge_tables(into, from),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// Upper bound of every size in a config; each field's doc comment repeats its bound. They
/// keep a typo (`hidden = [100000000]`) from becoming an allocation of the machine's memory
/// or a run of years, while leaving an order of magnitude or more above every shipped config.
pub const MAX_EPISODE_STEPS: usize = 100_000;
/// Bits of the bit-flipping environment (`[env] n`).
pub const MAX_BITS: usize = 1024;
/// Physics substeps and solver iterations per control step.
pub const MAX_SUBSTEPS: usize = 1000;
/// Hidden layers of a network.
pub const MAX_DEPTH: usize = 8;
/// Units of one hidden layer.
pub const MAX_WIDTH: usize = 4096;
/// Epochs of a run (and `save_every`).
pub const MAX_EPOCHS: usize = 100_000;
/// Cycles per epoch.
pub const MAX_CYCLES: usize = 10_000;
/// Parallel environments, and episodes per environment per cycle.
pub const MAX_ENVS: usize = 256;
/// Gradient updates per cycle.
pub const MAX_BATCHES: usize = 100_000;
/// Rows per update.
pub const MAX_BATCH_SIZE: usize = 65_536;
/// Replay capacity in transitions.
pub const MAX_BUFFER_SIZE: usize = 10_000_000;
/// Test episodes per epoch.
pub const MAX_TEST_ROLLOUTS: usize = 10_000;
/// Threads.
pub const MAX_THREADS: usize = 256;
/// Demos taken from the file.
pub const MAX_DEMOS: usize = 1_000_000;
/// Environment steps and episodes counted in a config (warm-up, Zuo's `xi_episodes`).
pub const MAX_STEPS: u64 = 1_000_000_000;
/// Loss weights and margins (`action_l2`, `lambda1`, `lambda2`, Zuo's `epsilon`, `margin`,
/// `lambda`).
pub const MAX_WEIGHT: f32 = 1e6;
/// Relabelled goals per real goal (`replay_k`).
pub const MAX_REPLAY_K: f32 = 1000.0;
/// Exploration noise scale as a fraction of `max_u`.
pub const MAX_NOISE: f32 = 10.0;

/// Where a run writes its outputs: `runs/<config stem>-s<seed>` unless given.
pub fn default_run_dir(config_path: &Path, seed: u64) -> PathBuf {
    let stem = config_path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("run");
    PathBuf::from("runs").join(format!("{stem}-s{seed}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[env]\nkind = \"pendulum\"\n[algo]\nkind = \"ddpg\"\n";

    #[test]
    fn defaults_are_the_reference() {
        let c = TrainConfig::from_toml(MINIMAL, Path::new("x.toml")).unwrap();
        assert_eq!(c.training.n_cycles, 50);
        assert_eq!(c.training.n_batches, 40);
        assert_eq!(c.her.replay_k, 4.0);
        assert_eq!(c.exploration.random_eps, 0.3);
        let back = TrainConfig::from_toml(&c.to_toml(), Path::new("y.toml")).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn focus_features_are_for_the_stack_task_only() {
        let stack = "[env]\nkind = \"arm\"\ntask = \"stack\"\n[algo]\nkind = \"ddpg\"\nfocus_features = true\n";
        let c = TrainConfig::from_toml(stack, Path::new("s.toml")).unwrap();
        assert!(matches!(
            c.algo,
            AlgoConfig::Ddpg {
                focus_features: true,
                ..
            }
        ));
        let push = stack.replace("\"stack\"", "\"push\"");
        let err = TrainConfig::from_toml(&push, Path::new("configs/p.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("configs/p.toml") && err.contains("[algo] focus_features = true"),
            "{err}"
        );
    }

    #[test]
    fn focus_below_needs_the_focus_features() {
        let stack = "[env]\nkind = \"arm\"\ntask = \"stack\"\n[algo]\nkind = \"ddpg\"\nfocus_below = true\n";
        let err = TrainConfig::from_toml(stack, Path::new("configs/b.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("configs/b.toml") && err.contains("[algo] focus_below = true"),
            "{err}"
        );
        let both = stack.replace("focus_below", "focus_features = true\nfocus_below");
        let c = TrainConfig::from_toml(&both, Path::new("s.toml")).unwrap();
        assert!(matches!(
            c.algo,
            AlgoConfig::Ddpg {
                focus_features: true,
                focus_below: true,
                ..
            }
        ));
    }

    #[test]
    fn demo_generator_values_are_checked_as_herd_demos_checks_them() {
        let arm = "[env]\nkind = \"arm\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n\
                   [demos.generator]\n";
        for (key, value) in [
            ("grasp_jitter", "-0.01"),
            ("waypoint_jitter", "nan"),
            ("action_noise", "inf"),
            ("poor_fraction", "1.5"),
            ("record_intended", "true"),
        ] {
            let text = format!("{arm}{key} = {value}\n");
            let err = TrainConfig::from_toml(&text, Path::new("configs/g.toml"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("configs/g.toml")
                    && err.contains(&format!("[demos.generator] {key} =")),
                "{key}: {err}"
            );
        }
        let text = format!("{arm}grasp_jitter = 0.008\nonly_successful = true\n");
        let c = TrainConfig::from_toml(&text, Path::new("g.toml")).unwrap();
        let options = c.demos.unwrap().generator.unwrap().options();
        assert_eq!(
            (options.grasp_jitter, options.only_successful),
            (0.008, true)
        );
    }

    #[test]
    fn demo_relabelling_is_on_by_default_and_off_only_for_the_plain_demo_buffer() {
        let arm = "[env]\nkind = \"arm\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n";
        let c = TrainConfig::from_toml(arm, Path::new("r.toml")).unwrap();
        let demos = c.demos.as_ref().unwrap();
        assert!(demos.relabel);
        // The default is not written into resolved configs (older runs' files stay as they were).
        assert!(!c.to_toml().contains("relabel"));
        let off = TrainConfig::from_toml(&format!("{arm}relabel = false\n"), Path::new("r.toml"));
        let off = off.unwrap();
        assert!(!off.demos.as_ref().unwrap().relabel);
        assert!(off.to_toml().contains("relabel = false"));
        let text =
            format!("{arm}relabel = false\n[demos.integrated_replay]\nreward_threshold = -0.2\n");
        let err = TrainConfig::from_toml(&text, Path::new("configs/r.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("configs/r.toml") && err.contains("[demos] relabel = false"),
            "{err}"
        );
    }

    #[test]
    fn unknown_key_names_file_and_field() {
        let text = format!("{MINIMAL}[training]\nn_epoch = 3\n");
        let err = TrainConfig::from_toml(&text, Path::new("configs/bad.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("configs/bad.toml"), "{err}");
        assert!(err.contains("n_epoch"), "{err}");
    }

    #[test]
    fn unknown_key_inside_tagged_section_is_refused() {
        let text = "[env]\nkind = \"pendulum\"\n[algo]\nkind = \"ddpg\"\nactor_lrr = 0.1\n";
        let err = TrainConfig::from_toml(text, Path::new("a.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("actor_lrr"), "{err}");
    }

    #[test]
    fn ill_typed_value_names_field() {
        let text = format!("{MINIMAL}[training]\nbatch_size = \"big\"\n");
        let err = TrainConfig::from_toml(&text, Path::new("b.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("b.toml") && err.contains("batch_size"),
            "{err}"
        );
    }

    #[test]
    fn arm_section_takes_sim_keys_and_refuses_strangers() {
        let ok = "[env]\nkind = \"arm\"\ntask = \"push\"\n[algo]\nkind = \"ddpg\"\n";
        let c = TrainConfig::from_toml(ok, Path::new("arm.toml")).unwrap();
        assert!(matches!(&c.env, EnvConfig::Arm(a) if a.task == herd_sim::Task::Push));
        assert_eq!(
            TrainConfig::from_toml(&c.to_toml(), Path::new("again.toml")).unwrap(),
            c
        );
        let bad = ok.replace("task = \"push\"", "task = \"push\"\ngripper_colour = 3");
        let err = TrainConfig::from_toml(&bad, Path::new("arm.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("arm.toml") && err.contains("gripper_colour"),
            "{err}"
        );
        let demos = format!("{ok}[demos]\nfile = \"d.mcap\"\nreset_fraction = 2.0\n");
        let err = TrainConfig::from_toml(&demos, Path::new("demo.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("[demos] reset_fraction = 2"), "{err}");
    }

    fn refusal(text: &str) -> String {
        TrainConfig::from_toml(text, Path::new("configs/bounds.toml"))
            .expect_err("the value should be refused")
            .to_string()
    }

    #[test]
    fn every_size_has_an_upper_bound_named_with_file_section_and_key() {
        for (section, key, value, bound) in [
            ("training", "batch_size", "0", "1..=65536"),
            ("training", "batch_size", "100000", "1..=65536"),
            ("training", "n_envs", "100000000", "1..=256"),
            ("training", "buffer_size", "100000000000", "1..=10000000"),
            ("training", "n_epochs", "1000000", "1..=100000"),
            ("training", "n_cycles", "1000000", "1..=10000"),
            ("training", "n_batches", "10000000", "1..=100000"),
            ("training", "rollouts_per_env", "0", "1..=256"),
            ("training", "n_test_rollouts", "0", "1..=10000"),
            ("training", "threads", "100000", "1..=256"),
            ("training", "save_every", "0", "1..=100000"),
        ] {
            let text = format!("{MINIMAL}[{section}]\n{key} = {value}\n");
            let err = refusal(&text);
            let expected =
                format!("configs/bounds.toml: [{section}] {key} = {value}: must be in {bound}");
            assert_eq!(err, expected);
        }
        let err =
            refusal("[env]\nkind = \"pendulum\"\n[algo]\nkind = \"ddpg\"\nhidden = [100000000]\n");
        assert!(
            err.contains("[algo] hidden = [100000000]") && err.contains("1..=4096"),
            "{err}"
        );
        let err = refusal(
            "[env]\nkind = \"pendulum\"\n[algo]\nkind = \"ddpg\"\nhidden = [8, 8, 8, 8, 8, 8, 8, 8, 8]\n",
        );
        assert!(err.contains("at most 8 hidden layers"), "{err}");
        let err = refusal("[env]\nkind = \"bit_flip\"\nn = 1000000000\n[algo]\nkind = \"dqn\"\n");
        assert_eq!(
            err,
            "configs/bounds.toml: [env] n = 1000000000: must be in 1..=1024"
        );
        let err = refusal("[env]\nkind = \"bit_flip\"\nn = 0\n[algo]\nkind = \"dqn\"\n");
        assert!(err.contains("[env] n = 0"), "{err}");
        let err = refusal("[env]\nkind = \"driving\"\nmax_steps = 0\n[algo]\nkind = \"ddpg\"\n");
        assert!(err.contains("[env] max_steps = 0"), "{err}");
    }

    #[test]
    fn a_huge_episode_limit_is_reported_as_itself_not_as_gamma() {
        let text = "[env]\nkind = \"arm\"\ntask = \"reach\"\nmax_episode_steps = 1000000000\n[algo]\nkind = \"ddpg\"\n";
        let err = refusal(text);
        assert_eq!(
            err,
            "configs/bounds.toml: [env] max_episode_steps = 1000000000: must be in 1..=100000"
        );
        assert!(!err.contains("gamma"), "{err}");
        // Stack's extra steps count toward the limit, without overflowing.
        let text = format!(
            "[env]\nkind = \"arm\"\ntask = \"stack\"\nextra_steps_per_block = {}\n[algo]\nkind = \"ddpg\"\n",
            i64::MAX
        );
        assert!(refusal(&text).contains("[env] extra_steps_per_block"));
        let text = "[env]\nkind = \"arm\"\ntask = \"stack\"\nn_blocks = 6\nmax_episode_steps = 99999\n[algo]\nkind = \"ddpg\"\n";
        let err = refusal(text);
        assert!(err.contains("the episode limit is 100249 steps"), "{err}");
    }

    #[test]
    fn rates_and_factors_must_be_finite_and_in_range() {
        for (key, value) in [
            ("actor_lr", "nan"),
            ("actor_lr", "inf"),
            ("actor_lr", "-0.001"),
            ("actor_lr", "0.0"),
            ("critic_lr", "nan"),
            ("critic_lr", "2.0"),
            ("gamma", "1.0"),
            ("gamma", "nan"),
            ("polyak", "1.5"),
            ("polyak", "-inf"),
            ("action_l2", "nan"),
        ] {
            let text =
                format!("[env]\nkind = \"pendulum\"\n[algo]\nkind = \"ddpg\"\n{key} = {value}\n");
            let err = refusal(&text);
            assert!(
                err.starts_with(&format!("configs/bounds.toml: [algo] {key} = ")),
                "{err}"
            );
            assert!(err.contains("must be a finite number in"), "{err}");
        }
        let err = refusal("[env]\nkind = \"bit_flip\"\nn = 8\n[algo]\nkind = \"dqn\"\nlr = nan\n");
        assert!(err.contains("[algo] lr = NaN"), "{err}");
        for (section, key, value) in [
            ("exploration", "noise_eps", "nan"),
            ("exploration", "noise_eps", "-0.1"),
            ("exploration", "random_eps", "1.5"),
            ("exploration", "ou_theta", "inf"),
            ("her", "replay_k", "nan"),
            ("her", "relabel_only_if_moved", "-1.0"),
        ] {
            let err = refusal(&format!("{MINIMAL}[{section}]\n{key} = {value}\n"));
            assert!(err.contains(&format!("[{section}] {key} = ")), "{err}");
        }
        let arm = "[env]\nkind = \"arm\"\ntask = \"push\"\n[algo]\nkind = \"ddpg\"\n";
        for (section, body, needle) in [
            (
                "demos",
                "reset_fraction = nan",
                "[demos] reset_fraction = NaN",
            ),
            ("demos", "n_demos = 0", "[demos] n_demos = 0"),
            (
                "demos.behaviour_cloning",
                "lambda2 = -1.0",
                "[demos.behaviour_cloning] lambda2 = -1",
            ),
            (
                "demos.behaviour_cloning",
                "lambda2_half_life = 0.0",
                "[demos.behaviour_cloning] lambda2_half_life = 0",
            ),
            (
                "demos.behaviour_cloning",
                "lambda2_half_life = nan",
                "[demos.behaviour_cloning] lambda2_half_life = NaN",
            ),
            (
                "demos.behaviour_cloning",
                "q_filter = false\nq_filter_from = 5",
                "[demos.behaviour_cloning] q_filter_from = 5: needs q_filter = true",
            ),
            (
                "demos.behaviour_cloning",
                "decay_from = 5",
                "[demos.behaviour_cloning] decay_from = 5: needs lambda2_half_life",
            ),
            (
                "demos.behaviour_cloning",
                "q_filter_from = 2000000000",
                "[demos.behaviour_cloning] q_filter_from = 2000000000",
            ),
            (
                "demos.supervised_critic",
                "margin = inf",
                "[demos.supervised_critic] margin = inf",
            ),
            (
                "demos.integrated_replay",
                "replay = 0.9",
                "replay + demo + good must be 1",
            ),
        ] {
            let text = if section == "demos" {
                format!("{arm}[demos]\nfile = \"d.mcap\"\n{body}\n")
            } else {
                format!("{arm}[demos]\nfile = \"d.mcap\"\n[{section}]\n{body}\n")
            };
            let err = refusal(&text);
            assert!(err.contains(needle), "{err}");
        }
    }

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn base_is_merged_table_by_table_and_resolved_relative_to_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(
            root,
            "arm.toml",
            "[env]\nkind = \"arm\"\ntask = \"push\"\n[algo]\nkind = \"ddpg\"\n\
             [training]\nn_epochs = 7\nbatch_size = 64\n",
        );
        let child = write(
            root,
            "sub/child.toml",
            "base = \"../arm.toml\"\n[env]\ntask = \"reach\"\n[training]\nn_epochs = 3\n",
        );
        let c = TrainConfig::load(&child).unwrap();
        let EnvConfig::Arm(arm) = &c.env else {
            panic!("{:?}", c.env)
        };
        assert_eq!(arm.task, herd_sim::Task::Reach);
        assert_eq!((c.training.n_epochs, c.training.batch_size), (3, 64));
        // The same keys written out in one file give the same config.
        let flat = write(
            root,
            "flat.toml",
            "[env]\nkind = \"arm\"\ntask = \"reach\"\n[algo]\nkind = \"ddpg\"\n\
             [training]\nn_epochs = 3\nbatch_size = 64\n",
        );
        assert_eq!(TrainConfig::load(&flat).unwrap(), c);

        // A robot file named in the base resolves against the base's directory, one named in
        // the child against the child's.
        write(
            root,
            "robot_base.toml",
            "[env]\nkind = \"arm\"\nrobot = { urdf = \"robots/a.urdf\" }\n[algo]\nkind = \"ddpg\"\n",
        );
        let inherits = write(root, "sub/inherits.toml", "base = \"../robot_base.toml\"\n");
        let c = TrainConfig::load(&inherits).unwrap();
        let EnvConfig::Arm(arm) = &c.env else {
            panic!()
        };
        // (`sub/../robot_base.toml` names the base, so its directory is `sub/..`.)
        assert_eq!(arm.robot.urdf, Some(root.join("sub/../robots/a.urdf")));
        let own = write(
            root,
            "sub/own.toml",
            "base = \"../robot_base.toml\"\n[env.robot]\nurdf = \"b.urdf\"\n",
        );
        let c = TrainConfig::load(&own).unwrap();
        let EnvConfig::Arm(arm) = &c.env else {
            panic!()
        };
        assert_eq!(arm.robot.urdf, Some(root.join("sub/b.urdf")));
    }

    #[test]
    fn base_cycles_and_missing_bases_are_refused_naming_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let a = write(dir.path(), "a.toml", "base = \"b.toml\"\n");
        write(
            dir.path(),
            "b.toml",
            &format!("base = \"a.toml\"\n{MINIMAL}"),
        );
        let err = TrainConfig::load(&a).unwrap_err().to_string();
        assert!(
            err.contains("cycle") && err.contains("a.toml") && err.contains("b.toml"),
            "{err}"
        );
        let selfish = write(dir.path(), "self.toml", "base = \"self.toml\"\n");
        let err = TrainConfig::load(&selfish).unwrap_err().to_string();
        assert!(err.contains("cycle") && err.contains("self.toml"), "{err}");
        let orphan = write(dir.path(), "orphan.toml", "base = \"gone.toml\"\n");
        let err = TrainConfig::load(&orphan).unwrap_err().to_string();
        assert!(err.contains("gone.toml"), "{err}");
        let typo = write(
            dir.path(),
            "typo.toml",
            "base = \"b2.toml\"\n[training]\nn_epoch = 3\n",
        );
        write(dir.path(), "b2.toml", MINIMAL);
        let err = TrainConfig::load(&typo).unwrap_err().to_string();
        assert!(
            err.contains("typo.toml") && err.contains("n_epoch"),
            "{err}"
        );
        let bad_base = write(dir.path(), "bad_base.toml", "base = 3\n");
        let err = TrainConfig::load(&bad_base).unwrap_err().to_string();
        assert!(
            err.contains("bad_base.toml") && err.contains("`base`"),
            "{err}"
        );
    }

    #[test]
    fn library_tables_with_runner_keys_refuse_unknown_keys_naming_them() {
        let arm = "[env]\nkind = \"arm\"\ntask = \"push\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n";
        let text = format!(
            "{arm}[demos.supervised_critic]\nmargin = 0.7\nxi_episodes = 9\n\
             [demos.integrated_replay]\nreward_threshold = -0.2\n[her]\nstrategy = \"final\"\n"
        );
        let c = TrainConfig::from_toml(&text, Path::new("x.toml")).unwrap();
        let d = c.demos.as_ref().unwrap();
        let sc = d.supervised_critic.unwrap();
        assert_eq!(sc.library.margin, 0.7);
        assert_eq!(sc.library.epsilon, SupervisedCritic::default().epsilon);
        assert_eq!(sc.runner.xi_episodes, 9);
        let mix = d.integrated_replay.unwrap();
        assert_eq!(mix.library, MixProportions::default());
        assert_eq!(mix.runner.reward_threshold, -0.2);
        assert_eq!(c.her.strategy, GoalStrategy::Final);
        assert_eq!(
            TrainConfig::from_toml(&c.to_toml(), Path::new("y.toml")).unwrap(),
            c
        );
        for (table, key) in [
            ("demos.supervised_critic", "marginn"),
            ("demos.integrated_replay", "goood"),
            ("demos.behaviour_cloning", "lambda3"),
            ("her", "replay_kk"),
        ] {
            let text = format!("{arm}[{table}]\n{key} = 1\n");
            let err = TrainConfig::from_toml(&text, Path::new("configs/typo.toml"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("configs/typo.toml")
                    && err.contains(&format!("unknown field `{key}`")),
                "{err}"
            );
        }
        // The runner's key of a table is named among the keys it expects.
        let err = TrainConfig::from_toml(
            &format!("{arm}[demos.supervised_critic]\nxi = 1\n"),
            Path::new("t.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("`xi_episodes`"), "{err}");
        // A runner key of the wrong type is named too.
        let err = TrainConfig::from_toml(
            &format!("{arm}[demos.supervised_critic]\nxi_episodes = \"many\"\n"),
            Path::new("t.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("t.toml") && err.contains("xi_episodes"),
            "{err}"
        );
    }

    #[test]
    fn the_behaviour_cloning_schedule_decays_lambda2_and_starts_the_filter_late() {
        let arm = "[env]\nkind = \"arm\"\ntask = \"push\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n";
        let text = format!(
            "{arm}[demos.behaviour_cloning]\nlambda2 = 0.008\nlambda2_half_life = 4.0\n\
             decay_from = 10\nq_filter_from = 3\n"
        );
        let c = TrainConfig::from_toml(&text, Path::new("x.toml")).unwrap();
        let bc = c.demos.as_ref().unwrap().behaviour_cloning.unwrap();
        assert_eq!(
            TrainConfig::from_toml(&c.to_toml(), Path::new("y.toml")).unwrap(),
            c
        );
        // Constant until decay_from, then halved every half-life, smoothly within an epoch.
        assert_eq!(bc.at(0, 0.0).lambda2, 0.008);
        assert_eq!(bc.at(9, 0.99).lambda2, 0.008);
        assert_eq!(bc.at(10, 0.0).lambda2, 0.008);
        assert!((bc.at(14, 0.0).lambda2 - 0.004).abs() < 1e-9);
        assert!((bc.at(18, 0.0).lambda2 - 0.002).abs() < 1e-9);
        let (early, late) = (bc.at(12, 0.0).lambda2, bc.at(12, 0.5).lambda2);
        assert!(
            0.004 < late && late < early && early < 0.008,
            "{early} {late}"
        );
        // The filter from epoch 3 on; lambda1 untouched throughout.
        assert!(!bc.at(2, 0.9).q_filter);
        assert!(bc.at(3, 0.0).q_filter && bc.at(30, 0.0).q_filter);
        assert_eq!(bc.at(30, 0.0).lambda1, bc.library.lambda1);
        // Without schedule keys the library's weights hold at every epoch.
        let plain = TrainConfig::from_toml(
            &format!("{arm}[demos.behaviour_cloning]\n"),
            Path::new("p.toml"),
        )
        .unwrap();
        let plain = plain.demos.unwrap().behaviour_cloning.unwrap();
        assert_eq!(plain.at(0, 0.0), BehaviourCloning::default());
        assert_eq!(plain.at(1000, 0.5), BehaviourCloning::default());
    }

    #[test]
    fn mismatched_algorithm_is_refused() {
        let text = "[env]\nkind = \"bit_flip\"\nn = 8\n[algo]\nkind = \"ddpg\"\n";
        let err = TrainConfig::from_toml(text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("[algo] kind = \"ddpg\""), "{err}");
    }
}
