//! A training batch: row-major transitions with a per-row demo mask.

/// A batch of transitions for one update, row-major and flat.
///
/// Row `i` is the transition `(observation, desired_goal, action) -> (reward,
/// next_observation)`; the goal of the next state is the same `desired_goal`. `terminated`
/// is 1.0 only where the transition ended in a terminal state (time-limit truncations keep
/// bootstrapping). `is_demo` marks rows drawn from a demonstration buffer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Batch {
    /// Values per observation row.
    pub observation_dim: usize,
    /// Values per goal row (0 for tasks without goals).
    pub goal_dim: usize,
    /// Values per action row (1 for a discrete action).
    pub action_dim: usize,
    /// `len() × observation_dim` observations.
    pub observations: Vec<f32>,
    /// `len() × goal_dim` desired goals (relabelled ones included).
    pub desired_goals: Vec<f32>,
    /// `len() × action_dim` actions.
    pub actions: Vec<f32>,
    /// One reward per row.
    pub rewards: Vec<f32>,
    /// `len() × observation_dim` observations after the step.
    pub next_observations: Vec<f32>,
    /// Per row 1.0 when the step ended in a terminal state (no bootstrapping), else 0.0.
    pub terminated: Vec<f32>,
    /// Per row: the row came from a demonstration.
    pub is_demo: Vec<bool>,
}

impl Batch {
    /// An empty batch with room for `rows` rows.
    pub fn with_capacity(
        observation_dim: usize,
        goal_dim: usize,
        action_dim: usize,
        rows: usize,
    ) -> Self {
        Batch {
            observation_dim,
            goal_dim,
            action_dim,
            observations: Vec::with_capacity(rows * observation_dim),
            desired_goals: Vec::with_capacity(rows * goal_dim),
            actions: Vec::with_capacity(rows * action_dim),
            rewards: Vec::with_capacity(rows),
            next_observations: Vec::with_capacity(rows * observation_dim),
            terminated: Vec::with_capacity(rows),
            is_demo: Vec::with_capacity(rows),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether the batch has no row.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Removes every row, keeping the allocations.
    pub fn clear(&mut self) {
        self.observations.clear();
        self.desired_goals.clear();
        self.actions.clear();
        self.rewards.clear();
        self.next_observations.clear();
        self.terminated.clear();
        self.is_demo.clear();
    }

    /// Number of demo rows.
    pub fn demo_rows(&self) -> usize {
        self.is_demo.iter().filter(|d| **d).count()
    }

    /// Observation of row `i`.
    pub fn observation(&self, i: usize) -> &[f32] {
        &self.observations[i * self.observation_dim..(i + 1) * self.observation_dim]
    }
    /// Next observation of row `i`.
    pub fn next_observation(&self, i: usize) -> &[f32] {
        &self.next_observations[i * self.observation_dim..(i + 1) * self.observation_dim]
    }
    /// Desired goal of row `i`.
    pub fn desired_goal(&self, i: usize) -> &[f32] {
        &self.desired_goals[i * self.goal_dim..(i + 1) * self.goal_dim]
    }
    /// Action of row `i`.
    pub fn action(&self, i: usize) -> &[f32] {
        &self.actions[i * self.action_dim..(i + 1) * self.action_dim]
    }
}
