//! One stored episode in the HER reference layout (`T + 1` states, `T` actions).

use crate::error::check_len;
use crate::{CoreError, EnvSpec, GoalObs, Step};

/// One stored episode, in the layout of the HER reference implementation.
///
/// With `T = len()` steps: `observations` and `achieved_goals` hold `T + 1` rows (the last row
/// is the state after the final action), `desired_goals`, `actions`, `rewards`, `terminated`
/// and `is_success` hold `T` rows. All matrices are row-major and flat.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Episode {
    /// Values per observation.
    pub observation_dim: usize,
    /// Values per goal (0 for tasks without goals).
    pub goal_dim: usize,
    /// Values per action (1 for a discrete action).
    pub action_dim: usize,
    /// `(T + 1) × observation_dim` observations, the first before any step.
    pub observations: Vec<f32>,
    /// `(T + 1) × goal_dim` achieved goals.
    pub achieved_goals: Vec<f32>,
    /// `T × goal_dim` desired goals, the one each action was taken for.
    pub desired_goals: Vec<f32>,
    /// `T × action_dim` actions.
    pub actions: Vec<f32>,
    /// `T` rewards.
    pub rewards: Vec<f32>,
    /// Per step: the step ended in a terminal state.
    pub terminated: Vec<bool>,
    /// Per step: `info.is_success` after the step.
    pub is_success: Vec<bool>,
    /// Whether the last step was truncated (time limit or simulator).
    pub truncated: bool,
    /// Whether this episode came from a demonstrator.
    pub is_demo: bool,
}

impl Episode {
    /// An empty episode that starts in `first`.
    pub fn start(spec: &EnvSpec, first: &GoalObs) -> Result<Self, CoreError> {
        let mut episode = Episode {
            observation_dim: spec.observation_dim,
            goal_dim: spec.goal_dim,
            action_dim: spec.action.slice_len(),
            ..Default::default()
        };
        check_len("observation", spec.observation_dim, first.observation.len())?;
        check_len("achieved_goal", spec.goal_dim, first.achieved_goal.len())?;
        episode.observations.extend_from_slice(&first.observation);
        episode
            .achieved_goals
            .extend_from_slice(&first.achieved_goal);
        Ok(episode)
    }

    /// Appends a step: the action taken in the current last state (whose desired goal was
    /// `desired_goal`) and its result.
    pub fn push(
        &mut self,
        desired_goal: &[f32],
        action: &[f32],
        step: &Step,
    ) -> Result<(), CoreError> {
        check_len("desired_goal", self.goal_dim, desired_goal.len())?;
        check_len("action", self.action_dim, action.len())?;
        check_len(
            "observation",
            self.observation_dim,
            step.obs.observation.len(),
        )?;
        check_len("achieved_goal", self.goal_dim, step.obs.achieved_goal.len())?;
        self.desired_goals.extend_from_slice(desired_goal);
        self.actions.extend_from_slice(action);
        self.rewards.push(step.reward);
        self.terminated.push(step.terminated);
        self.is_success.push(step.info.is_success);
        self.truncated = step.truncated;
        self.observations.extend_from_slice(&step.obs.observation);
        self.achieved_goals
            .extend_from_slice(&step.obs.achieved_goal);
        Ok(())
    }

    /// Number of steps `T`.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether no step was taken.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Observation `t` (0 ..= T).
    pub fn observation(&self, t: usize) -> &[f32] {
        &self.observations[t * self.observation_dim..(t + 1) * self.observation_dim]
    }
    /// Achieved goal `t` (0 ..= T).
    pub fn achieved_goal(&self, t: usize) -> &[f32] {
        &self.achieved_goals[t * self.goal_dim..(t + 1) * self.goal_dim]
    }
    /// Desired goal of step `t` (0 .. T).
    pub fn desired_goal(&self, t: usize) -> &[f32] {
        &self.desired_goals[t * self.goal_dim..(t + 1) * self.goal_dim]
    }
    /// Action of step `t` (0 .. T).
    pub fn action(&self, t: usize) -> &[f32] {
        &self.actions[t * self.action_dim..(t + 1) * self.action_dim]
    }

    /// Sum of rewards.
    pub fn episode_return(&self) -> f32 {
        self.rewards.iter().sum()
    }

    /// Success as the reference reads it: `is_success` of the last step.
    pub fn success(&self) -> bool {
        self.is_success.last().copied().unwrap_or(false)
    }

    /// Checks that every array has the length its dimensions demand and that all values are
    /// finite.
    pub fn validate(&self) -> Result<(), CoreError> {
        let t = self.len();
        if t == 0 {
            return Err(CoreError::EmptyEpisode);
        }
        check_len(
            "observations",
            (t + 1) * self.observation_dim,
            self.observations.len(),
        )?;
        check_len(
            "achieved_goals",
            (t + 1) * self.goal_dim,
            self.achieved_goals.len(),
        )?;
        check_len("desired_goals", t * self.goal_dim, self.desired_goals.len())?;
        check_len("actions", t * self.action_dim, self.actions.len())?;
        check_len("terminated", t, self.terminated.len())?;
        check_len("is_success", t, self.is_success.len())?;
        for (what, values) in [
            ("observations", &self.observations),
            ("achieved_goals", &self.achieved_goals),
            ("desired_goals", &self.desired_goals),
            ("actions", &self.actions),
            ("rewards", &self.rewards),
        ] {
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(CoreError::NotFinite { what, index });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ActionSpace, Info};

    fn spec() -> EnvSpec {
        EnvSpec {
            name: "toy".into(),
            observation_dim: 2,
            goal_dim: 1,
            action: ActionSpace::Continuous { dim: 1, max_u: 1.0 },
            max_episode_steps: 3,
        }
    }

    fn obs(v: f32) -> GoalObs {
        GoalObs {
            observation: vec![v, -v],
            achieved_goal: vec![v],
            desired_goal: vec![9.0],
        }
    }

    #[test]
    fn layout_has_t_plus_one_states() {
        let s = spec();
        let mut e = Episode::start(&s, &obs(0.0)).unwrap();
        for t in 1..=3 {
            let step = Step {
                obs: obs(t as f32),
                reward: -1.0,
                terminated: false,
                truncated: t == 3,
                info: Info::default(),
            };
            e.push(&[9.0], &[0.5], &step).unwrap();
        }
        assert_eq!(e.len(), 3);
        assert_eq!(e.observation(3), &[3.0, -3.0]);
        assert_eq!(e.achieved_goal(0), &[0.0]);
        assert!(e.truncated);
        e.validate().unwrap();
        assert_eq!(e.episode_return(), -3.0);
    }

    #[test]
    fn wrong_lengths_are_refused() {
        let s = spec();
        let mut e = Episode::start(&s, &obs(0.0)).unwrap();
        let step = Step {
            obs: obs(1.0),
            reward: 0.0,
            terminated: false,
            truncated: false,
            info: Info::default(),
        };
        assert_eq!(
            e.push(&[9.0], &[0.5, 0.5], &step),
            Err(CoreError::Length {
                what: "action",
                expected: 1,
                found: 2
            })
        );
        e.push(&[9.0], &[0.5], &step).unwrap();
        e.rewards[0] = f32::NAN;
        assert_eq!(
            e.validate(),
            Err(CoreError::NotFinite {
                what: "rewards",
                index: 0
            })
        );
    }
}
