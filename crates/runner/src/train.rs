//! The training loop of the reference (docs/ddpg-her.md): epochs of `n_cycles` cycles; a
//! cycle collects `rollouts_per_env` episodes from each of `n_envs` environments, feeds the
//! normaliser, runs `n_batches` updates and one target update; each epoch ends with
//! `n_test_rollouts` deterministic test episodes, a log row, checkpoints and a plot.

use std::path::{Path, PathBuf};
use std::time::Instant;

use herd_buffers::{
    GoalStrategy, HerConfig, IntegratedConfig, IntegratedReplay, MixProportions, ReplayBuffer,
};
use herd_core::{Batch, Episode, GoalReward};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::RunError;
use crate::agent::{Agent, Explorer, StepStats};
use crate::checkpoint::{self, CheckpointMeta};
use crate::config::{Strategy, TrainConfig};
use crate::demos::Demos;
use crate::envs::{TEST_SEED_OFFSET, WORKER_SEED_STRIDE, make_env};
use crate::log::{EpochRow, ProgressTable};
use crate::rollout::{ActionMode, Rollouts, Start};
use herd_learner::{BehaviourCloning, SupervisedCritic};

/// Options of a run that are not part of the experiment.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Draw a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
    /// Start from the weights, optimiser and normaliser of this checkpoint.
    pub init_from: Option<PathBuf>,
}

/// The one-line summary of a run (`--json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TrainSummary {
    /// Test success rate of the last epoch.
    pub success_rate: f64,
    /// Mean test return of the last epoch.
    pub mean_return: f64,
    pub best_success_rate: f64,
    pub epochs: usize,
    /// Training episodes collected.
    pub episodes: u64,
    pub env_steps: u64,
    pub updates: u64,
    pub wall_s: f64,
    pub run_dir: PathBuf,
}

pub(crate) fn her_config(config: &TrainConfig) -> HerConfig {
    HerConfig {
        strategy: match config.her.strategy {
            Strategy::Future => GoalStrategy::Future,
            Strategy::Final => GoalStrategy::Final,
            Strategy::Episode => GoalStrategy::Episode,
            Strategy::None => GoalStrategy::None,
        },
        replay_k: config.her.replay_k,
        relabel_only_if_object_moved: config.her.relabel_only_if_moved,
    }
}

