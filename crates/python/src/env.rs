//! One environment of any herd task behind the checks Python needs (action length, finiteness,
//! range, integer indices), with batched `compute_reward` and `rgb_array` frames.

use std::path::PathBuf;

use herd_core::{ActionSpace, Env, EnvSpec, GoalObs, GoalReward, Step};
use herd_envs::{BitFlip, DrivingConfig, DrivingTrack, Pendulum};
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

use crate::EnvError;

/// Largest `n` of bit flipping and `n_blocks` of Stack accepted (the observation grows with
/// them; these bounds keep a typo from allocating gigabytes).
pub const MAX_BITS: usize = 4096;
pub const MAX_BLOCKS: usize = 6;

/// What to build: a task name and its keywords.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnvOptions {
    /// `reach`, `push`, `slide`, `pick_place`, `stack`, `pendulum`, `bit_flip` or `driving`.
    pub task: String,
    /// Blocks of `stack` (default 2).
    pub n_blocks: Option<usize>,
    /// Bits of `bit_flip` (default 10).
    pub n: Option<usize>,
    /// Robot file of the arm tasks (default: the robot bundled with herd-sim,
    /// [`herd_sim::PANDA_URDF`]).
    pub urdf: Option<PathBuf>,
    /// Seed of the environment's generator before the first seeded reset (default 0).
    pub seed: u64,
}

impl EnvOptions {
    /// The arm config these options describe (the task's defaults, the robot file and the
    /// number of blocks), `None` for the tasks without the arm; an unknown task or an option
    /// out of range is refused naming it.
    pub fn arm_config(&self) -> Result<Option<ArmEnvConfig>, EnvError> {
        let name = self.task.as_str();
        let config_error = |field: &'static str, detail: String| EnvError::Config {
            env: name.to_string(),
            field,
            detail,
        };
        if matches!(name, "pendulum" | "bit_flip" | "driving") {
            return Ok(None);
        }
        let task: Task = name.parse().map_err(|_| {
            config_error(
                "task",
                format!(
                    "unknown task `{name}`; expected reach, push, slide, pick_place, \
                     stack, pendulum, bit_flip or driving"
                ),
            )
        })?;
        if self.n.is_some() {
            return Err(config_error("n", format!("not an option of `{name}`")));
        }
        if task != Task::Stack && self.n_blocks.is_some() {
            return Err(config_error(
                "n_blocks",
                format!("not an option of `{name}`"),
            ));
        }
        let mut config = ArmEnvConfig::for_task(task);
        config.robot.urdf = self.urdf.clone();
        if let Some(n_blocks) = self.n_blocks {
            if n_blocks == 0 || n_blocks > MAX_BLOCKS {
                return Err(config_error(
                    "n_blocks",
                    format!("{n_blocks}; expected 1 ..= {MAX_BLOCKS} blocks"),
                ));
            }
            config.n_blocks = n_blocks;
        }
        Ok(Some(config))
    }
}

enum Inner {
    Arm(Box<ArmEnv>),
    Other(Box<dyn Env>),
}

/// One herd environment behind the checks Python needs.
pub struct HerdEnv {
    inner: Inner,
    spec: EnvSpec,
    reward: Option<Box<dyn GoalReward>>,
    action: Vec<f32>,
}

