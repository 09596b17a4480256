//! The scripted demonstrator as a `Policy`, with the imperfections `DemoOptions` asks for.

use herd_core::{GoalObs, Policy};
use herd_sim::Task;
use herd_sim::vec3::sub;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::DemoOptions;
use crate::observation::ObsView;
use crate::params::ScriptParams;
use crate::script::{Command, Jitter, Motion, OPEN, Script};

/// How an episode is spoiled on purpose (drawn at [`Policy::reset`] for a
/// [`DemoOptions::poor_fraction`] of the episodes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoorKind {
    /// Uniform random actions for `len` steps from step `start`.
    RandomActions {
        /// First step of the random stretch.
        start: usize,
        /// Number of steps of it.
        len: usize,
    },
    /// The block is released `after` steps into its (first) carry (grasping tasks).
    EarlyRelease {
        /// The step at which the gripper opens.
        after: usize,
    },
}

/// The scripted expert of every arm task, as a [`Policy`] working from the observation
/// alone (plus the static [`ScriptParams`]): phases with a proportional gain on the position
/// error and hysteresis (see the crate docs for each task), 4-d Cartesian actions
/// `(dx, dy, dz, gripper)` in [-1, 1].
///
/// Its generator (for the imperfections of [`DemoOptions`]) is seeded explicitly; each
/// [`Policy::reset`] restarts the phases and draws that episode's jitter and poor-episode
/// choice from it.
#[derive(Debug, Clone)]
pub struct ScriptedDemonstrator {
    params: ScriptParams,
    options: DemoOptions,
    rng: ChaCha8Rng,
    script: Script,
    jitter: Jitter,
    poor: Option<PoorKind>,
    /// Steps taken in the current episode.
    step: usize,
    /// Steps spent carrying in the current episode (for [`PoorKind::EarlyRelease`]).
    carried: usize,
    /// An early release has happened: the fingers stay open.
    released: bool,
    /// The last action before [`DemoOptions::action_noise`] was added.
    intended: [f32; 4],
}

impl ScriptedDemonstrator {
    /// A demonstrator for the task of `params`, its generator seeded with `seed`. Call
    /// [`Policy::reset`] at the start of each episode (it is ready for a first one).
    pub fn new(params: ScriptParams, options: DemoOptions, seed: u64) -> Self {
        let mut demonstrator = ScriptedDemonstrator {
            script: Script::new(params.task),
            params,
            options,
            rng: ChaCha8Rng::seed_from_u64(seed),
            jitter: Jitter::default(),
            poor: None,
            step: 0,
            carried: 0,
            released: false,
            intended: [0.0; 4],
        };
        demonstrator.reset();
        demonstrator
    }

    /// A clean demonstrator (no imperfections) for `params`.
    pub fn clean(params: ScriptParams) -> Self {
        ScriptedDemonstrator::new(params, DemoOptions::default(), 0)
    }

    /// Reseeds the generator (then call [`Policy::reset`]).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The script's parameters.
    pub fn params(&self) -> &ScriptParams {
        &self.params
    }

    /// The current phase of the script, for tracing (`Debug` text, not a stable format).
    pub fn phase(&self) -> String {
        format!("{:?}", self.script)
    }

    /// The first four values of the last action [`Policy::act`] wrote, before
    /// [`DemoOptions::action_noise`] was added (the action itself without noise): the label
    /// [`DemoOptions::record_intended`] records.
    pub fn intended(&self) -> [f32; 4] {
        self.intended
    }

    /// The poor-episode choice of the current episode, if it is one.
    pub fn poor_kind(&self) -> Option<PoorKind> {
        self.poor
    }

    fn draw_jitter(&mut self) -> [f64; 3] {
        self.draw_offset(self.options.waypoint_jitter, 3)
    }

    /// `axes` (2: x and y, 3: also z) normal offsets of standard deviation `std`, clipped to
    /// two; none drawn when `std` is 0.
    fn draw_offset(&mut self, std: f32, axes: usize) -> [f64; 3] {
        let std = std as f64;
        if std <= 0.0 {
            return [0.0; 3];
        }
        let normal = Normal::new(0.0, std).expect("std is finite and positive");
        let mut offset = [0.0; 3];
        for v in offset.iter_mut().take(axes) {
            *v = normal.sample(&mut self.rng).clamp(-2.0 * std, 2.0 * std);
        }
        offset
    }

    fn command_to_action(&self, command: Command, view: &ObsView, action: &mut [f32]) {
        let units = match command.motion {
            Motion::To { target, max } => {
                let e = sub(target, view.gripper());
                e.map(|v| (v * self.params.gain).clamp(-max, max))
            }
            Motion::Velocity(v) => v,
        };
        for k in 0..3 {
            action[k] = (units[k] as f32).clamp(-1.0, 1.0);
        }
        action[3] = command.gripper;
    }
}

impl Policy for ScriptedDemonstrator {
    /// Writes a zero action if the observation does not have the layout of the task (or the
    /// action slice is not 4 long: only the first values are written).
    fn act(&mut self, obs: &GoalObs, action: &mut [f32]) {
        action.iter_mut().for_each(|a| *a = 0.0);
        self.intended = [0.0; 4];
        let Some(view) = ObsView::new(&obs.observation, self.params.task.has_objects()) else {
            return;
        };
        if action.len() < 4 || obs.desired_goal.len() < 3 {
            return;
        }
        let goal: Vec<f64> = obs.desired_goal.iter().map(|&v| v as f64).collect();
        let command = self
            .script
            .step(&self.params, &view, &goal, &self.jitter, self.step);
        self.command_to_action(command, &view, action);

        if self.script.carrying() {
            self.carried += 1;
        }
        match self.poor {
            Some(PoorKind::RandomActions { start, len })
                if (start..start + len).contains(&self.step) =>
            {
                for a in action.iter_mut().take(4) {
                    *a = self.rng.random_range(-1.0..=1.0);
                }
            }
            Some(PoorKind::EarlyRelease { after }) if self.carried > after || self.released => {
                self.released = true;
                action[3] = OPEN;
            }
            _ => {}
        }
        for (i, a) in self.intended.iter_mut().zip(action.iter()) {
            *i = *a;
        }
        if self.options.action_noise > 0.0 {
            let normal =
                Normal::new(0.0, self.options.action_noise).expect("noise std is finite and >= 0");
            for a in action.iter_mut().take(4) {
                *a = (*a + normal.sample(&mut self.rng)).clamp(-1.0, 1.0);
            }
        }
        self.step += 1;
    }

    fn reset(&mut self) {
        self.script = Script::new(self.params.task);
        self.step = 0;
        self.carried = 0;
        self.released = false;
        let grasp = self.draw_jitter();
        let place = self.draw_jitter();
        let off_centre = self.draw_offset(self.options.grasp_jitter, 2);
        self.jitter = Jitter {
            grasp: [0, 1, 2].map(|k| grasp[k] + off_centre[k]),
            place,
        };
        self.poor = None;
        if self.options.poor_fraction > 0.0 && self.rng.random::<f32>() < self.options.poor_fraction
        {
            let steps = self.params.episode_steps.max(4);
            let grasping = matches!(self.params.task, Task::PickPlace | Task::Stack);
            self.poor = Some(if grasping && self.rng.random::<bool>() {
                PoorKind::EarlyRelease {
                    after: self.rng.random_range(1..=6),
                }
            } else {
                let len = steps / 4;
                PoorKind::RandomActions {
                    start: self.rng.random_range(0..steps / 2),
                    len,
                }
            });
        }
    }
}