/// Builds `n` environments with the reference worker seeds `base + stride · rank`.
pub(crate) fn build_rollouts(
    config: &TrainConfig,
    n: usize,
    base_seed: u64,
) -> Result<Rollouts, RunError> {
    let envs = (0..n)
        .map(|rank| {
            make_env(
                &config.env,
                base_seed.wrapping_add(WORKER_SEED_STRIDE * rank as u64),
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let action = envs[0].spec().action;
    let explorers = (0..n)
        .map(|_| Explorer::new(&config.exploration, action))
        .collect();
    Ok(Rollouts::new(envs, explorers, config.training.threads > 1))
}

/// Feeds the normalisers as the reference does: with HER-relabelled transitions sampled from
/// the new episodes (as many as they hold), then recomputes the statistics.
fn update_normalizer(
    agent: &mut Agent,
    episodes: &[Episode],
    her: &HerConfig,
    reward: Option<&dyn GoalReward>,
    rng: &mut ChaCha8Rng,
) -> Result<(), RunError> {
    let first = &episodes[0];
    let total: usize = episodes.iter().map(Episode::len).sum();
    let mut buffer = ReplayBuffer::new(
        total,
        first.observation_dim,
        first.goal_dim,
        first.action_dim,
    )?;
    for e in episodes {
        buffer.store_episode(e.clone())?;
    }
    let mut batch = buffer.new_batch(total);
    buffer.sample(rng, total, her, reward, false, &mut batch)?;
    let (obs_norm, goal_norm) = agent.normalizers_mut();
    obs_norm.update(&batch.observations);
    goal_norm.update(&batch.desired_goals);
    obs_norm.recompute_stats();
    goal_norm.recompute_stats();
    Ok(())
}

/// Running means of update figures over an epoch.
#[derive(Default)]
struct Means {
    n: usize,
    critic: f64,
    q: f64,
    actor: (f64, usize),
    bc: (f64, usize),
    qf: (f64, usize),
    sup: (f64, usize),
}

impl Means {
    fn add(&mut self, s: &StepStats) {
        self.n += 1;
        self.critic += s.critic_loss as f64;
        self.q += s.mean_q as f64;
        for (acc, v) in [
            (&mut self.actor, s.actor_loss),
            (&mut self.bc, s.bc_loss),
            (&mut self.qf, s.q_filter_accept),
            (&mut self.sup, s.supervised_loss),
        ] {
            if let Some(v) = v {
                acc.0 += v as f64;
                acc.1 += 1;
            }
        }
    }
    fn mean(acc: (f64, usize)) -> Option<f64> {
        (acc.1 > 0).then(|| acc.0 / acc.1 as f64)
    }
}

/// Trains as `config` says, writing everything into `run_dir`.
pub fn train(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
) -> Result<TrainSummary, RunError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |e: std::io::Error| RunError::Io {
            path: path.clone(),
            message: e.to_string(),
        }
    };
    std::fs::create_dir_all(run_dir).map_err(io(run_dir))?;
    checkpoint::write_atomic(&run_dir.join("config.toml"), config.to_toml().as_bytes())?;
    let t = &config.training;
    let seed = t.seed;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(t.threads)
        .build()
        .map_err(|e| RunError::Env(format!("thread pool: {e}")))?;
    pool.install(|| train_in_pool(config, run_dir, options, seed))
}

fn train_in_pool(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
    seed: u64,
) -> Result<TrainSummary, RunError> {
    let t = &config.training;
    let start = Instant::now();
    let mut rollouts = build_rollouts(config, t.n_envs, seed)?;
    let mut tests = build_rollouts(
        config,
        t.n_test_rollouts.max(1),
        seed.wrapping_add(TEST_SEED_OFFSET),
    )?;
    let spec = rollouts.spec().clone();
    let reward = rollouts.envs_mut()[0].goal_reward();
    let reward_ref: Option<&dyn GoalReward> = reward.as_deref();
    let her = her_config(config);
    let mut agent = Agent::new(&config.algo, &spec, t.batch_size, t.threads, seed)?;
    if let Some(init) = &options.init_from {
        let ckpt = checkpoint::load(init)?;
        agent
            .import_tensors(&ckpt.tensors)
            .map_err(|e| RunError::Checkpoint {
                file: init.clone(),
                message: e.to_string(),
            })?;
    }
    let mut buffer = ReplayBuffer::for_spec(&spec, t.buffer_size)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6865_7264);
    // Demonstrations: validated against the environment before anything trains.
    let demos = match &config.demos {
        Some(settings) => {
            let demos = Demos::load(settings, &config.env, &spec)?;
            agent.configure_demos(
                settings.behaviour_cloning.map(|b| BehaviourCloning {
                    lambda1: b.lambda1,
                    lambda2: b.lambda2,
                    q_filter: b.q_filter,
                }),
                settings.supervised_critic.map(|z| SupervisedCritic {
                    epsilon: z.epsilon,
                    margin: z.margin,
                    lambda: z.lambda,
                }),
            )?;
            // The reference feeds demo data to the normaliser too.
            update_normalizer(&mut agent, &demos.episodes, &her, reward_ref, &mut rng)?;
            Some((settings.clone(), demos))
        }
        None => None,
    };
    let demo_rows = demos
        .as_ref()
        .map(|(s, _)| s.demo_batch_size.unwrap_or(t.batch_size / 8))
        .unwrap_or(0);
    let mut batch: Batch = buffer.new_batch(t.batch_size);
    // Zuo et al.'s integrated replay replaces the plain replay + demo rows when configured.
    let mut integrated = match demos
        .as_ref()
        .and_then(|(s, d)| s.integrated_replay.map(|i| (i, d)))
    {
        Some((settings, d)) => {
            let bad = |e: herd_buffers::BufferError| RunError::Config {
                file: PathBuf::from("[demos.integrated_replay]"),
                message: e.to_string(),
            };
            let mix =
                MixProportions::new(settings.replay, settings.demo, settings.good).map_err(bad)?;
            let demo_transitions: usize = d.episodes.iter().map(Episode::len).sum();
            let sizes = IntegratedConfig {
                replay_capacity: t.buffer_size,
                demo_capacity: demo_transitions.max(1),
                good_capacity: (t.buffer_size / 10).max(1),
                best_capacity: (t.buffer_size / 10).max(1),
                reward_threshold: settings.reward_threshold,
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
            Some((replay, mix))
        }
        None => None,
    };

    let bar = ProgressBar::with_draw_target(
        Some((t.n_epochs * t.n_cycles) as u64),
        if options.progress {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cycles ({per_sec}, ETA {eta}) {msg}")
            .expect("valid template"),
    );

    let csv_path = run_dir.join("progress.csv");
    let mut csv = EpochRow::header();
    csv.push('\n');
    let (mut env_steps, mut episodes_done, mut updates) = (0u64, 0u64, 0u64);
    let mut best = f64::NEG_INFINITY;
    let mut last_good = String::from("none yet");
    let mut last_row = EpochRow::default();
    for epoch in 0..t.n_epochs {
        let mut means = Means::default();
        let (mut train_success, mut train_return, mut train_n) = (0.0f64, 0.0f64, 0usize);
        for cycle in 0..t.n_cycles {
            for _ in 0..t.rollouts_per_env {
                let mode = if env_steps < config.exploration.warmup_steps {
                    ActionMode::Random
                } else {
                    ActionMode::Explore
                };
                let starts: Vec<Start> = match &demos {
                    Some((s, d)) if s.reset_fraction > 0.0 => (0..rollouts.len())
                        .map(|_| d.draw_start(s.reset_fraction, &mut rng))
                        .collect(),
                    _ => vec![Start::Fresh; rollouts.len()],
                };
                let round = rollouts.round_from(&mut agent, mode, &mut rng, &starts)?;
                for e in &round.episodes {
                    env_steps += e.len() as u64;
                    episodes_done += 1;
                    train_success += e.success() as u8 as f64;
                    train_return += e.episode_return() as f64;
                    train_n += 1;
                }
                update_normalizer(&mut agent, &round.episodes, &her, reward_ref, &mut rng)?;
                for e in round.episodes {
                    match &mut integrated {
                        Some((replay, _)) => replay.store_episode(e)?,
                        None => buffer.store_episode(e)?,
                    }
                }
            }
            let own = match &integrated {
                Some((replay, _)) => replay.replay().len_transitions(),
                None => buffer.len_transitions(),
            };
            let ready = own >= t.batch_size && env_steps >= config.exploration.warmup_steps;
            if ready {
                // Zuo et al.: the supervised critic loss is active for the first xi episodes.
                let supervised = demos
                    .as_ref()
                    .and_then(|(s, _)| s.supervised_critic)
                    .is_some_and(|z| episodes_done < z.xi_episodes);
                for _ in 0..t.n_batches {
                    batch.clear();
                    if let Some((replay, mix)) = &integrated {
                        replay.sample_mixed(
                            &mut rng,
                            t.batch_size,
                            mix,
                            &her,
                            reward_ref,
                            &mut batch,
                        )?;
                    } else {
                        // N − N_D rows from the agent's own replay, N_D from the demos (Nair et al.);
                        // HER relabelling applies to both.
                        buffer.sample(
                            &mut rng,
                            t.batch_size - demo_rows,
                            &her,
                            reward_ref,
                            false,
                            &mut batch,
                        )?;
                        if let Some((_, d)) = &demos
                            && demo_rows > 0
                        {
                            d.buffer
                                .sample(&mut rng, demo_rows, &her, reward_ref, true, &mut batch)?;
                        }
                    }
                    let stats =
                        agent
                            .update(&batch, supervised)
                            .map_err(|source| RunError::NonFinite {
                                epoch,
                                cycle,
                                source,
                                last_good: last_good.clone(),
                            })?;
                    means.add(&stats);
                    updates += 1;
                }
                agent.end_of_cycle();
            }
            bar.inc(1);
        }
        // Deterministic test episodes.
        let (mut test_success, mut test_return, mut test_q) = (0.0f64, 0.0f64, 0.0f64);
        let mut n_test = 0usize;
        while n_test < t.n_test_rollouts {
            let round = tests.round(&mut agent, ActionMode::Deterministic, &mut rng)?;
            test_q += round.mean_q;
            for e in round.episodes.iter().take(t.n_test_rollouts - n_test) {
                test_success += e.success() as u8 as f64;
                test_return += e.episode_return() as f64;
                n_test += 1;
            }
        }
        let rounds = t.n_test_rollouts.div_ceil(tests.len()).max(1) as f64;
        let n = means.n.max(1) as f64;
        let row = EpochRow {
            epoch,
            env_steps,
            episodes: episodes_done,
            updates,
            wall_s: start.elapsed().as_secs_f64(),
            test_success: test_success / n_test.max(1) as f64,
            test_return: test_return / n_test.max(1) as f64,
            train_success: train_success / train_n.max(1) as f64,
            train_return: train_return / train_n.max(1) as f64,
            mean_q: means.q / n,
            critic_loss: means.critic / n,
            actor_loss: Means::mean(means.actor),
            bc_loss: Means::mean(means.bc),
            q_filter_accept: Means::mean(means.qf),
            supervised_loss: Means::mean(means.sup),
            test_mean_q: test_q / rounds,
        };
        csv.push_str(&row.to_csv());
        csv.push('\n');
        checkpoint::write_atomic(&csv_path, csv.as_bytes())?;

        let meta = CheckpointMeta {
            format: checkpoint::FORMAT.into(),
            config: config.to_toml(),
            epoch,
            env_steps,
            test_success: row.test_success,
        };
        let tensors = agent.export_tensors();
        let latest = run_dir.join("latest.safetensors");
        checkpoint::save(&latest, &tensors, &meta)?;
        if row.test_success >= best {
            best = row.test_success;
            checkpoint::save(&run_dir.join("best.safetensors"), &tensors, &meta)?;
        }
        if epoch % t.save_every == 0 {
            checkpoint::save(
                &run_dir.join(format!("epoch_{epoch:04}.safetensors")),
                &tensors,
                &meta,
            )?;
        }
        last_good = latest.display().to_string();
        if let Ok(table) = ProgressTable::parse(&csv) {
            crate::plot::learning_curves(&table, &run_dir.join("learning_curve.png"), &spec.name)
                .map_err(|e| RunError::Plot(e.to_string()))?;
        }
        bar.set_message(format!(
            "epoch {epoch}: test success {:.2}, return {:.1}",
            row.test_success, row.test_return
        ));
        last_row = row;
    }
    bar.finish();
    Ok(TrainSummary {
        success_rate: last_row.test_success,
        mean_return: last_row.test_return,
        best_success_rate: best.max(0.0),
        epochs: t.n_epochs,
        episodes: episodes_done,
        env_steps,
        updates,
        wall_s: start.elapsed().as_secs_f64(),
        run_dir: run_dir.to_path_buf(),
    })
}
