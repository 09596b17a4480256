//! Zuo et al.'s integrated replay: `D_replay`, `D_demo`, `D_good`, `D_best` mixed in fixed
//! proportions (docs/zuo.md).

use herd_core::{Batch, Episode, GoalReward};
use rand_chacha::ChaCha8Rng;

use crate::{BufferError, HerConfig, ReplayBuffer, RingState, TransitionRing};

/// Capacities and threshold of an [`IntegratedReplay`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct IntegratedConfig {
    /// Capacity of `D_replay` (all self-generated episodes), in transitions. Default 1e6.
    pub replay_capacity: usize,
    /// Capacity of `D_demo`, in transitions. Default 1e6.
    pub demo_capacity: usize,
    /// Capacity of `D_good`, in transitions. Default 1e5.
    pub good_capacity: usize,
    /// Capacity of `D_best` (one transition per episode), in transitions. Default 1e5.
    pub best_capacity: usize,
    /// `r_th`: a self-generated transition with reward strictly above it goes to `D_good`.
    /// Default 0 (task units; set it per task).
    pub reward_threshold: f32,
}

impl Default for IntegratedConfig {
    fn default() -> Self {
        IntegratedConfig {
            replay_capacity: 1_000_000,
            demo_capacity: 1_000_000,
            good_capacity: 100_000,
            best_capacity: 100_000,
            reward_threshold: 0.0,
        }
    }
}

/// Fractions of a mixed batch drawn from `D_replay`, `D_demo` and `D_good` (or `D_best`, see
/// [`IntegratedReplay::good_source`]). Each in `[0, 1]`, summing to 1 (±1e-4). The default is
/// Zuo et al.'s 0.7 / 0.2 / 0.1 (docs/zuo.md).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct MixProportions {
    /// Share of batch rows from `D_replay`, in `[0, 1]`.
    pub replay: f32,
    /// Share of batch rows from `D_demo`, in `[0, 1]`.
    pub demo: f32,
    /// Share of batch rows from `D_good` (from `D_best` until `D_good` holds more), in `[0, 1]`;
    /// the three sum to 1.
    pub good: f32,
}

impl Default for MixProportions {
    fn default() -> Self {
        MixProportions {
            replay: 0.7,
            demo: 0.2,
            good: 0.1,
        }
    }
}

impl MixProportions {
    /// Validated proportions.
    pub fn new(replay: f32, demo: f32, good: f32) -> Result<Self, BufferError> {
        let mix = MixProportions { replay, demo, good };
        mix.validate()?;
        Ok(mix)
    }

    /// Checks that each share is finite, in `[0, 1]`, and that they sum to 1 (within 1e-4).
    pub fn validate(&self) -> Result<(), BufferError> {
        let MixProportions { replay, demo, good } = *self;
        let invalid = |reason| BufferError::InvalidProportions {
            replay,
            demo,
            good,
            reason,
        };
        if [replay, demo, good]
            .iter()
            .any(|f| !(f.is_finite() && (0.0..=1.0).contains(f)))
        {
            return Err(invalid("every fraction must be finite and in [0, 1]"));
        }
        if ((replay + demo + good) - 1.0).abs() > 1e-4 {
            return Err(invalid("the fractions must sum to 1"));
        }
        Ok(())
    }

    /// Row counts `[replay, demo, good]` for a batch of `rows`, summing to exactly `rows`.
    ///
    /// Rounding by largest remainder: each source first gets `floor(rows * fraction)` (after
    /// normalising the fractions by their sum); the rows left over go one each to the sources
    /// with the largest fractional parts, ties in the order replay, demo, good. A source with
    /// fraction 0 never gets a row.
    pub fn row_counts(&self, rows: usize) -> [usize; 3] {
        let fractions = [self.replay as f64, self.demo as f64, self.good as f64];
        let total: f64 = fractions.iter().sum();
        if total <= 0.0 || rows == 0 {
            return [rows, 0, 0];
        }
        let exact = fractions.map(|f| f / total * rows as f64);
        let mut counts = exact.map(|e| e.floor() as usize);
        let mut order = [0usize, 1, 2];
        // Stable sort: ties keep the order replay, demo, good.
        order.sort_by(|&a, &b| {
            (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor()))
        });
        let mut assigned: usize = counts.iter().sum();
        for &source in order.iter().cycle().take(3 * rows) {
            if assigned >= rows {
                break;
            }
            if fractions[source] > 0.0 {
                counts[source] += 1;
                assigned += 1;
            }
        }
        while assigned > rows {
            let largest = (0..3).max_by_key(|&i| counts[i]).unwrap_or(0);
            counts[largest] -= 1;
            assigned -= 1;
        }
        counts
    }
}

/// Which buffer serves the "good" share of a mixed batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoodSource {
    /// `D_good`: transitions with reward above `r_th`.
    Good,
    /// `D_best`: the best transition of each episode, used until `D_good` holds more.
    Best,
}

/// Row counts of one [`IntegratedReplay::sample_mixed`] call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MixRows {
    /// Rows from `D_replay`.
    pub replay: usize,
    /// Rows from `D_demo`.
    pub demo: usize,
    /// Rows from `D_good` or `D_best`.
    pub good: usize,
    /// Which of the two the `good` rows come from.
    pub good_source: GoodSource,
}

