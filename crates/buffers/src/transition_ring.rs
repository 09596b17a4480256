//! A fixed-capacity ring of single transitions (the `D_good` / `D_best` buffers).

use herd_core::{Batch, Episode};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::BufferError;

/// The contents of a [`TransitionRing`] (row-major arrays in storage order and the slot the
/// next transition overwrites once full).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RingState {
    /// Observations, row-major, `len × observation_dim`.
    pub observations: Vec<f32>,
    /// Desired goals, row-major.
    pub desired_goals: Vec<f32>,
    /// Actions, row-major.
    pub actions: Vec<f32>,
    /// Rewards, one per transition.
    pub rewards: Vec<f32>,
    /// Next observations, row-major.
    pub next_observations: Vec<f32>,
    /// Termination flag per transition.
    pub terminated: Vec<bool>,
    /// Slot the next transition is written to.
    pub head: usize,
}

/// A ring of single transitions `(observation, desired_goal, action, reward,
/// next_observation, terminated)`, used for Zuo et al.'s `D_good` and `D_best`.
///
/// When full, a new transition overwrites the oldest. Rows are sampled uniformly and keep
/// their stored goal and reward (no relabelling: a single transition has no later achieved
/// goals).
#[derive(Debug, Clone)]
pub struct TransitionRing {
    name: &'static str,
    capacity_transitions: usize,
    observation_dim: usize,
    goal_dim: usize,
    action_dim: usize,
    observations: Vec<f32>,
    desired_goals: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_observations: Vec<f32>,
    terminated: Vec<bool>,
    /// Slot the next transition is written to once the ring is full.
    head: usize,
}

impl TransitionRing {
    /// An empty ring of `capacity` transitions with the given dimensions; fails on a capacity of zero.
    pub fn new(
        name: &'static str,
        capacity_transitions: usize,
        observation_dim: usize,
        goal_dim: usize,
        action_dim: usize,
    ) -> Result<Self, BufferError> {
        if capacity_transitions == 0 {
            return Err(BufferError::ZeroCapacity { buffer: name });
        }
        Ok(TransitionRing {
            name,
            capacity_transitions,
            observation_dim,
            goal_dim,
            action_dim,
            observations: Vec::new(),
            desired_goals: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_observations: Vec::new(),
            terminated: Vec::new(),
            head: 0,
        })
    }

    /// The name given at construction, used in error messages.
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// Capacity in transitions; the oldest is overwritten once full.
    pub fn capacity_transitions(&self) -> usize {
        self.capacity_transitions
    }
    /// Transitions currently stored.
    pub fn len_transitions(&self) -> usize {
        self.rewards.len()
    }
    /// Whether no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Copies transition `t` of `episode` (already validated by the caller, dimensions equal to
    /// the ring's) into the ring.
    pub(crate) fn push_from_episode(&mut self, episode: &Episode, t: usize) {
        if self.rewards.len() < self.capacity_transitions {
            self.observations.extend_from_slice(episode.observation(t));
            self.desired_goals
                .extend_from_slice(episode.desired_goal(t));
            self.actions.extend_from_slice(episode.action(t));
            self.rewards.push(episode.rewards[t]);
            self.next_observations
                .extend_from_slice(episode.observation(t + 1));
            self.terminated.push(episode.terminated[t]);
            return;
        }
        // Full: overwrite the oldest slot.
        let slot = self.head;
        self.head = (self.head + 1) % self.capacity_transitions;
        let (obs, goal, act) = (self.observation_dim, self.goal_dim, self.action_dim);
        self.observations[slot * obs..(slot + 1) * obs].copy_from_slice(episode.observation(t));
        self.desired_goals[slot * goal..(slot + 1) * goal].copy_from_slice(episode.desired_goal(t));
        self.actions[slot * act..(slot + 1) * act].copy_from_slice(episode.action(t));
        self.rewards[slot] = episode.rewards[t];
        self.next_observations[slot * obs..(slot + 1) * obs]
            .copy_from_slice(episode.observation(t + 1));
        self.terminated[slot] = episode.terminated[t];
    }

