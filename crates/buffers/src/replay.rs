//! The episode ring buffer with hindsight relabelling at sample time, and the demo buffer.

use std::collections::VecDeque;
use std::sync::Mutex;

use herd_core::{Batch, EnvSpec, Episode, GoalReward};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::{BufferError, GoalStrategy, HerConfig};

/// An episode ring buffer sized in transitions, with HER relabelling at sample time.
///
/// Episodes may have different lengths. Storing an episode that does not fit drops the
/// oldest episodes until it does (`len_transitions() <= capacity_transitions()` always).
///
/// # Sampling convention (pinned by unit tests)
///
/// [`ReplayBuffer::sample`] draws, for each row, in this order from the generator:
///
/// 1. a transition uniformly over all stored transitions (so an episode is chosen with
///    probability proportional to its length; for equal lengths this is the reference's
///    "episode uniform, then `t` uniform");
/// 2. for goal tasks with a relabelling [`HerConfig`]: one `f32` in `[0, 1)`; the row is
///    relabelled when it is `< future_p` and the episode is eligible
///    (see [`HerConfig::relabel_only_if_object_moved`]);
/// 3. if relabelled and the strategy needs it, the goal index `t'` (see [`GoalStrategy`]).
///
/// Rewards of goal tasks are then recomputed for all rows of the call at once through
/// [`GoalReward::compute_reward`]`(achieved_goal[t + 1], goal)`; non-relabelled rows keep the
/// episode's desired goal, so their recomputed reward equals the stored one. Tasks without
/// goals (goal dimension 0) keep the stored reward and never call the goal reward.
/// `terminated` is copied from the episode; truncation never sets it.
///
/// A demonstration buffer (Nair et al.'s `R_D`) is simply a second `ReplayBuffer`
/// (see [`demo_buffer_from`]); sampling it with `is_demo = true` flags its rows.
#[derive(Debug)]
pub struct ReplayBuffer {
    name: &'static str,
    capacity_transitions: usize,
    observation_dim: usize,
    goal_dim: usize,
    action_dim: usize,
    episodes: VecDeque<StoredEpisode>,
    /// `start` of each stored episode again, as a compact array for the binary search of
    /// `sample` (it stays in cache where the episode headers would not).
    starts: VecDeque<u64>,
    len_transitions: usize,
    /// Transitions ever stored; the global index of the next stored transition.
    next_start: u64,
    /// Next achieved goals of the rows of one `sample` call, reused between calls.
    scratch: Mutex<Vec<f32>>,
}

#[derive(Debug, Clone)]
struct StoredEpisode {
    episode: Episode,
    /// Global index of the episode's first transition.
    start: u64,
    /// Largest distance of an achieved goal from the first achieved goal.
    achieved_goal_travel: f32,
}

impl Clone for ReplayBuffer {
    fn clone(&self) -> Self {
        ReplayBuffer {
            name: self.name,
            capacity_transitions: self.capacity_transitions,
            observation_dim: self.observation_dim,
            goal_dim: self.goal_dim,
            action_dim: self.action_dim,
            episodes: self.episodes.clone(),
            starts: self.starts.clone(),
            len_transitions: self.len_transitions,
            next_start: self.next_start,
            scratch: Mutex::new(Vec::new()),
        }
    }
}

impl ReplayBuffer {
    /// An empty buffer for episodes of the given dimensions. `action_dim` is the action slice
    /// length (1 for discrete actions).
    pub fn new(
        capacity_transitions: usize,
        observation_dim: usize,
        goal_dim: usize,
        action_dim: usize,
    ) -> Result<Self, BufferError> {
        Self::named(
            "replay",
            capacity_transitions,
            observation_dim,
            goal_dim,
            action_dim,
        )
    }

    /// An empty buffer for the episodes of an environment.
    pub fn for_spec(spec: &EnvSpec, capacity_transitions: usize) -> Result<Self, BufferError> {
        Self::new(
            capacity_transitions,
            spec.observation_dim,
            spec.goal_dim,
            spec.action.slice_len(),
        )
    }

    /// Like [`ReplayBuffer::new`], with the name used in error messages (`replay`, `demo`, ...).
    pub fn named(
        name: &'static str,
        capacity_transitions: usize,
        observation_dim: usize,
        goal_dim: usize,
        action_dim: usize,
    ) -> Result<Self, BufferError> {
        if capacity_transitions == 0 {
            return Err(BufferError::ZeroCapacity { buffer: name });
        }
        Ok(ReplayBuffer {
            name,
            capacity_transitions,
            observation_dim,
            goal_dim,
            action_dim,
            episodes: VecDeque::new(),
            starts: VecDeque::new(),
            len_transitions: 0,
            next_start: 0,
            scratch: Mutex::new(Vec::new()),
        })
    }