impl HerdEnv {
    /// Builds the environment `options` names.
    pub fn new(options: &EnvOptions) -> Result<HerdEnv, EnvError> {
        let name = options.task.as_str();
        let config_error = |field: &'static str, detail: String| EnvError::Config {
            env: name.to_string(),
            field,
            detail,
        };
        let not_for = |field: &'static str, value: bool| {
            if value {
                Err(config_error(field, format!("not an option of `{name}`")))
            } else {
                Ok(())
            }
        };
        let inner = match options.arm_config()? {
            Some(config) => {
                let mut env = ArmEnv::new(config)?;
                // The first unseeded reset continues from this seed.
                env.reset(Some(options.seed));
                Inner::Arm(Box::new(env))
            }
            None => {
                not_for("n_blocks", options.n_blocks.is_some())?;
                not_for("urdf", options.urdf.is_some())?;
                match name {
                    "pendulum" => {
                        not_for("n", options.n.is_some())?;
                        Inner::Other(Box::new(Pendulum::new(options.seed)))
                    }
                    "bit_flip" => {
                        let n = options.n.unwrap_or(10);
                        if n == 0 || n > MAX_BITS {
                            return Err(config_error(
                                "n",
                                format!("{n}; expected 1 ..= {MAX_BITS} bits"),
                            ));
                        }
                        Inner::Other(Box::new(BitFlip::new(n, options.seed)?))
                    }
                    _ => {
                        not_for("n", options.n.is_some())?;
                        Inner::Other(Box::new(DrivingTrack::new(
                            DrivingConfig::default(),
                            options.seed,
                        )?))
                    }
                }
            }
        };
        let env: &dyn Env = match &inner {
            Inner::Arm(env) => env.as_ref(),
            Inner::Other(env) => env.as_ref(),
        };
        let spec = env.spec().clone();
        let reward = env.goal_reward();
        Ok(HerdEnv {
            action: vec![0.0; spec.action.slice_len()],
            inner,
            spec,
            reward,
        })
    }

    /// The environment's dimensions, action space and reward kind.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// Whether frames can be rendered (the arm tasks).
    pub fn can_render(&self) -> bool {
        matches!(self.inner, Inner::Arm(_))
    }

    fn env_mut(&mut self) -> &mut dyn Env {
        match &mut self.inner {
            Inner::Arm(env) => env.as_mut(),
            Inner::Other(env) => env.as_mut(),
        }
    }

    /// Starts an episode; `Some(seed)` reseeds first (same seed, same episode).
    pub fn reset(&mut self, seed: Option<u64>) -> GoalObs {
        self.env_mut().reset(seed)
    }

    /// Checks an action: its length, finiteness, and for a discrete space an integral index
    /// in range. Continuous actions are clipped to `[-max_u, max_u]`, as Fetch clips them.
    pub fn check_action(&self, action: &[f32]) -> Result<Vec<f32>, EnvError> {
        let mut out = vec![0.0; self.spec.action.slice_len()];
        self.check_into(action, &mut out)?;
        Ok(out)
    }

    fn check_into(&self, action: &[f32], out: &mut [f32]) -> Result<(), EnvError> {
        let error = |detail: String| EnvError::Action {
            env: self.spec.name.clone(),
            detail,
        };
        match self.spec.action {
            ActionSpace::Continuous { dim, max_u } => {
                if action.len() != dim {
                    return Err(error(format!("{} values, expected {dim}", action.len())));
                }
                for (i, (&a, o)) in action.iter().zip(out.iter_mut()).enumerate() {
                    if !a.is_finite() {
                        return Err(error(format!("element {i} is {a}, not finite")));
                    }
                    *o = a.clamp(-max_u, max_u);
                }
            }
            ActionSpace::Discrete { n } => {
                let [a] = action else {
                    return Err(error(format!(
                        "{} values, expected one index",
                        action.len()
                    )));
                };
                if !(a.is_finite() && a.fract() == 0.0 && *a >= 0.0 && (*a as usize) < n) {
                    return Err(error(format!("{a} is not an index in 0 ..= {}", n - 1)));
                }
                out[0] = *a;
            }
        }
        Ok(())
    }

    /// One step with a checked action.
    pub fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let mut checked = std::mem::take(&mut self.action);
        let result = self.check_into(action, &mut checked);
        let step = result.and_then(|()| match &mut self.inner {
            Inner::Arm(env) => Ok(env.try_step(&checked)?),
            Inner::Other(env) => Ok(env.step(&checked)),
        });
        self.action = checked;
        step
    }

    /// The goal reward of `rows` achieved / desired goal pairs laid out row after row.
    pub fn compute_reward(&self, achieved: &[f32], desired: &[f32]) -> Result<Vec<f32>, EnvError> {
        let error = |detail: String| EnvError::Reward {
            env: self.spec.name.clone(),
            detail,
        };
        let reward = self
            .reward
            .as_ref()
            .ok_or_else(|| error("this environment has no goals".into()))?;
        let g = reward.goal_dim();
        if achieved.len() != desired.len() || !achieved.len().is_multiple_of(g) {
            return Err(error(format!(
                "{} achieved and {} desired values; expected equal counts, a multiple of goal_dim {g}",
                achieved.len(),
                desired.len()
            )));
        }
        if let Some(i) = achieved.iter().chain(desired).position(|v| !v.is_finite()) {
            return Err(error(format!("value {i} is not finite")));
        }
        let mut rewards = vec![0.0; achieved.len() / g];
        reward.compute_reward(achieved, desired, &mut rewards);
        Ok(rewards)
    }

    /// Whether `achieved` is a success for `desired` (one row each).
    pub fn is_success(&self, achieved: &[f32], desired: &[f32]) -> Option<bool> {
        let reward = self.reward.as_ref()?;
        (achieved.len() == reward.goal_dim() && desired.len() == reward.goal_dim())
            .then(|| reward.is_success(achieved, desired))
    }

    /// The current state drawn by herd-sim's renderer (front and top views side by side) as
    /// `(height, width, rgb bytes)`.
    pub fn render_rgb(&self) -> Result<(usize, usize, Vec<u8>), EnvError> {
        let error = |detail: String| EnvError::Render {
            env: self.spec.name.clone(),
            detail,
        };
        let Inner::Arm(env) = &self.inner else {
            return Err(error("only the arm tasks render frames".into()));
        };
        let dir = tempfile::tempdir().map_err(|e| error(format!("temporary directory: {e}")))?;
        let path = dir.path().join("frame.png");
        env.render_png(&path)?;
        let file = std::fs::File::open(&path).map_err(|e| error(e.to_string()))?;
        let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder.read_info().map_err(|e| error(e.to_string()))?;
        let mut buffer = vec![0; reader.output_buffer_size()];
        let info = reader
            .next_frame(&mut buffer)
            .map_err(|e| error(e.to_string()))?;
        let (w, h) = (info.width as usize, info.height as usize);
        let channels = info.color_type.samples();
        let rgb = match channels {
            3 => buffer[..w * h * 3].to_vec(),
            4 => buffer[..w * h * 4]
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
            other => return Err(error(format!("PNG with {other} channels"))),
        };
        Ok((h, w, rgb))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(task: &str) -> EnvOptions {
        EnvOptions {
            task: task.into(),
            ..EnvOptions::default()
        }
    }

    #[test]
    fn actions_are_checked_before_the_simulator_sees_them() {
        let env = HerdEnv::new(&options("reach")).unwrap();
        assert_eq!(
            env.check_action(&[2.0, -3.0, 0.5, 0.0]).unwrap(),
            vec![1.0, -1.0, 0.5, 0.0]
        );
        for bad in [
            &[0.0f32; 3][..],
            &[0.0, f32::NAN, 0.0, 0.0],
            &[f32::INFINITY; 4],
        ] {
            let err = HerdEnv::new(&options("reach"))
                .unwrap()
                .check_action(bad)
                .unwrap_err();
            assert!(matches!(err, EnvError::Action { .. }), "{err}");
        }
        let flip = HerdEnv::new(&EnvOptions {
            n: Some(4),
            ..options("bit_flip")
        })
        .unwrap();
        assert!(flip.check_action(&[3.0]).is_ok());
        for bad in [4.0, -1.0, 1.5, f32::NAN] {
            assert!(flip.check_action(&[bad]).is_err(), "{bad}");
        }
    }

    #[test]
    fn unknown_tasks_and_options_name_the_field() {
        let err = HerdEnv::new(&options("pick")).err().unwrap();
        assert!(err.to_string().contains("unknown task `pick`"), "{err}");
        let err = HerdEnv::new(&EnvOptions {
            n_blocks: Some(3),
            ..options("reach")
        })
        .err()
        .unwrap();
        assert!(err.to_string().contains("n_blocks"), "{err}");
        let err = HerdEnv::new(&EnvOptions {
            n: Some(0),
            ..options("bit_flip")
        })
        .err()
        .unwrap();
        assert!(err.to_string().contains("`n`"), "{err}");
    }

    #[test]
    fn batched_rewards_equal_the_steps_rewards() {
        let mut env = HerdEnv::new(&options("push")).unwrap();
        env.reset(Some(3));
        let (mut achieved, mut desired, mut rewards) = (Vec::new(), Vec::new(), Vec::new());
        for t in 0..20 {
            let step = env.step(&[0.5, -0.2 * (t % 3) as f32, -0.3, 0.0]).unwrap();
            achieved.extend_from_slice(&step.obs.achieved_goal);
            desired.extend_from_slice(&step.obs.desired_goal);
            rewards.push(step.reward);
        }
        assert_eq!(env.compute_reward(&achieved, &desired).unwrap(), rewards);
        assert!(env.compute_reward(&achieved[1..], &desired[1..]).is_err());
    }

    #[test]
    fn seeded_resets_repeat() {
        let mut env = HerdEnv::new(&options("pick_place")).unwrap();
        let first = env.reset(Some(5));
        env.step(&[1.0, 0.0, 0.0, 1.0]).unwrap();
        assert_eq!(env.reset(Some(5)), first);
        assert_ne!(env.reset(Some(6)), first);
    }

    #[test]
    fn frames_are_rgb() {
        let mut env = HerdEnv::new(&options("reach")).unwrap();
        env.reset(Some(0));
        let (h, w, rgb) = env.render_rgb().unwrap();
        assert!(h > 100 && w > 100);
        assert_eq!(rgb.len(), h * w * 3);
        // Not a blank image.
        assert!(rgb.iter().any(|&v| v != rgb[0]));
        assert!(
            HerdEnv::new(&options("pendulum"))
                .unwrap()
                .render_rgb()
                .is_err()
        );
    }
}
