//! Several environments stepped in parallel on a rayon pool (feature `parallel`).

use herd_core::{Env, EnvSpec, GoalObs, Step};
use rayon::prelude::*;

use crate::{ArmEnv, ArmEnvConfig, SimError};

/// Several [`ArmEnv`]s of one config stepped in parallel on a rayon pool of an explicit size.
///
/// Episode bookkeeping stays with the caller: after a step whose `done()` is true, call
/// [`VecEnv::reset_one`] for that environment. Results are in environment order and do not
/// depend on the thread count.
pub struct VecEnv {
    envs: Vec<ArmEnv>,
    pool: rayon::ThreadPool,
    action_dim: usize,
}

impl VecEnv {
    /// `n` environments of `config` stepped on `threads` threads.
    pub fn new(config: &ArmEnvConfig, n: usize, threads: usize) -> Result<VecEnv, SimError> {
        if n == 0 || threads == 0 {
            return Err(SimError::Config {
                field: "vec_env",
                expected: "at least one environment and one thread".into(),
                found: format!("{n} environments, {threads} threads"),
            });
        }
        let envs = (0..n)
            .map(|_| ArmEnv::new(config.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SimError::Config {
                field: "vec_env threads",
                expected: "a buildable pool".into(),
                found: e.to_string(),
            })?;
        let action_dim = envs[0].spec().action.slice_len();
        Ok(VecEnv {
            envs,
            pool,
            action_dim,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the vector holds no environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The spec shared by every environment.
    pub fn spec(&self) -> &EnvSpec {
        self.envs[0].spec()
    }

    /// The environments (for the demonstrator's state queries, snapshots, ...).
    pub fn envs(&self) -> &[ArmEnv] {
        &self.envs
    }

    /// The environments, mutably (e.g. to reset one with its own seed).
    pub fn envs_mut(&mut self) -> &mut [ArmEnv] {
        &mut self.envs
    }

    /// Resets every environment, environment `i` with seed `seed + i`.
    pub fn reset_all(&mut self, seed: u64) -> Vec<GoalObs> {
        self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .enumerate()
                .map(|(i, env)| env.reset(Some(seed + i as u64)))
                .collect()
        })
    }

    /// Resets environment `i`.
    pub fn reset_one(&mut self, i: usize, seed: Option<u64>) -> GoalObs {
        self.envs[i].reset(seed)
    }

    /// Steps every environment with its row of `actions` (`len() * action_dim` values, row
    /// after row).
    pub fn step(&mut self, actions: &[f32]) -> Result<Vec<Step>, SimError> {
        let expected = self.envs.len() * self.action_dim;
        if actions.len() != expected {
            return Err(SimError::ActionLength {
                expected,
                found: actions.len(),
            });
        }
        let dim = self.action_dim;
        self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .zip(actions.par_chunks(dim))
                .map(|(env, action)| env.try_step(action))
                .collect()
        })
    }
}
