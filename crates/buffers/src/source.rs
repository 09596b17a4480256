//! Where a training batch comes from: one type for the three compositions a run can use, and
//! the normaliser feed that sits beside it.

use herd_core::{Batch, Episode, GoalReward};
use rand_chacha::ChaCha8Rng;

use crate::{BufferError, HerConfig, IntegratedReplay, MixProportions, ReplayBuffer};

/// The composition of every training batch of a run.
///
/// * [`BatchSource::Replay`]: all rows from the agent's own replay (DDPG + HER).
/// * [`BatchSource::WithDemos`]: `rows − demo_rows` rows from the own replay, then
///   `demo_rows` rows from a demonstration buffer, flagged `is_demo` (Nair et al. 2018,
///   section 4.1; HER relabelling applies to both unless `demo_her` says otherwise for the
///   demo rows).
/// * [`BatchSource::Integrated`]: Zuo et al.'s integrated replay mixed by
///   [`MixProportions`] ([`IntegratedReplay::sample_mixed`]).
///
/// Self-generated episodes go in through [`BatchSource::store_episode`]; demonstrations are
/// given when the source is built and never change.
#[derive(Debug, Clone)]
pub enum BatchSource {
    /// The agent's own replay only.
    Replay(ReplayBuffer),
    /// Own replay plus a fixed number of demonstration rows per batch (Nair et al.).
    WithDemos {
        /// The agent's own episodes.
        replay: ReplayBuffer,
        /// The demonstrations.
        demo: ReplayBuffer,
        /// Demonstration rows in each batch.
        demo_rows: usize,
        /// Relabelling of the demo rows; `None`: the batch's (`her` of
        /// [`BatchSource::sample_into`]). [`HerConfig::none`] keeps each demonstration's
        /// own goal.
        demo_her: Option<HerConfig>,
    },
    /// Zuo et al.'s integrated replay.
    Integrated {
        /// The four buffers.
        replay: Box<IntegratedReplay>,
        /// The batch shares of `D_replay`, `D_demo` and `D_good` / `D_best`.
        mix: MixProportions,
    },
}

impl BatchSource {
    /// Stores a self-generated episode (in `D_replay`, `D_good` and `D_best` for the
    /// integrated replay).
    pub fn store_episode(&mut self, episode: Episode) -> Result<(), BufferError> {
        match self {
            BatchSource::Replay(replay) | BatchSource::WithDemos { replay, .. } => {
                replay.store_episode(episode)
            }
            BatchSource::Integrated { replay, .. } => replay.store_episode(episode),
        }
    }

    /// Self-generated transitions stored (demonstrations not counted): the run starts
    /// updating once this reaches a batch.
    pub fn len_transitions(&self) -> usize {
        self.own_replay().len_transitions()
    }

    /// The buffer of self-generated episodes.
    pub fn own_replay(&self) -> &ReplayBuffer {
        match self {
            BatchSource::Replay(replay) | BatchSource::WithDemos { replay, .. } => replay,
            BatchSource::Integrated { replay, .. } => replay.replay(),
        }
    }

    /// An empty batch of the source's dimensions with room for `rows` rows.
    pub fn new_batch(&self, rows: usize) -> Batch {
        self.own_replay().new_batch(rows)
    }

    /// Clears `out` and fills it with `rows` rows of this source's composition. The order
    /// of draws from `rng` is: own replay rows, then demo rows (then good rows for the
    /// integrated replay).
    pub fn sample_into(
        &self,
        rng: &mut ChaCha8Rng,
        rows: usize,
        her: &HerConfig,
        reward: Option<&dyn GoalReward>,
        out: &mut Batch,
    ) -> Result<(), BufferError> {
        out.clear();
        match self {
            BatchSource::Replay(replay) => replay.sample(rng, rows, her, reward, false, out),
            BatchSource::WithDemos {
                replay,
                demo,
                demo_rows,
                demo_her,
            } => {
                if *demo_rows > rows {
                    return Err(BufferError::DemoRows {
                        demo_rows: *demo_rows,
                        rows,
                    });
                }
                replay.sample(rng, rows - demo_rows, her, reward, false, out)?;
                if *demo_rows > 0 {
                    let demo_her = demo_her.as_ref().unwrap_or(her);
                    demo.sample(rng, *demo_rows, demo_her, reward, true, out)?;
                }
                Ok(())
            }
            BatchSource::Integrated { replay, mix } => replay
                .sample_mixed(rng, rows, mix, her, reward, out)
                .map(|_| ()),
        }
    }
}

/// The normaliser feed of the HER reference: as many rows as `episodes` hold transitions,
/// sampled from them with HER relabelling (so the normaliser sees relabelled goals), in a
/// batch the caller feeds to its normalisers. `episodes` must not be empty.
pub fn relabelled_transitions(
    episodes: &[Episode],
    her: &HerConfig,
    reward: Option<&dyn GoalReward>,
    rng: &mut ChaCha8Rng,
) -> Result<Batch, BufferError> {
    let first = episodes.first().ok_or(BufferError::NoEpisodes {
        buffer: "normaliser feed",
    })?;
    let total: usize = episodes.iter().map(Episode::len).sum();
    let mut buffer = ReplayBuffer::named(
        "normaliser feed",
        total.max(1),
        first.observation_dim,
        first.goal_dim,
        first.action_dim,
    )?;
    for e in episodes {
        buffer.store_episode(e.clone())?;
    }
    let mut batch = buffer.new_batch(total);
    buffer.sample(rng, total, her, reward, false, &mut batch)?;
    Ok(batch)
}
