//! The training loop of the HER reference (Andrychowicz et al. 2017, appendix; `her/train.py`
//! of OpenAI baselines) as a [`Trainer`] whose whole state is in its fields: epochs of
//! `n_cycles` cycles; a cycle collects `rollouts_per_env` episodes from each of `n_envs`
//! environments ([`Trainer::collect`]), runs `n_batches` updates and one target update
//! ([`Trainer::update_cycle`]); each epoch ends with `n_test_rollouts` deterministic test
//! episodes ([`Trainer::test`]) and a log row, checkpoints and a plot
//! ([`Trainer::end_epoch`]).
//!
//! Data-parallel workers exchange data through the trainer's [`Collective`]: parameters are
//! broadcast from rank 0 at the start, gradients averaged inside every update, normaliser
//! sums and test figures summed, failures agreed on so that every worker stops together;
//! only rank 0 writes the run's files, every worker its own state file, committed as one set
//! (see [`Trainer::write_state`]). With [`SingleProcess`] every exchange is the identity.

mod codec;
mod state;
mod stats;

use std::path::{Path, PathBuf};
use std::time::Instant;

use herd_buffers::{
    BatchSource, HerConfig, IntegratedConfig, IntegratedReplay, ReplayBuffer,
    relabelled_transitions,
};
use herd_core::{Batch, Env, Episode, GoalReward};
use herd_learner::Normalizer;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::RunError;
use crate::agent::Agent;
use crate::checkpoint::{self, CheckpointMeta};
use crate::collective::{Collective, SingleProcess};
use crate::config::{DemoSettings, TrainConfig};
use crate::demos::Demos;
use crate::envs::TEST_SEED_OFFSET;
use crate::log::EpochRow;
use crate::rollout::{Acting, Rollouts, Start};
use crate::train::{RunOptions, TrainSummary, build_rollouts};

pub use state::{STATE_VERSION, pending_state_path, state_path};
pub use stats::{EpisodeSums, EpochSums, TestOutcome, UpdateMeans};

/// Where the run is: the epoch and cycle to run next and what has been done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Epochs completed.
    pub epoch: usize,
    /// Next cycle within `epoch` (0 at an epoch's start).
    pub cycle: usize,
    /// Environment steps, over all workers.
    pub env_steps: u64,
    /// Training episodes, over all workers.
    pub episodes: u64,
    /// Learner updates.
    pub updates: u64,
}

/// The training run: every value that decides what happens next is a field.
pub struct Trainer {
    config: TrainConfig,
    run_dir: PathBuf,
    options: RunOptions,
    collective: Box<dyn Collective>,
    agent: Agent,
    /// Training and test environments with their exploration state.
    rollouts: Rollouts,
    tests: Rollouts,
    source: BatchSource,
    /// The demonstrations, kept for resets to demo states, and the SHA-256 of their file
    /// (empty without demos): a resumed run refuses a changed file.
    demos: Option<(DemoSettings, Demos)>,
    demo_sha256: Vec<u8>,
    her: HerConfig,
    reward: Option<Box<dyn GoalReward>>,
    /// The run's one generator: starts, exploration, relabelling, batches, test episodes.
    rng: ChaCha8Rng,
    batch: Batch,
    counters: Counters,
    epoch_sums: EpochSums,
    /// Best test success so far (`None` until an epoch measured one).
    best: Option<f64>,
    /// `progress.csv` so far, header included.
    log: String,
    last_row: Option<EpochRow>,
    last_good: String,
    /// Wall time of earlier sessions of this run, and the start of this one.
    wall_before: f64,
    started: Instant,
}

