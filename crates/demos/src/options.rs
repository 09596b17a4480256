//! Options that spoil demos on purpose (noise, jitter, poor episodes) or filter them.

use crate::DemoError;

/// How imperfect the demonstrations are made, on purpose (the Q-filter of Nair et al. exists
/// to cope with such demos), and what is recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoOptions {
    /// Standard deviation of Gaussian noise added to every action component before clipping
    /// to [-1, 1]. Default 0 (clean actions).
    pub action_noise: f32,
    /// Standard deviation (m) of a per-episode random offset added to each waypoint kind (grasp
    /// point, placing/goal point, push contact point), drawn at the start of the episode and
    /// clipped to two standard deviations. Default 0.
    pub waypoint_jitter: f32,
    /// Standard deviation (m) of a per-episode horizontal (x, y) offset added to every grasp
    /// point (and push contact point) only, drawn at the start of the episode and clipped to two standard deviations:
    /// the demos hold their blocks off centre and still place them where they belong (the
    /// demonstrator places the object, not the hand), showing how to correct for a grasp
    /// that a learned policy makes off centre. Default 0.
    pub grasp_jitter: f32,
    /// Fraction of episodes made deliberately poor: a stretch of uniform random actions, or
    /// (grasping tasks) the block released too early while carried. Default 0.
    pub poor_fraction: f32,
    /// Keep only successful episodes: generation continues past `n` attempts until `n`
    /// successes are collected (at most [`DemoOptions::max_attempts_factor`] × `n` attempts).
    /// Default false (every episode kept, as the reference does).
    pub only_successful: bool,
    /// Cap on attempts with `only_successful`, as a multiple of the episodes wanted. Default 10.
    pub max_attempts_factor: usize,
    /// Record the action the demonstrator meant (before [`DemoOptions::action_noise`]) as each
    /// step's action instead of the one the environment executed: the labels of DART (Laskey
    /// et al. 2017), states visited under noise with the corrections the demonstrator meant.
    /// The transitions then read as those of an environment that perturbs every action by the
    /// noise; replaying a file's actions does not reproduce its states. Default false (the
    /// executed action).
    pub record_intended: bool,
    /// Record the `foxglove.SceneUpdate` channel (one frame per state). Default true.
    pub record_scene: bool,
}

impl Default for DemoOptions {
    fn default() -> Self {
        DemoOptions {
            action_noise: 0.0,
            waypoint_jitter: 0.0,
            grasp_jitter: 0.0,
            poor_fraction: 0.0,
            only_successful: false,
            max_attempts_factor: 10,
            record_intended: false,
            record_scene: true,
        }
    }
}

impl DemoOptions {
    /// Checks value domains.
    pub fn validate(&self) -> Result<(), DemoError> {
        let bad = |field, expected, found: f32| DemoError::Option {
            field,
            expected,
            found: found.to_string(),
        };
        if !(self.action_noise >= 0.0 && self.action_noise.is_finite()) {
            return Err(bad(
                "action_noise",
                "a finite value >= 0",
                self.action_noise,
            ));
        }
        if !(self.waypoint_jitter >= 0.0 && self.waypoint_jitter.is_finite()) {
            return Err(bad(
                "waypoint_jitter",
                "a finite value >= 0 (metres)",
                self.waypoint_jitter,
            ));
        }
        if !(self.grasp_jitter >= 0.0 && self.grasp_jitter.is_finite()) {
            return Err(bad(
                "grasp_jitter",
                "a finite value >= 0 (metres)",
                self.grasp_jitter,
            ));
        }
        if !(0.0..=1.0).contains(&self.poor_fraction) {
            return Err(bad(
                "poor_fraction",
                "a value in [0, 1]",
                self.poor_fraction,
            ));
        }
        if self.record_intended && self.action_noise <= 0.0 {
            return Err(DemoError::Option {
                field: "record_intended",
                expected: "false unless action_noise > 0 (it records the action before the noise)",
                found: "true".into(),
            });
        }
        if self.max_attempts_factor == 0 {
            return Err(DemoError::Option {
                field: "max_attempts_factor",
                expected: ">= 1",
                found: "0".into(),
            });
        }
        Ok(())
    }

    /// The settings as `generator.<key>` metadata entries (without the prefix), sorted.
    pub fn metadata(&self) -> Vec<(String, String)> {
        vec![
            ("action_noise".into(), self.action_noise.to_string()),
            ("grasp_jitter".into(), self.grasp_jitter.to_string()),
            ("only_successful".into(), self.only_successful.to_string()),
            ("poor_fraction".into(), self.poor_fraction.to_string()),
            ("record_intended".into(), self.record_intended.to_string()),
            ("waypoint_jitter".into(), self.waypoint_jitter.to_string()),
        ]
    }
}