    /// The ring's contents in storage order, for saving a run's state.
    pub fn export_state(&self) -> RingState {
        RingState {
            observations: self.observations.clone(),
            desired_goals: self.desired_goals.clone(),
            actions: self.actions.clone(),
            rewards: self.rewards.clone(),
            next_observations: self.next_observations.clone(),
            terminated: self.terminated.clone(),
            head: self.head,
        }
    }

    /// Replaces the contents by a state of [`TransitionRing::export_state`] from a ring of the
    /// same dimensions and capacity; array lengths, finiteness and `head` are checked.
    pub fn import_state(&mut self, state: RingState) -> Result<(), BufferError> {
        let n = state.rewards.len();
        let (obs, goal, act) = (self.observation_dim, self.goal_dim, self.action_dim);
        let invalid = |reason: String| BufferError::InvalidState {
            buffer: self.name,
            reason,
        };
        if n > self.capacity_transitions {
            return Err(invalid(format!(
                "{n} transitions exceed the capacity {}",
                self.capacity_transitions
            )));
        }
        for (what, len, expected) in [
            ("observations", state.observations.len(), n * obs),
            ("desired_goals", state.desired_goals.len(), n * goal),
            ("actions", state.actions.len(), n * act),
            ("next_observations", state.next_observations.len(), n * obs),
            ("terminated", state.terminated.len(), n),
        ] {
            if len != expected {
                return Err(invalid(format!(
                    "{what} holds {len} values, expected {expected}"
                )));
            }
        }
        let finite = [
            &state.observations,
            &state.desired_goals,
            &state.actions,
            &state.rewards,
            &state.next_observations,
        ]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()));
        if !finite {
            return Err(invalid("a value is not finite".into()));
        }
        if state.head >= self.capacity_transitions
            || (n < self.capacity_transitions && state.head != 0)
        {
            return Err(invalid(format!("head {} with {n} transitions", state.head)));
        }
        self.observations = state.observations;
        self.desired_goals = state.desired_goals;
        self.actions = state.actions;
        self.rewards = state.rewards;
        self.next_observations = state.next_observations;
        self.terminated = state.terminated;
        self.head = state.head;
        Ok(())
    }

    /// Reward of stored transition `slot` (storage order, not age order).
    pub fn reward(&self, slot: usize) -> Option<f32> {
        self.rewards.get(slot).copied()
    }

    /// Appends `rows` uniformly drawn transitions to `out` (one `random_range` per row),
    /// flagged with `is_demo`. Does not allocate once `out` has capacity.
    pub fn sample(
        &self,
        rng: &mut ChaCha8Rng,
        rows: usize,
        is_demo: bool,
        out: &mut Batch,
    ) -> Result<(), BufferError> {
        crate::replay::check_batch_dims(
            self.name,
            [self.observation_dim, self.goal_dim, self.action_dim],
            out,
        )?;
        if rows == 0 {
            return Ok(());
        }
        if self.is_empty() {
            return Err(BufferError::Empty {
                buffer: self.name,
                rows,
            });
        }
        let (obs, goal, act) = (self.observation_dim, self.goal_dim, self.action_dim);
        for _ in 0..rows {
            let slot = rng.random_range(0..self.rewards.len());
            out.observations
                .extend_from_slice(&self.observations[slot * obs..(slot + 1) * obs]);
            out.desired_goals
                .extend_from_slice(&self.desired_goals[slot * goal..(slot + 1) * goal]);
            out.actions
                .extend_from_slice(&self.actions[slot * act..(slot + 1) * act]);
            out.rewards.push(self.rewards[slot]);
            out.next_observations
                .extend_from_slice(&self.next_observations[slot * obs..(slot + 1) * obs]);
            out.terminated
                .push(if self.terminated[slot] { 1.0 } else { 0.0 });
            out.is_demo.push(is_demo);
        }
        Ok(())
    }
}