/// Zuo et al.'s integrated experience replay (docs/zuo.md; Algorithm 1 of the paper).
///
/// * `replay` (`D_replay`): every self-generated episode, as a [`ReplayBuffer`] (HER applies).
/// * `demo` (`D_demo`): the demonstration episodes, a second [`ReplayBuffer`]; its rows are
///   flagged `is_demo`.
/// * `good` (`D_good`): single self-generated transitions whose reward is strictly above
///   `r_th`, in their own [`TransitionRing`].
/// * `best` (`D_best`): the highest-reward transition of each self-generated episode (the first
///   one on ties), in a [`TransitionRing`]. Every episode contributes its best transition,
///   whether or not it also went to `D_good`.
///
/// Switch rule: the good share of a batch comes from `D_best` until `D_good` holds strictly
/// more transitions than `D_best`, then from `D_good` (Algorithm 1, line 15).
#[derive(Debug, Clone)]
pub struct IntegratedReplay {
    config: IntegratedConfig,
    replay: ReplayBuffer,
    demo: ReplayBuffer,
    good: TransitionRing,
    best: TransitionRing,
}

impl IntegratedReplay {
    /// The four buffers, empty, for transitions of the given dimensions; fails on a non-finite
    /// `reward_threshold` or a capacity of zero.
    pub fn new(
        config: IntegratedConfig,
        observation_dim: usize,
        goal_dim: usize,
        action_dim: usize,
    ) -> Result<Self, BufferError> {
        if !config.reward_threshold.is_finite() {
            return Err(BufferError::InvalidConfig {
                config: "IntegratedConfig",
                field: "reward_threshold",
                value: config.reward_threshold,
                expected: "a finite reward",
            });
        }
        let dims = (observation_dim, goal_dim, action_dim);
        Ok(IntegratedReplay {
            config,
            replay: ReplayBuffer::named("replay", config.replay_capacity, dims.0, dims.1, dims.2)?,
            demo: ReplayBuffer::named("demo", config.demo_capacity, dims.0, dims.1, dims.2)?,
            good: TransitionRing::new("good", config.good_capacity, dims.0, dims.1, dims.2)?,
            best: TransitionRing::new("best", config.best_capacity, dims.0, dims.1, dims.2)?,
        })
    }

    /// The settings the buffers were built with.
    pub fn config(&self) -> &IntegratedConfig {
        &self.config
    }
    /// `D_replay`, the agent's own episodes.
    pub fn replay(&self) -> &ReplayBuffer {
        &self.replay
    }
    /// `D_demo`, the demonstrations.
    pub fn demo(&self) -> &ReplayBuffer {
        &self.demo
    }
    /// `D_good`, the self-generated transitions with a reward above `reward_threshold`.
    pub fn good(&self) -> &TransitionRing {
        &self.good
    }
    /// `D_best`, the highest-reward transition of each self-generated episode.
    pub fn best(&self) -> &TransitionRing {
        &self.best
    }

    /// Stores a self-generated episode: all of it in `D_replay`, its transitions with reward
    /// above `r_th` in `D_good`, its best transition in `D_best`.
    pub fn store_episode(&mut self, episode: Episode) -> Result<(), BufferError> {
        self.replay.check_episode(&episode)?;
        let threshold = self.config.reward_threshold;
        let mut best_t = 0;
        for (t, &reward) in episode.rewards.iter().enumerate() {
            if reward > threshold {
                self.good.push_from_episode(&episode, t);
            }
            if reward > episode.rewards[best_t] {
                best_t = t;
            }
        }
        self.best.push_from_episode(&episode, best_t);
        self.replay.store_episode(episode)
    }

    /// Restores saved contents: `replay` episodes (oldest first) into `D_replay` only, and the
    /// states of `D_good` and `D_best`. `D_demo` is not touched.
    pub fn import_state(
        &mut self,
        replay: Vec<Episode>,
        good: RingState,
        best: RingState,
    ) -> Result<(), BufferError> {
        let mut restored = self.clone();
        restored.replay.clear();
        for episode in replay {
            restored.replay.store_episode(episode)?;
        }
        restored.good.import_state(good)?;
        restored.best.import_state(best)?;
        *self = restored;
        Ok(())
    }

    /// Stores a demonstration episode in `D_demo` only.
    pub fn store_demo_episode(&mut self, episode: Episode) -> Result<(), BufferError> {
        self.demo.store_episode(episode)
    }

    /// The switch rule: `Good` once `D_good` holds more transitions than `D_best`.
    pub fn good_source(&self) -> GoodSource {
        if self.good.len_transitions() > self.best.len_transitions() {
            GoodSource::Good
        } else {
            GoodSource::Best
        }
    }

    /// Appends a mixed batch of `rows` rows to `out`: first the replay rows (relabelled by
    /// `her`), then the demo rows (relabelled by `her`, flagged `is_demo`), then the good rows
    /// (from [`IntegratedReplay::good_source`], stored goals and rewards). Row counts follow
    /// [`MixProportions::row_counts`]. A source asked for rows while empty is an error
    /// (set its fraction to 0, e.g. the demo share after Zuo's first `xi` episodes).
    pub fn sample_mixed(
        &self,
        rng: &mut ChaCha8Rng,
        rows: usize,
        mix: &MixProportions,
        her: &HerConfig,
        reward: Option<&dyn GoalReward>,
        out: &mut Batch,
    ) -> Result<MixRows, BufferError> {
        mix.validate()?;
        let [replay_rows, demo_rows, good_rows] = mix.row_counts(rows);
        let good_source = self.good_source();
        self.replay
            .sample(rng, replay_rows, her, reward, false, out)?;
        self.demo.sample(rng, demo_rows, her, reward, true, out)?;
        match good_source {
            GoodSource::Good => self.good.sample(rng, good_rows, false, out)?,
            GoodSource::Best => self.best.sample(rng, good_rows, false, out)?,
        }
        Ok(MixRows {
            replay: replay_rows,
            demo: demo_rows,
            good: good_rows,
            good_source,
        })
    }
}