    /// The name given at construction, used in error messages.
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// Capacity in transitions; whole episodes are evicted oldest first to stay within it.
    pub fn capacity_transitions(&self) -> usize {
        self.capacity_transitions
    }
    /// Length of an observation.
    pub fn observation_dim(&self) -> usize {
        self.observation_dim
    }
    /// Length of a goal.
    pub fn goal_dim(&self) -> usize {
        self.goal_dim
    }
    /// Length of an action.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }
    /// Transitions currently stored.
    pub fn len_transitions(&self) -> usize {
        self.len_transitions
    }
    /// Episodes currently stored.
    pub fn len_episodes(&self) -> usize {
        self.episodes.len()
    }
    /// Whether no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.len_transitions == 0
    }

    /// The stored episodes, oldest first.
    pub fn episodes(&self) -> impl ExactSizeIterator<Item = &Episode> + '_ {
        self.episodes.iter().map(|stored| &stored.episode)
    }

    /// An empty batch of this buffer's dimensions with room for `rows` rows.
    pub fn new_batch(&self, rows: usize) -> Batch {
        Batch::with_capacity(self.observation_dim, self.goal_dim, self.action_dim, rows)
    }

    /// Replaces the contents by `episodes` (oldest first), as saved from a buffer of the same
    /// dimensions and capacity; each is checked as [`ReplayBuffer::store_episode`] checks it.
    /// Sampling afterwards draws exactly as it did from the saved buffer (it depends only on
    /// the episodes and their order).
    pub fn import_episodes(&mut self, episodes: Vec<Episode>) -> Result<(), BufferError> {
        let total: usize = episodes.iter().map(Episode::len).sum();
        if total > self.capacity_transitions {
            return Err(BufferError::InvalidState {
                buffer: self.name,
                reason: format!(
                    "{total} transitions exceed the capacity {}",
                    self.capacity_transitions
                ),
            });
        }
        let mut restored = self.clone();
        restored.clear();
        for episode in episodes {
            restored.store_episode(episode)?;
        }
        *self = restored;
        Ok(())
    }

    /// Removes every episode.
    pub fn clear(&mut self) {
        self.episodes.clear();
        self.starts.clear();
        self.len_transitions = 0;
    }

    /// Validates `episode` (dimensions, array lengths, finite values) and stores it, dropping
    /// the oldest episodes while it does not fit.
    pub fn store_episode(&mut self, episode: Episode) -> Result<(), BufferError> {
        self.check_episode(&episode)?;
        let length = episode.len();
        while self.len_transitions + length > self.capacity_transitions {
            let Some(oldest) = self.episodes.pop_front() else {
                break;
            };
            self.starts.pop_front();
            self.len_transitions -= oldest.episode.len();
        }
        let achieved_goal_travel = achieved_goal_travel(&episode);
        self.episodes.push_back(StoredEpisode {
            episode,
            start: self.next_start,
            achieved_goal_travel,
        });
        self.starts.push_back(self.next_start);
        self.next_start += length as u64;
        self.len_transitions += length;
        Ok(())
    }

    /// The checks of [`ReplayBuffer::store_episode`] without storing: dimensions, the
    /// episode's own consistency and finiteness, and that it fits the capacity.
    pub fn check_episode(&self, episode: &Episode) -> Result<(), BufferError> {
        let buffer = self.name;
        for (what, expected, found) in [
            (
                "episode.observation_dim",
                self.observation_dim,
                episode.observation_dim,
            ),
            ("episode.goal_dim", self.goal_dim, episode.goal_dim),
            ("episode.action_dim", self.action_dim, episode.action_dim),
        ] {
            if expected != found {
                return Err(BufferError::Dimension {
                    buffer,
                    what,
                    expected,
                    found,
                });
            }
        }
        episode
            .validate()
            .map_err(|source| BufferError::InvalidEpisode { buffer, source })?;
        let length = episode.len();
        if length > self.capacity_transitions {
            return Err(BufferError::EpisodeTooLong {
                buffer,
                length,
                capacity: self.capacity_transitions,
            });
        }
        Ok(())
    }

    /// Appends `rows` sampled rows to `out` (the caller clears it), relabelled by `her` and
    /// flagged with `is_demo`. See the type's documentation for the exact convention.
    ///
    /// `reward` is required for goal tasks when `her` relabels; when given for a goal task it
    /// recomputes every row's reward in one batched call. It is ignored for tasks without
    /// goals. Once `out` has capacity for its rows and a first call of this size was made, the
    /// call does not allocate (the next-achieved-goal scratch is kept inside the buffer).
    pub fn sample(
        &self,
        rng: &mut ChaCha8Rng,
        rows: usize,
        her: &HerConfig,
        reward: Option<&dyn GoalReward>,
        is_demo: bool,
        out: &mut Batch,
    ) -> Result<(), BufferError> {
        her.validate()?;
        self.check_batch(out)?;
        if rows == 0 {
            return Ok(());
        }
        if self.len_transitions == 0 {
            return Err(BufferError::Empty {
                buffer: self.name,
                rows,
            });
        }
        let goal_task = self.goal_dim > 0;
        let relabel = goal_task && her.relabels();
        let reward = if goal_task { reward } else { None };
        if let Some(reward) = reward {
            if reward.goal_dim() != self.goal_dim {
                return Err(BufferError::Dimension {
                    buffer: self.name,
                    what: "goal reward goal_dim",
                    expected: self.goal_dim,
                    found: reward.goal_dim(),
                });
            }
        } else if relabel {
            return Err(BufferError::MissingGoalReward {
                buffer: self.name,
                strategy: her.strategy.name(),
                replay_k: her.replay_k,
            });
        }

        let future_p = her.future_p();
        let first_row = out.len();
        let goal_dim = self.goal_dim;
        let mut scratch = self
            .scratch
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        scratch.clear();
        scratch.reserve(rows * goal_dim);
        let front_start = self.episodes.front().map_or(0, |stored| stored.start);

        for _ in 0..rows {
            // 1. A transition uniform over all stored transitions.
            let global = front_start + rng.random_range(0..self.len_transitions as u64);
            let index = self.starts.partition_point(|&start| start <= global) - 1;
            let stored = &self.episodes[index];
            let episode = &stored.episode;
            let t = (global - stored.start) as usize;
            let horizon = episode.len();

            // 2.-3. The goal of this row: the desired goal, or a hindsight goal.
            let mut goal_index = None;
            if relabel {
                let draw: f32 = rng.random();
                let eligible = her
                    .relabel_only_if_object_moved
                    .is_none_or(|threshold| stored.achieved_goal_travel > threshold);
                if draw < future_p && eligible {
                    goal_index = match her.strategy {
                        GoalStrategy::Future => Some(rng.random_range(t + 1..=horizon)),
                        GoalStrategy::Final => Some(horizon),
                        GoalStrategy::Episode => Some(rng.random_range(1..=horizon)),
                        GoalStrategy::None => None,
                    };
                }
            }

            out.observations.extend_from_slice(episode.observation(t));
            match goal_index {
                Some(t_goal) => out
                    .desired_goals
                    .extend_from_slice(episode.achieved_goal(t_goal)),
                None => out.desired_goals.extend_from_slice(episode.desired_goal(t)),
            }
            out.actions.extend_from_slice(episode.action(t));
            out.rewards.push(episode.rewards[t]);
            out.next_observations
                .extend_from_slice(episode.observation(t + 1));
            out.terminated
                .push(if episode.terminated[t] { 1.0 } else { 0.0 });
            out.is_demo.push(is_demo);
            if goal_task {
                scratch.extend_from_slice(episode.achieved_goal(t + 1));
            }
        }

        if let Some(reward) = reward {
            // One batched call: the goal the transition achieved against the row's goal.
            reward.compute_reward(
                &scratch[..rows * goal_dim],
                &out.desired_goals[first_row * goal_dim..],
                &mut out.rewards[first_row..],
            );
        }
        Ok(())
    }

    fn check_batch(&self, out: &Batch) -> Result<(), BufferError> {
        check_batch_dims(
            self.name,
            [self.observation_dim, self.goal_dim, self.action_dim],
            out,
        )
    }

    /// Capacity of the internal next-achieved-goal scratch, in values (for allocation tests).
    pub fn scratch_capacity(&self) -> usize {
        self.scratch.lock().map_or_else(
            |poisoned| poisoned.into_inner().capacity(),
            |s| s.capacity(),
        )
    }
}