impl Trainer {
    /// A new run of `config` in `run_dir` (nothing is written yet), for the worker
    /// `collective.rank()` of `collective.size()`.
    pub fn new(
        config: &TrainConfig,
        run_dir: &Path,
        options: &RunOptions,
        mut collective: Box<dyn Collective>,
    ) -> Result<Self, RunError> {
        let t = &config.training;
        let seed = if options.same_seed_on_every_rank {
            t.seed
        } else {
            t.seed.wrapping_add(collective.rank() as u64)
        };
        let mut rollouts = build_rollouts(config, t.n_envs, seed)?;
        let tests = build_rollouts(
            config,
            t.n_test_rollouts.max(1),
            seed.wrapping_add(TEST_SEED_OFFSET),
        )?;
        let spec = rollouts.spec().clone();
        let reward = rollouts.envs_mut()[0].goal_reward();
        let her = config.her;
        let focus = crate::focus::StackFocus::of(config, &spec)?;
        let mut agent = Agent::new(&config.algo, &spec, focus, t.batch_size, t.threads, seed)?;
        if let Some(init) = &options.init_from {
            let ckpt = checkpoint::load(init)?;
            checkpoint::check_init_from(&ckpt, config)?;
            agent
                .import_tensors(&ckpt.tensors)
                .map_err(|e| RunError::CheckpointData {
                    file: init.clone(),
                    what: "tensors",
                    source: Box::new(e),
                })?;
        }
        broadcast_parameters(&mut agent, collective.as_mut())?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6865_7264);
        let demos = match &config.demos {
            Some(settings) => {
                let demos = Demos::load_on(settings, &config.env, &spec, t.threads)?;
                agent.configure_demos(
                    settings.behaviour_cloning.map(|bc| bc.at(0, 0.0)),
                    settings.supervised_critic.map(|z| z.library),
                )?;
                // The reference feeds demo data to the normaliser too.
                feed_normalizers(
                    &mut agent,
                    collective.as_mut(),
                    &demos.episodes,
                    &her,
                    reward.as_deref(),
                    &mut rng,
                )?;
                Some((settings.clone(), demos))
            }
            None => None,
        };
        let demo_sha256 = match &demos {
            Some((settings, _)) => state::file_sha256(&settings.file)?,
            None => Vec::new(),
        };
        let source = batch_source(config, &run_dir.join("config.toml"), &spec, demos.as_ref())?;
        let batch = source.new_batch(t.batch_size);
        let mut log = EpochRow::header();
        log.push('\n');
        Ok(Trainer {
            config: config.clone(),
            run_dir: run_dir.to_path_buf(),
            options: options.clone(),
            collective,
            agent,
            rollouts,
            tests,
            source,
            demos,
            demo_sha256,
            her,
            reward,
            rng,
            batch,
            counters: Counters::default(),
            epoch_sums: EpochSums::default(),
            best: None,
            log,
            last_row: None,
            last_good: String::from("none yet"),
            wall_before: 0.0,
            started: Instant::now(),
        })
    }

    /// A new run in one process.
    pub fn single(
        config: &TrainConfig,
        run_dir: &Path,
        options: &RunOptions,
    ) -> Result<Self, RunError> {
        Self::new(config, run_dir, options, Box::new(SingleProcess))
    }

    /// The progress counters as they stand.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The buffer of self-generated episodes.
    pub fn own_replay(&self) -> &ReplayBuffer {
        self.source.own_replay()
    }

    /// Stores a self-generated episode in the run's batch source, as [`Trainer::collect`]
    /// does (the state benchmark fills a buffer this way).
    pub fn store_episode(&mut self, episode: Episode) -> Result<(), RunError> {
        Ok(self.source.store_episode(episode)?)
    }

    /// This worker's rank (0 writes the run's files).
    pub fn rank(&self) -> usize {
        self.collective.rank()
    }

    /// Whether this worker writes the run's files (rank 0).
    fn writes_files(&self) -> bool {
        self.collective.rank() == 0
    }

    /// Runs the remaining epochs and returns the summary. When the stop flag of the options
    /// is raised, the run stops after the current cycle, writes its state and returns
    /// [`RunError::Interrupted`].
    pub fn run(&mut self) -> Result<TrainSummary, RunError> {
        let t = self.config.training.clone();
        let bar = progress_bar(&self.options, (t.n_epochs * t.n_cycles) as u64);
        bar.set_position((self.counters.epoch * t.n_cycles + self.counters.cycle) as u64);
        while self.counters.epoch < t.n_epochs {
            while self.counters.cycle < t.n_cycles {
                for _ in 0..t.rollouts_per_env {
                    self.collect()?;
                }
                self.update_cycle()?;
                self.counters.cycle += 1;
                bar.inc(1);
                self.options.hook.call("cycle");
                if self.stop_requested() {
                    let state = self.write_state()?;
                    bar.abandon();
                    return Err(RunError::Interrupted {
                        epoch: self.counters.epoch,
                        cycle: self.counters.cycle,
                        state,
                    });
                }
            }
            let test = self.test()?;
            let row = self.end_epoch(&test)?;
            bar.set_message(match (row.test_success, row.test_return) {
                (Some(s), Some(r)) => {
                    format!("epoch {}: test success {s:.2}, return {r:.1}", row.epoch)
                }
                _ => format!("epoch {}: no test episodes", row.epoch),
            });
        }
        bar.finish();
        Ok(self.summary())
    }

    /// Whether any worker was asked to stop (all workers stop at the same cycle).
    fn stop_requested(&mut self) -> bool {
        let local = self
            .options
            .stop
            .as_ref()
            .is_some_and(|flag| flag.load(std::sync::atomic::Ordering::SeqCst));
        let mut votes = [local as u8 as f64];
        self.collective.sum_f64(&mut votes);
        votes[0] > 0.0
    }

    /// Writes this worker's state file atomically and returns its path.
    ///
    /// In a run of several workers the files of one moment form a set, and the set is
    /// committed as a whole, so that a kill at any point (even between two ranks' writes)
    /// leaves either the new set or the previous one complete:
    /// 1. every rank ≥ 1 writes its new state atomically to `state.rankN.next.herd`
    ///    ([`pending_state_path`]), leaving its committed `state.rankN.herd` alone;
    /// 2. once every rank succeeded, rank 0 learns the SHA-256 of each pending file and
    ///    writes its own `state.herd` atomically, listing those digests: the rename of
    ///    `state.herd` is the commit;
    /// 3. once it succeeded, every rank ≥ 1 renames its pending file to `state.rankN.herd`.
    ///
    /// [`Trainer::load_state`] takes for each rank the one of its two files whose digest
    /// `state.herd` lists. Any rank's failure stops every rank, naming it.
    pub fn write_state(&mut self) -> Result<PathBuf, RunError> {
        let (rank, size) = (self.collective.rank(), self.collective.size());
        let path = state_path(&self.run_dir, rank);
        let hook = self.options.hook.clone();
        if size == 1 {
            let bytes = self.encode_state(&[]);
            checkpoint::write_atomic_with(&path, &bytes, &self.options.writer, &|| {
                hook.call("state.write")
            })?;
            return Ok(path);
        }
        let pending = state::pending_state_path(&self.run_dir, rank.max(1));
        let mut own = [0u8; 32];
        let written = if rank > 0 {
            let bytes = self.encode_state(&[]);
            own = state::digest(&bytes);
            checkpoint::write_atomic_with(&pending, &bytes, &self.options.writer, &|| {})
        } else {
            Ok(())
        };
        self.agreed(written)?;
        let members = self.share_digests(own);
        let committed = if rank == 0 {
            let bytes = self.encode_state(&members);
            checkpoint::write_atomic_with(&path, &bytes, &self.options.writer, &|| {
                hook.call("state.write")
            })
        } else {
            Ok(())
        };
        self.agreed(committed)?;
        let moved = if rank > 0 {
            std::fs::rename(&pending, &path).map_err(|source| RunError::Io {
                path: path.clone(),
                action: "moving the worker's pending state file into place",
                source,
            })
        } else {
            Ok(())
        };
        self.agreed(moved)?;
        Ok(path)
    }

    /// Every worker's `own` digest; returns those of ranks 1, 2, … (each rank ≥ 1 puts its
    /// 32 bytes, as eight integer-valued `f64`, into its own slot of a sum, so the sum is
    /// exact).
    fn share_digests(&mut self, own: [u8; 32]) -> Vec<[u8; 32]> {
        let (rank, size) = (self.collective.rank(), self.collective.size());
        let mut words = vec![0.0f64; 8 * (size - 1)];
        if rank > 0 {
            for (slot, chunk) in words[8 * (rank - 1)..8 * rank]
                .iter_mut()
                .zip(own.chunks_exact(4))
            {
                *slot = f64::from(u32::from_le_bytes(chunk.try_into().expect("4 bytes")));
            }
        }
        self.collective.sum_f64(&mut words);
        digests_from_words(&words)
    }

    /// Continues from the state files of the run in `run_dir` (the trainer was built from
    /// the run's config, with the run's number of workers): rank 0 reads `state.herd` and
    /// checks the worker count, every other rank the one of its files that `state.herd`
    /// lists (see [`Trainer::write_state`]); a pending file found committed is moved into
    /// place first. Any rank's failure stops every rank.
    pub fn load_state(&mut self) -> Result<(), RunError> {
        let (rank, size) = (self.collective.rank(), self.collective.size());
        let main = state_path(&self.run_dir, 0);
        let head = if rank == 0 {
            read_state_file(&main).and_then(|bytes| {
                let parts = state::StateParts::decode(&bytes, &main)?;
                parts.check_workers(size, &main)?;
                Ok(Some(parts))
            })
        } else {
            Ok(None)
        };
        let head = self.agreed(head)?;
        let mut words = vec![0.0f64; 8 * (size - 1)];
        if let Some(parts) = &head {
            for (slot, digest) in words.chunks_exact_mut(8).zip(&parts.membership.members) {
                for (w, chunk) in slot.iter_mut().zip(digest.chunks_exact(4)) {
                    *w = f64::from(u32::from_le_bytes(chunk.try_into().expect("4 bytes")));
                }
            }
        }
        self.collective.broadcast_f64(&mut words);
        let applied = match head {
            Some(parts) => self.apply_state(parts, &main),
            None => {
                let wanted = digests_from_words(&words)[rank - 1];
                self.load_member(wanted, &main)
            }
        };
        self.agreed(applied)
    }

    /// Rank ≥ 1: applies whichever of `state.rankN.herd` and its pending file has the
    /// digest `wanted` that rank 0's file `main` lists.
    fn load_member(&mut self, wanted: [u8; 32], main: &Path) -> Result<(), RunError> {
        let rank = self.collective.rank();
        let (path, pending) = (
            state_path(&self.run_dir, rank),
            state::pending_state_path(&self.run_dir, rank),
        );
        for candidate in [&path, &pending] {
            let bytes = match std::fs::read(candidate) {
                Ok(bytes) => bytes,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(source) => {
                    return Err(RunError::Io {
                        path: candidate.clone(),
                        action: "reading the worker's state file",
                        source,
                    });
                }
            };
            if state::digest(&bytes) != wanted {
                continue;
            }
            if candidate == &pending {
                // Killed between the commit and this rank's rename: finish it, so that the
                // next pending write cannot replace the committed file.
                std::fs::rename(&pending, &path).map_err(|source| RunError::Io {
                    path: path.clone(),
                    action: "moving the worker's pending state file into place",
                    source,
                })?;
            }
            let parts = state::StateParts::decode(&bytes, &path)?;
            return self.apply_state(parts, &path);
        }
        Err(RunError::State {
            file: path.clone(),
            message: format!(
                "neither it nor {} is the file of worker {rank} that {} lists (the worker's \
                 state is missing or belongs to another run)",
                pending.display(),
                main.display()
            ),
        })
    }

    /// One round of training episodes (one per environment): exploration (or uniform random
    /// actions during warm-up), starts at demo states as often as `demos.reset_fraction`
    /// says, the normaliser fed with the new episodes, the episodes stored.
    pub fn collect(&mut self) -> Result<(), RunError> {
        let acting = if self.counters.env_steps < self.config.exploration.warmup_steps {
            Acting::Random
        } else {
            Acting::Explore
        };
        let starts: Vec<Start> = match &self.demos {
            Some((s, d)) if s.reset_fraction > 0.0 => (0..self.rollouts.len())
                .map(|_| d.draw_start(s.reset_fraction, s.reset_window, &mut self.rng))
                .collect(),
            _ => vec![Start::Fresh; self.rollouts.len()],
        };
        let round = self
            .rollouts
            .round_from(&mut self.agent, acting, &mut self.rng, &starts);
        let round = self.agreed(round)?;
        let sums = &mut self.epoch_sums.train;
        for e in &round.episodes {
            self.counters.env_steps += e.len() as u64;
            self.counters.episodes += 1;
            sums.success += e.success() as u8 as f64;
            sums.ret += e.episode_return() as f64;
            sums.n += 1;
        }
        feed_normalizers(
            &mut self.agent,
            self.collective.as_mut(),
            &round.episodes,
            &self.her,
            self.reward.as_deref(),
            &mut self.rng,
        )?;
        for e in round.episodes {
            self.source.store_episode(e)?;
        }
        Ok(())
    }

    /// `n_batches` updates on batches of the run's composition, then the target update; skipped
    /// until the own replay holds a batch and the warm-up is over.
    pub fn update_cycle(&mut self) -> Result<(), RunError> {
        let (batch_size, n_batches) = (
            self.config.training.batch_size,
            self.config.training.n_batches,
        );
        let mut ready = self.source.len_transitions() >= batch_size
            && self.counters.env_steps >= self.config.exploration.warmup_steps;
        if self.collective.size() > 1 {
            // Episodes that end early make the workers' step counts differ; they must still
            // all update or all skip, since every update is a collective call.
            let mut votes = [f64::from(u8::from(ready))];
            self.collective.sum_f64(&mut votes);
            ready = votes[0] == self.collective.size() as f64;
        }
        if !ready {
            return Ok(());
        }
        // Nair et al.'s behaviour cloning, with λ2 and the Q-filter where the schedule has them.
        if let Some(bc) = self.demos.as_ref().and_then(|(s, _)| s.behaviour_cloning) {
            let fraction = self.counters.cycle as f64 / self.config.training.n_cycles as f64;
            self.agent
                .set_behaviour_cloning(bc.at(self.counters.epoch as u64, fraction));
        }
        // Zuo et al.: the supervised critic loss is active for the first xi episodes.
        let supervised = self
            .demos
            .as_ref()
            .and_then(|(s, _)| s.supervised_critic)
            .is_some_and(|z| self.counters.episodes < z.runner.xi_episodes);
        for _ in 0..n_batches {
            self.source.sample_into(
                &mut self.rng,
                batch_size,
                &self.her,
                self.reward.as_deref(),
                &mut self.batch,
            )?;
            let stats = self
                .agent
                .update_synced(&self.batch, supervised, self.collective.as_mut())
                .map_err(|source| RunError::NonFinite {
                    epoch: self.counters.epoch,
                    cycle: self.counters.cycle,
                    source,
                    last_good: self.last_good.clone(),
                });
            let stats = self.agreed(stats)?;
            self.epoch_sums.updates.add(&stats);
            self.counters.updates += 1;
        }
        self.agent.end_of_cycle();
        Ok(())
    }

    /// `n_test_rollouts` deterministic episodes, their figures summed over every worker.
    pub fn test(&mut self) -> Result<TestOutcome, RunError> {
        let wanted = self.config.training.n_test_rollouts;
        let mut out = TestOutcome::default();
        let mut n = 0usize;
        while n < wanted {
            let round = self
                .tests
                .round(&mut self.agent, Acting::Deterministic, &mut self.rng);
            let round = self.agreed(round)?;
            out.q += round.mean_q;
            out.rounds += 1.0;
            for e in round.episodes.iter().take(wanted - n) {
                out.success += e.success() as u8 as f64;
                out.ret += e.episode_return() as f64;
                n += 1;
            }
        }
        out.n = n as f64;
        let mut sums = [out.success, out.ret, out.n, out.q, out.rounds];
        self.collective.sum_f64(&mut sums);
        let [success, ret, n, q, rounds] = sums;
        Ok(TestOutcome {
            success,
            ret,
            n,
            q,
            rounds,
        })
    }

    /// The epoch's log row, then (rank 0) its checkpoints, `progress.csv` and the plot;
    /// moves the counters to the next epoch.
    pub fn end_epoch(&mut self, test: &TestOutcome) -> Result<EpochRow, RunError> {
        let sums = std::mem::take(&mut self.epoch_sums);
        let u = &sums.updates;
        let c = self.counters;
        let row = EpochRow {
            epoch: c.epoch,
            env_steps: c.env_steps,
            episodes: c.episodes,
            updates: c.updates,
            wall_s: self.wall_s(),
            test_success: test.success_rate(),
            test_return: test.mean_return(),
            train_success: sums.train.success_rate().unwrap_or(0.0),
            train_return: sums.train.mean_return().unwrap_or(0.0),
            mean_q: u.mean_of(u.q).unwrap_or(0.0),
            critic_loss: u.mean_of(u.critic).unwrap_or(0.0),
            actor_loss: UpdateMeans::mean(u.actor),
            bc_loss: UpdateMeans::mean(u.bc),
            q_filter_accept: UpdateMeans::mean(u.qf),
            supervised_loss: UpdateMeans::mean(u.sup),
            test_mean_q: test.mean_q(),
        };
        self.log.push_str(&row.to_csv());
        self.log.push('\n');
        // `best` is chosen on measured epochs only: an epoch without test episodes has no
        // success rate to compare.
        let improved = row
            .test_success
            .is_some_and(|s| self.best.is_none_or(|b| s >= b));
        if improved {
            self.best = row.test_success;
        }
        if self.writes_files() {
            self.write_epoch_files(&row, improved)?;
        }
        self.options.hook.call("epoch.files");
        self.counters.epoch += 1;
        self.counters.cycle = 0;
        self.last_row = Some(row);
        let every = self.config.training.state_every;
        if every > 0 && self.counters.epoch.is_multiple_of(every) {
            self.write_state()?;
            self.options.hook.call("epoch.state");
        }
        Ok(row)
    }

    /// Rank 0's files of an epoch, in this order: the checkpoints (`latest`, `best` when it
    /// improved, `epoch_NNNN` every `save_every` epochs), then `progress.csv`, then the plot;
    /// the state follows in [`Trainer::end_epoch`]. Each is written atomically, so a kill at
    /// any point leaves every file either as it was or complete, `progress.csv` never lists
    /// an epoch whose `latest.safetensors` is missing, and the state is never ahead of the
    /// files (a resumed run rewrites them identically from the state).
    fn write_epoch_files(&mut self, row: &EpochRow, improved: bool) -> Result<(), RunError> {
        let meta = CheckpointMeta {
            format: checkpoint::FORMAT.into(),
            config: self.config.to_toml(),
            epoch: row.epoch,
            env_steps: row.env_steps,
            test_success: row.test_success,
            sha256: String::new(),
        };
        let tensors = self.agent.export_tensors();
        let latest = self.run_dir.join("latest.safetensors");
        let writer = &self.options.writer;
        checkpoint::save_with(&latest, &tensors, &meta, writer)?;
        if improved {
            checkpoint::save_with(
                &self.run_dir.join("best.safetensors"),
                &tensors,
                &meta,
                writer,
            )?;
        }
        if row.epoch.is_multiple_of(self.config.training.save_every) {
            checkpoint::save_with(
                &self
                    .run_dir
                    .join(format!("epoch_{:04}.safetensors", row.epoch)),
                &tensors,
                &meta,
                writer,
            )?;
        }
        self.last_good = latest.display().to_string();
        self.options.hook.call("epoch.checkpoints");
        checkpoint::write_atomic_with(
            &self.run_dir.join("progress.csv"),
            self.log.as_bytes(),
            &self.options.writer,
            &|| {},
        )?;
        if let Ok(table) = crate::log::ProgressTable::parse(&self.log) {
            let file = self.run_dir.join("learning_curve.png");
            crate::plot::learning_curves(&table, &file, &self.rollouts.spec().name)?;
        }
        Ok(())
    }

    fn wall_s(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// The summary of the run so far.
    pub fn summary(&self) -> TrainSummary {
        let last = self.last_row.unwrap_or_default();
        TrainSummary {
            success_rate: last.test_success,
            mean_return: last.test_return,
            best_success_rate: self.best,
            epochs: self.counters.epoch,
            episodes: self.counters.episodes,
            env_steps: self.counters.env_steps,
            updates: self.counters.updates,
            wall_s: self.wall_s(),
            run_dir: self.run_dir.clone(),
        }
    }

    /// Every worker learns whether every worker could go on: this worker's own error is
    /// returned as it is; a failure of another worker stops this one too.
    fn agreed<T>(&mut self, local: Result<T, RunError>) -> Result<T, RunError> {
        let outcome = local.as_ref().map(|_| ()).map_err(ToString::to_string);
        let agreed = self.collective.agree(outcome);
        let value = local?;
        agreed.map_err(RunError::Worker)?;
        Ok(value)
    }
}

