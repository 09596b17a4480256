//! Goal-conditioned observations and the result of one environment step.

/// A goal-conditioned observation, as Gymnasium-Robotics returns it.
///
/// Tasks without a goal (Pendulum, the driving track) leave both goal vectors empty.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GoalObs {
    /// The proprioceptive and object state.
    pub observation: Vec<f32>,
    /// The goal the current state achieves (object position, or gripper position for Reach).
    pub achieved_goal: Vec<f32>,
    /// The goal the episode asks for.
    pub desired_goal: Vec<f32>,
}

impl GoalObs {
    /// Index of the first non-finite value in any of the three vectors, if one exists.
    pub fn first_non_finite(&self) -> Option<usize> {
        self.observation
            .iter()
            .chain(&self.achieved_goal)
            .chain(&self.desired_goal)
            .position(|v| !v.is_finite())
    }
}

/// Side information of a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Info {
    /// Whether the achieved goal is within the success threshold of the desired goal.
    pub is_success: bool,
    /// Set when the simulator detected a diverging or invalid state; the step is then also
    /// `truncated` and its observation is the last valid one.
    pub diverged: bool,
}

/// The result of one environment step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub obs: GoalObs,
    /// The reward of the step.
    pub reward: f32,
    /// The episode reached a terminal state of the task (no bootstrapping past it).
    pub terminated: bool,
    /// The episode was cut by the time limit or by the simulator (bootstrapping continues).
    pub truncated: bool,
    /// Success and diagnostics.
    pub info: Info,
}

impl Step {
    /// Whether the episode is over, for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}