/// Largest Euclidean distance of any achieved goal of `episode` from its first one.
fn achieved_goal_travel(episode: &Episode) -> f32 {
    if episode.goal_dim == 0 {
        return 0.0;
    }
    let first = episode.achieved_goal(0);
    (1..=episode.len())
        .map(|t| {
            let squared: f32 = episode
                .achieved_goal(t)
                .iter()
                .zip(first)
                .map(|(later, start)| (later - start).powi(2))
                .sum();
            squared.sqrt()
        })
        .fold(0.0, f32::max)
}

/// A demonstration buffer (Nair et al.'s `R_D`): a [`ReplayBuffer`] named `demo` holding
/// exactly `episodes` (its capacity is their total transition count), dimensions taken from the
/// first episode. Sample it with `is_demo = true`.
pub fn demo_buffer_from(episodes: Vec<Episode>) -> Result<ReplayBuffer, BufferError> {
    let Some(first) = episodes.first() else {
        return Err(BufferError::NoEpisodes { buffer: "demo" });
    };
    let capacity = episodes.iter().map(Episode::len).sum::<usize>().max(1);
    let mut buffer = ReplayBuffer::named(
        "demo",
        capacity,
        first.observation_dim,
        first.goal_dim,
        first.action_dim,
    )?;
    for episode in episodes {
        buffer.store_episode(episode)?;
    }
    Ok(buffer)
}

/// Checks that `out` has the dimensions `[observation, goal, action]` of the buffer `name`.
pub(crate) fn check_batch_dims(
    name: &'static str,
    dims: [usize; 3],
    out: &Batch,
) -> Result<(), BufferError> {
    let found = [out.observation_dim, out.goal_dim, out.action_dim];
    let what = [
        "batch.observation_dim",
        "batch.goal_dim",
        "batch.action_dim",
    ];
    for k in 0..3 {
        if dims[k] != found[k] {
            return Err(BufferError::Dimension {
                buffer: name,
                what: what[k],
                expected: dims[k],
                found: found[k],
            });
        }
    }
    Ok(())
}