/// The composition of the run's batches: Zuo et al.'s integrated replay when configured,
/// else the own replay plus `demo_batch_size` demo rows (default `batch_size / 8`) when there
/// are demos, else the own replay alone. Errors name `config_file`, the run's copy of the
/// config.
fn batch_source(
    config: &TrainConfig,
    config_file: &Path,
    spec: &herd_core::EnvSpec,
    demos: Option<&(DemoSettings, Demos)>,
) -> Result<BatchSource, RunError> {
    let t = &config.training;
    let replay = ReplayBuffer::for_spec(spec, t.buffer_size)?;
    let Some((settings, d)) = demos else {
        return Ok(BatchSource::Replay(replay));
    };
    let Some(integrated) = settings.integrated_replay else {
        return Ok(BatchSource::WithDemos {
            replay,
            demo: d.buffer.clone(),
            demo_rows: settings.demo_batch_size.unwrap_or(t.batch_size / 8),
            demo_her: (!settings.relabel).then(HerConfig::none),
        });
    };
    let bad = |source| RunError::ConfigField {
        file: config_file.to_path_buf(),
        field: "demos.integrated_replay",
        source,
    };
    let mix = integrated.library;
    mix.validate().map_err(bad)?;
    let demo_transitions: usize = d.episodes.iter().map(Episode::len).sum();
    let sizes = IntegratedConfig {
        replay_capacity: t.buffer_size,
        demo_capacity: demo_transitions.max(1),
        good_capacity: (t.buffer_size / 10).max(1),
        best_capacity: (t.buffer_size / 10).max(1),
        reward_threshold: integrated.runner.reward_threshold,
    };
    let mut replay = IntegratedReplay::new(
        sizes,
        spec.observation_dim,
        spec.goal_dim,
        spec.action.slice_len(),
    )?;
    for e in &d.episodes {
        replay.store_demo_episode(e.clone())?;
    }
    Ok(BatchSource::Integrated {
        replay: Box::new(replay),
        mix,
    })
}

