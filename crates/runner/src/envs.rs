//! Building environments from the config, and the environments of a training run with their
//! state exported for resuming ([`RunEnv`]).

use herd_core::{Env, EnvSpec, GoalObs, GoalReward, Step};
use herd_envs::{BitFlip, DrivingConfig, DrivingTrack, EnvState, Pendulum};

use crate::RunError;
use crate::config::EnvConfig;

/// Offset between the seeds of parallel workers, as in the reference (`seed + 1e6 · rank`).
pub const WORKER_SEED_STRIDE: u64 = 1_000_000;
/// Seed offset of the evaluation environments, so test episodes never repeat training ones.
pub const TEST_SEED_OFFSET: u64 = 1_000_000_000;

/// A fresh environment seeded with `seed`.
pub fn make_env(config: &EnvConfig, seed: u64) -> Result<Box<dyn Env>, RunError> {
    Ok(Box::new(RunEnv::new(config, seed)?))
}

/// One environment of a run, by kind, so that its state can be exported and imported.
// The arm is boxed: it is far larger than the light environments.
pub enum RunEnv {
    Pendulum(Pendulum),
    BitFlip(BitFlip),
    Driving(DrivingTrack),
    Arm(Box<herd_sim::ArmEnv>),
}

/// The state of a [`RunEnv`].
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnvState {
    /// A light environment (herd-envs).
    Light(Box<EnvState>),
    /// The arm's snapshot (herd-sim's encoding).
    Arm(Vec<u8>),
}

fn env_name(config: &EnvConfig) -> String {
    match config {
        EnvConfig::Pendulum => "pendulum".into(),
        EnvConfig::BitFlip { .. } => "bit_flip".into(),
        EnvConfig::Driving { .. } => "driving_track".into(),
        EnvConfig::Arm(arm) => format!("arm {}", arm.task),
    }
}

impl RunEnv {
    /// A fresh environment of `config` seeded with `seed`.
    pub fn new(config: &EnvConfig, seed: u64) -> Result<Self, RunError> {
        let build = |source: Box<dyn std::error::Error + Send + Sync>| RunError::EnvBuild {
            env: env_name(config),
            source,
        };
        Ok(match config {
            EnvConfig::Pendulum => RunEnv::Pendulum(Pendulum::new(seed)),
            EnvConfig::BitFlip { n } => {
                RunEnv::BitFlip(BitFlip::new(*n, seed).map_err(|e| build(e.into()))?)
            }
            EnvConfig::Arm(arm) => {
                let mut env = herd_sim::ArmEnv::new(arm.clone()).map_err(|e| build(e.into()))?;
                // The arm draws its episodes from a generator seeded at reset.
                env.reset(Some(seed));
                RunEnv::Arm(Box::new(env))
            }
            EnvConfig::Driving { max_steps } => RunEnv::Driving(
                DrivingTrack::new(
                    DrivingConfig {
                        max_steps: *max_steps,
                        ..DrivingConfig::default()
                    },
                    seed,
                )
                .map_err(|e| build(e.into()))?,
            ),
        })
    }

    fn env(&self) -> &dyn Env {
        match self {
            RunEnv::Pendulum(e) => e,
            RunEnv::BitFlip(e) => e,
            RunEnv::Driving(e) => e,
            RunEnv::Arm(e) => e.as_ref(),
        }
    }

    fn env_mut(&mut self) -> &mut dyn Env {
        match self {
            RunEnv::Pendulum(e) => e,
            RunEnv::BitFlip(e) => e,
            RunEnv::Driving(e) => e,
            RunEnv::Arm(e) => e.as_mut(),
        }
    }

    /// Everything that decides what the environment does next.
    pub fn export_state(&self) -> RunEnvState {
        match self {
            RunEnv::Pendulum(e) => RunEnvState::Light(Box::new(e.export_state())),
            RunEnv::BitFlip(e) => RunEnvState::Light(Box::new(e.export_state())),
            RunEnv::Driving(e) => RunEnvState::Light(Box::new(e.export_state())),
            RunEnv::Arm(e) => RunEnvState::Arm(e.snapshot().to_bytes()),
        }
    }

    /// Restores a state of [`RunEnv::export_state`] taken from an environment of the same
    /// config; a state that does not fit is an error naming the environment.
    pub fn import_state(&mut self, state: &RunEnvState) -> Result<(), RunError> {
        let name = self.spec().name.clone();
        let build = |source: Box<dyn std::error::Error + Send + Sync>| RunError::EnvBuild {
            env: name.clone(),
            source,
        };
        match (self, state) {
            (RunEnv::Pendulum(e), RunEnvState::Light(s)) => {
                e.import_state(s).map_err(|e| build(e.into()))
            }
            (RunEnv::BitFlip(e), RunEnvState::Light(s)) => {
                e.import_state(s).map_err(|e| build(e.into()))
            }
            (RunEnv::Driving(e), RunEnvState::Light(s)) => {
                e.import_state(s).map_err(|e| build(e.into()))
            }
            (RunEnv::Arm(e), RunEnvState::Arm(bytes)) => {
                let snapshot =
                    herd_sim::Snapshot::from_bytes(bytes).map_err(|e| build(e.into()))?;
                e.restore(&snapshot).map_err(|e| build(e.into()))
            }
            _ => Err(build("the state is of another kind of environment".into())),
        }
    }
}

impl Env for RunEnv {
    fn spec(&self) -> &EnvSpec {
        self.env().spec()
    }
    fn reset(&mut self, seed: Option<u64>) -> GoalObs {
        self.env_mut().reset(seed)
    }
    fn step(&mut self, action: &[f32]) -> Step {
        self.env_mut().step(action)
    }
    fn goal_reward(&self) -> Option<Box<dyn GoalReward>> {
        self.env().goal_reward()
    }
    fn override_desired_goal(&mut self, goal: &[f32]) -> Option<GoalObs> {
        self.env_mut().override_desired_goal(goal)
    }
}
