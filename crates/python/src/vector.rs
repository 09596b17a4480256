//! N environments stepped on a rayon pool of explicit size, with Gymnasium 1.x next-step
//! autoreset; results do not depend on the thread count.

use rayon::prelude::*;

use crate::{EnvError, EnvOptions, HerdEnv};

/// Largest number of environments of one [`VecCore`].
pub const MAX_ENVS: usize = 1024;

/// The results of one [`VecCore::step`], environment after environment (row-major).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VecStep {
    /// Observations, row-major, one row per environment.
    pub observation: Vec<f32>,
    /// Achieved goals, row-major.
    pub achieved_goal: Vec<f32>,
    /// Desired goals, row-major.
    pub desired_goal: Vec<f32>,
    /// Reward per environment.
    pub reward: Vec<f32>,
    /// Termination flag per environment.
    pub terminated: Vec<bool>,
    /// Time-limit flag per environment.
    pub truncated: Vec<bool>,
    /// Success flag per environment.
    pub is_success: Vec<bool>,
    /// Which environments were reset by this call instead of stepped (next-step autoreset).
    pub reset: Vec<bool>,
}

/// N environments of one kind stepped in parallel on a pool of an explicit size.
///
/// Autoreset follows Gymnasium 1.x's default (`AutoresetMode.NEXT_STEP`): the step after
/// an environment's episode ended resets it instead, ignores its action, and reports the
/// new episode's first observation with reward 0, neither terminated nor truncated.
/// Results do not depend on the thread count.
pub struct VecCore {
    envs: Vec<HerdEnv>,
    needs_reset: Vec<bool>,
    pool: rayon::ThreadPool,
}