/// Feeds the normalisers as the reference does: HER-relabelled transitions sampled from the
/// new episodes (as many as they hold), summed over every worker, then the statistics
/// recomputed. In one process the rows go straight into the running sums (the order of the
/// additions decides the bits of the sums).
fn feed_normalizers(
    agent: &mut Agent,
    collective: &mut dyn Collective,
    episodes: &[Episode],
    her: &HerConfig,
    reward: Option<&dyn GoalReward>,
    rng: &mut ChaCha8Rng,
) -> Result<(), RunError> {
    let batch = relabelled_transitions(episodes, her, reward, rng)?;
    // With focus features the observation normaliser also covers them, for each row's goal.
    let observations =
        agent.input_observations(&batch.observations, &batch.desired_goals, batch.len());
    let (obs_norm, goal_norm) = agent.normalizers_mut();
    if collective.size() == 1 {
        obs_norm.update(&observations);
        goal_norm.update(&batch.desired_goals);
    } else {
        for (norm, rows) in [
            (&mut *obs_norm, &*observations),
            (&mut *goal_norm, &batch.desired_goals),
        ] {
            let mut local = Normalizer::new(
                norm.size(),
                norm.norm_eps,
                norm.norm_clip,
                norm.clip_raw,
                norm.enabled,
            );
            local.update(rows);
            let stats = local.stats();
            let mut sums: Vec<f64> = stats.sum.iter().chain(&stats.sumsq).copied().collect();
            sums.push(stats.count);
            collective.sum_f64(&mut sums);
            let size = norm.size();
            norm.merge(&herd_learner::NormalizerStats {
                sum: sums[..size].to_vec(),
                sumsq: sums[size..2 * size].to_vec(),
                count: sums[2 * size],
            });
        }
    }
    obs_norm.recompute_stats();
    goal_norm.recompute_stats();
    Ok(())
}

