//! Building environments from the config.

use herd_core::Env;
use herd_envs::{BitFlip, DrivingConfig, DrivingTrack, Pendulum};

use crate::RunError;
use crate::config::EnvConfig;

/// Offset between the seeds of parallel workers, as in the reference (`seed + 1e6 · rank`).
pub const WORKER_SEED_STRIDE: u64 = 1_000_000;
/// Seed offset of the evaluation environments, so test episodes never repeat training ones.
pub const TEST_SEED_OFFSET: u64 = 1_000_000_000;

/// A fresh environment seeded with `seed`.
pub fn make_env(config: &EnvConfig, seed: u64) -> Result<Box<dyn Env>, RunError> {
    let env: Box<dyn Env> = match config {
        EnvConfig::Pendulum => Box::new(Pendulum::new(seed)),
        EnvConfig::BitFlip { n } => {
            Box::new(BitFlip::new(*n, seed).map_err(|e| RunError::Env(e.to_string()))?)
        }
        EnvConfig::Arm(arm) => {
            let mut env =
                herd_sim::ArmEnv::new(arm.clone()).map_err(|e| RunError::Env(e.to_string()))?;
            // The arm draws its episodes from a generator seeded at reset.
            env.reset(Some(seed));
            Box::new(env)
        }
        EnvConfig::Driving { max_steps } => Box::new(
            DrivingTrack::new(
                DrivingConfig {
                    max_steps: *max_steps,
                    ..DrivingConfig::default()
                },
                seed,
            )
            .map_err(|e| RunError::Env(e.to_string()))?,
        ),
    };
    Ok(env)
}