impl VecCore {
    /// `n` environments of `options` on `threads` threads; environment `i` starts from
    /// `options.seed + i`.
    pub fn new(options: &EnvOptions, n: usize, threads: usize) -> Result<VecCore, EnvError> {
        let config = |field, detail: String| EnvError::Config {
            env: options.task.clone(),
            field,
            detail,
        };
        if n == 0 || n > MAX_ENVS {
            return Err(config(
                "num_envs",
                format!("{n}; expected 1 ..= {MAX_ENVS}"),
            ));
        }
        if threads == 0 || threads > n {
            return Err(config(
                "threads",
                format!("{threads}; expected 1 ..= num_envs ({n})"),
            ));
        }
        let envs = (0..n)
            .map(|i| {
                HerdEnv::new(&EnvOptions {
                    seed: options.seed.wrapping_add(i as u64),
                    ..options.clone()
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| config("threads", e.to_string()))?;
        Ok(VecCore {
            envs,
            needs_reset: vec![false; n],
            pool,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there is no environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The `i`-th environment; panics when `i >= len()`.
    pub fn env(&self, i: usize) -> &HerdEnv {
        &self.envs[i]
    }

    /// Resets every environment: with `Some(seed)`, environment `i` with `seed + i`.
    pub fn reset(&mut self, seed: Option<u64>) -> VecStep {
        let results: Vec<_> = self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .enumerate()
                .map(|(i, env)| env.reset(seed.map(|s| s.wrapping_add(i as u64))))
                .collect()
        });
        self.needs_reset.iter_mut().for_each(|r| *r = false);
        let mut out = VecStep::default();
        for obs in results {
            out.observation.extend_from_slice(&obs.observation);
            out.achieved_goal.extend_from_slice(&obs.achieved_goal);
            out.desired_goal.extend_from_slice(&obs.desired_goal);
            out.reward.push(0.0);
            out.terminated.push(false);
            out.truncated.push(false);
            out.is_success.push(false);
            out.reset.push(true);
        }
        out
    }

    /// Steps every environment with its row of `actions` (all rows are checked before any
    /// environment moves), resetting those whose episode ended on the previous call.
    pub fn step(&mut self, actions: &[f32]) -> Result<VecStep, EnvError> {
        let width = self.envs[0].spec().action.slice_len();
        if actions.len() != width * self.envs.len() {
            return Err(EnvError::Action {
                env: self.envs[0].spec().name.clone(),
                detail: format!(
                    "{} values for {} environments of {width}",
                    actions.len(),
                    self.envs.len()
                ),
            });
        }
        let mut checked = Vec::with_capacity(self.envs.len());
        for (i, (env, row)) in self
            .envs
            .iter()
            .zip(actions.chunks_exact(width))
            .enumerate()
        {
            checked.push(env.check_action(row).map_err(|e| match e {
                EnvError::Action { env, detail } => EnvError::Action {
                    env,
                    detail: format!("environment {i}: {detail}"),
                },
                other => other,
            })?);
        }
        let results: Vec<Result<_, EnvError>> = self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .zip(self.needs_reset.par_iter_mut())
                .zip(checked.par_iter())
                .map(|((env, needs_reset), action)| {
                    if *needs_reset {
                        *needs_reset = false;
                        let obs = env.reset(None);
                        Ok((obs, 0.0, false, false, false, true))
                    } else {
                        let step = env.step(action)?;
                        *needs_reset = step.done();
                        Ok((
                            step.obs,
                            step.reward,
                            step.terminated,
                            step.truncated,
                            step.info.is_success,
                            false,
                        ))
                    }
                })
                .collect()
        });
        let mut out = VecStep::default();
        for result in results {
            let (obs, reward, terminated, truncated, success, reset) = result?;
            out.observation.extend_from_slice(&obs.observation);
            out.achieved_goal.extend_from_slice(&obs.achieved_goal);
            out.desired_goal.extend_from_slice(&obs.desired_goal);
            out.reward.push(reward);
            out.terminated.push(terminated);
            out.truncated.push(truncated);
            out.is_success.push(success);
            out.reset.push(reset);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(task: &str, threads: usize, steps: usize) -> Vec<VecStep> {
        let options = EnvOptions {
            task: task.into(),
            n: (task == "bit_flip").then_some(3),
            ..EnvOptions::default()
        };
        let mut core = VecCore::new(&options, 4, threads).unwrap();
        let width = core.env(0).spec().action.slice_len();
        let mut out = vec![core.reset(Some(7))];
        for t in 0..steps {
            let actions: Vec<f32> = (0..4 * width)
                .map(|i| {
                    if task == "bit_flip" {
                        ((i + t) % 3) as f32
                    } else {
                        (((i * 7 + t * 3) % 11) as f32 / 5.0) - 1.0
                    }
                })
                .collect();
            out.push(core.step(&actions).unwrap());
        }
        out
    }

    #[test]
    fn the_thread_count_does_not_change_results() {
        assert_eq!(run("reach", 1, 60), run("reach", 2, 60));
    }

    #[test]
    fn the_step_after_the_end_resets_with_zero_reward() {
        // Bit flipping with 3 bits truncates after 3 steps: step 4 resets.
        let steps = run("bit_flip", 2, 8);
        for (t, step) in steps.iter().enumerate().skip(1) {
            for i in 0..4 {
                let ended_before = steps[t - 1].terminated[i] || steps[t - 1].truncated[i];
                assert_eq!(step.reset[i], ended_before, "step {t} env {i}");
                if step.reset[i] {
                    assert_eq!(step.reward[i], 0.0);
                    assert!(!step.terminated[i] && !step.truncated[i]);
                }
            }
        }
        assert!(steps.iter().skip(1).any(|s| s.reset.iter().any(|&r| r)));
    }

    #[test]
    fn a_bad_row_is_refused_before_any_environment_moves() {
        let options = EnvOptions {
            task: "pendulum".into(),
            ..EnvOptions::default()
        };
        let mut core = VecCore::new(&options, 2, 1).unwrap();
        let first = core.reset(Some(1));
        let err = core.step(&[0.5, f32::NAN]).unwrap_err();
        assert!(err.to_string().contains("environment 1"), "{err}");
        // Nothing moved: the same actions from here equal a fresh run's.
        let mut fresh = VecCore::new(&options, 2, 1).unwrap();
        assert_eq!(fresh.reset(Some(1)), first);
        assert_eq!(
            core.step(&[0.5, 0.5]).unwrap(),
            fresh.step(&[0.5, 0.5]).unwrap()
        );
        assert!(VecCore::new(&options, 2, 3).is_err());
    }
}