/// Reads a state file, naming it on failure.
fn read_state_file(path: &Path) -> Result<Vec<u8>, RunError> {
    std::fs::read(path).map_err(|source| RunError::Io {
        path: path.to_path_buf(),
        action: "reading the state file",
        source,
    })
}

/// Digests sent as eight integer-valued `f64` each (see [`Trainer::share_digests`]).
fn digests_from_words(words: &[f64]) -> Vec<[u8; 32]> {
    words
        .chunks_exact(8)
        .map(|slot| {
            let mut d = [0u8; 32];
            for (chunk, &w) in d.chunks_exact_mut(4).zip(slot) {
                chunk.copy_from_slice(&(w as u32).to_le_bytes());
            }
            d
        })
        .collect()
}

/// Every worker starts from rank 0's parameters (and optimiser moments).
fn broadcast_parameters(
    agent: &mut Agent,
    collective: &mut dyn Collective,
) -> Result<(), RunError> {
    let mut tensors = agent.export_tensors();
    crate::collective::broadcast_tensors(collective, &mut tensors);
    agent.import_tensors(&tensors)?;
    Ok(())
}

fn progress_bar(options: &RunOptions, cycles: u64) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some(cycles),
        if options.progress {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cycles ({per_sec}, ETA {eta}) {msg}",
        )
        .expect("valid template"),
    );
    bar
}
