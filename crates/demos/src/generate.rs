//! Seeded demo generation on an explicit thread pool, independent of the thread count.

use herd_core::{Env, Episode, Policy};
use herd_record::SceneFrame;
use herd_sim::{ActionMode, ArmEnv, ArmEnvConfig};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::scene::scene_frame;
use crate::{DemoError, DemoOptions, ScriptParams, ScriptedDemonstrator};

/// Demonstrations made by [`generate`], in episode order.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// The kept episodes (`is_demo = true`).
    pub episodes: Vec<Episode>,
    /// The reset seed of each kept episode.
    pub seeds: Vec<u64>,
    /// One [`SceneFrame`] per state of each kept episode (`T + 1`), when
    /// [`DemoOptions::record_scene`] is set.
    pub scenes: Option<Vec<Vec<SceneFrame>>>,
    /// How many episodes were attempted and kept, and their mean figures.
    pub report: GenerateReport,
}

/// What a generation run achieved. The success rate is always over every attempted episode,
/// also when only successful ones are kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerateReport {
    /// Episodes kept.
    pub episodes: usize,
    /// Episodes run (more than `episodes` with `only_successful`).
    pub attempted: usize,
    /// Successful attempted episodes (`is_success` of the last step).
    pub successes: usize,
    /// `successes / attempted`: the demonstrator's success rate.
    pub success_rate: f64,
    /// Attempted episodes spoiled on purpose (`poor_fraction`).
    pub poor_episodes: usize,
    /// Successes among the attempted episodes that were not spoiled on purpose.
    pub clean_success_rate: f64,
    /// Episodes the simulator truncated because its physics diverged.
    pub diverged: usize,
    /// Mean length of the kept episodes, steps.
    pub mean_length: f64,
    /// Mean return of the kept episodes.
    pub mean_return: f64,
}

/// The reset seed of episode `index` of a run seeded with `seed`:
/// `splitmix64(splitmix64(seed) ^ index · 0x9E3779B97F4A7C15)` (splitmix64 as in Steele,
/// Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014), so that
/// episode `i` is the same whatever the thread count or the number of episodes.
///
/// The one episode seeding of the workspace: demo generation here, and the runner's
/// `eval` and recorded demo files. Unlike `seed + k · stride`, the seeds of two runs with
/// nearby base seeds (e.g. the workers of a data-parallel run, seeded `seed + rank · 10⁶`)
/// do not overlap.
pub fn episode_seed(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One episode and what is known about it.
struct Attempt {
    episode: Episode,
    seed: u64,
    scenes: Option<Vec<SceneFrame>>,
    poor: bool,
    diverged: bool,
}

/// Runs the scripted demonstrator for one episode of `env`, reset with `seed`.
fn run_episode(
    env: &mut ArmEnv,
    params: &ScriptParams,
    options: &DemoOptions,
    index: usize,
    seed: u64,
) -> Result<Attempt, DemoError> {
    let mut demonstrator =
        ScriptedDemonstrator::new(params.clone(), options.clone(), splitmix64(seed));
    let poor = demonstrator.poor_kind().is_some();
    let mut obs = env.reset(Some(seed));
    let mut episode = Episode::start(env.spec(), &obs).map_err(|source| DemoError::Episode {
        episode: index,
        source,
    })?;
    episode.is_demo = true;
    let mut scenes = options
        .record_scene
        .then(|| vec![scene_frame(&env.scene())]);
    let mut action = vec![0.0f32; env.spec().action.slice_len()];
    let mut intended = action.clone();
    let mut diverged = false;
    loop {
        demonstrator.act(&obs, &mut action);
        let step = env.try_step(&action)?;
        let recorded = if options.record_intended {
            intended.copy_from_slice(&action);
            for (l, i) in intended.iter_mut().zip(demonstrator.intended()) {
                *l = i;
            }
            &intended
        } else {
            &action
        };
        episode
            .push(&obs.desired_goal, recorded, &step)
            .map_err(|source| DemoError::Episode {
                episode: index,
                source,
            })?;
        if let Some(frames) = scenes.as_mut() {
            frames.push(scene_frame(&env.scene()));
        }
        diverged |= step.info.diverged;
        let done = step.done();
        obs = step.obs;
        if done {
            break;
        }
    }
    Ok(Attempt {
        episode,
        seed,
        scenes,
        poor,
        diverged,
    })
}

/// Runs the scripted demonstrator on `n` seeded episodes of the task of `config` (Cartesian
/// actions), in parallel on a rayon pool of `threads` threads (0 = 1), one environment per
/// worker. Episode `i` is reset with [`episode_seed`]`(seed, i)`, so the result is the same
/// for any thread count. `progress`, if given, is called with the number of episodes finished
/// so far (from worker threads, in any order).
///
/// With [`DemoOptions::only_successful`] further episodes (indices `n`, `n + 1`, ...) are
/// run until `n` successes are collected, in batches; the first `n` successes in index order
/// are kept.
pub fn generate(
    config: &ArmEnvConfig,
    n: usize,
    seed: u64,
    options: &DemoOptions,
    threads: usize,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<Generated, DemoError> {
    let params = ScriptParams::from_config(config);
    generate_with(config, &params, n, seed, options, threads, progress)
}

/// [`generate`] with demonstrator parameters of the caller's choosing (other gains, or
/// geometry of another robot's fingers).
pub fn generate_with(
    config: &ArmEnvConfig,
    params: &ScriptParams,
    n: usize,
    seed: u64,
    options: &DemoOptions,
    threads: usize,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<Generated, DemoError> {
    let threads = threads.max(1);
    let pool = prepare(config, options, threads)?;
    let finished = AtomicUsize::new(0);
    let run_range = |range: std::ops::Range<usize>| -> Result<Vec<Attempt>, DemoError> {
        run_parallel(
            &pool,
            (config, params, options),
            range,
            |index| episode_seed(seed, index as u64),
            || {
                let done = finished.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(report) = progress {
                    report(done);
                }
            },
        )
    };

    let mut attempts: Vec<Attempt> = Vec::new();
    let mut kept: Vec<usize> = Vec::new();
    if !options.only_successful {
        attempts = run_range(0..n)?;
        kept = (0..n).collect();
    } else {
        let cap = n.saturating_mul(options.max_attempts_factor);
        while kept.len() < n && attempts.len() < cap {
            let missing = n - kept.len();
            let start = attempts.len();
            let end = (start + missing + missing / 4 + threads).min(cap);
            for attempt in run_range(start..end)? {
                if attempt.episode.success() && kept.len() < n {
                    kept.push(attempts.len());
                }
                attempts.push(attempt);
            }
        }
        if kept.len() < n {
            return Err(DemoError::TooFewSuccesses {
                wanted: n,
                found: kept.len(),
                attempted: attempts.len(),
            });
        }
    }

    let attempted = attempts.len();
    let successes = attempts.iter().filter(|a| a.episode.success()).count();
    let poor_episodes = attempts.iter().filter(|a| a.poor).count();
    let clean: Vec<&Attempt> = attempts.iter().filter(|a| !a.poor).collect();
    let clean_success_rate = ratio(
        clean.iter().filter(|a| a.episode.success()).count(),
        clean.len(),
    );
    let diverged = attempts.iter().filter(|a| a.diverged).count();
    let mut episodes = Vec::with_capacity(kept.len());
    let mut seeds = Vec::with_capacity(kept.len());
    let mut scenes = options.record_scene.then(Vec::new);
    let mut slots: Vec<Option<Attempt>> = attempts.into_iter().map(Some).collect();
    for &i in &kept {
        let attempt = slots[i].take().expect("each attempt is kept once");
        episodes.push(attempt.episode);
        seeds.push(attempt.seed);
        if let (Some(all), Some(frames)) = (scenes.as_mut(), attempt.scenes) {
            all.push(frames);
        }
    }
    let mean_length = mean(episodes.iter().map(|e| e.len() as f64));
    let mean_return = mean(episodes.iter().map(|e| e.episode_return() as f64));
    Ok(Generated {
        report: GenerateReport {
            episodes: episodes.len(),
            attempted,
            successes,
            success_rate: ratio(successes, attempted),
            poor_episodes,
            clean_success_rate,
            diverged,
            mean_length,
            mean_return,
        },
        episodes,
        seeds,
        scenes,
    })
}

/// The episodes the scripted demonstrator makes with `options` from each of `seeds` (an
/// episode's own seed, as [`Generated::seeds`] and demo files record it), with the actions
/// the environment *executed*, noise included, whatever [`DemoOptions::record_intended`] says:
/// the same states as the episodes of a file made with these options and seeds. A file that
/// records the intended actions cannot be replayed from its own actions; this gives what
/// replays it (resets to its states). In parallel on `threads` threads (0 = 1); the same
/// result for any thread count.
pub fn executed_episodes(
    config: &ArmEnvConfig,
    options: &DemoOptions,
    seeds: &[u64],
    threads: usize,
) -> Result<Vec<Episode>, DemoError> {
    let options = DemoOptions {
        record_intended: false,
        record_scene: false,
        ..options.clone()
    };
    let pool = prepare(config, &options, threads.max(1))?;
    let params = ScriptParams::from_config(config);
    let attempts = run_parallel(
        &pool,
        (config, &params, &options),
        0..seeds.len(),
        |i| seeds[i],
        || {},
    )?;
    Ok(attempts.into_iter().map(|a| a.episode).collect())
}

/// Checks `options` and `config` (Cartesian actions; one environment built up front, so a
/// bad config fails here with its own error) and builds the pool of `threads` threads.
fn prepare(
    config: &ArmEnvConfig,
    options: &DemoOptions,
    threads: usize,
) -> Result<rayon::ThreadPool, DemoError> {
    options.validate()?;
    if config.action_mode != ActionMode::Cartesian {
        return Err(DemoError::ActionMode {
            found: format!("{:?}", config.action_mode).to_lowercase(),
        });
    }
    drop(ArmEnv::new(config.clone())?);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| DemoError::ThreadPool { threads, source })
}

/// Runs episode `index` for every index of `indices` on `pool`, reset with `seed_of(index)`,
/// in index order, calling `on_done` after each: one environment per worker, built on its
/// first episode (a failure is the simulator's error, and the next episode tries again).
fn run_parallel(
    pool: &rayon::ThreadPool,
    (config, params, options): (&ArmEnvConfig, &ScriptParams, &DemoOptions),
    indices: std::ops::Range<usize>,
    seed_of: impl Fn(usize) -> u64 + Sync,
    on_done: impl Fn() + Sync,
) -> Result<Vec<Attempt>, DemoError> {
    pool.install(|| {
        indices
            .into_par_iter()
            .map_init(
                || None,
                |slot: &mut Option<ArmEnv>, index| {
                    let env = match slot {
                        Some(env) => env,
                        None => slot.insert(ArmEnv::new(config.clone())?),
                    };
                    let attempt = run_episode(env, params, options, index, seed_of(index))?;
                    on_done();
                    Ok(attempt)
                },
            )
            .collect()
    })
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, count) = values.fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
    if count == 0 { 0.0 } else { sum / count as f64 }
}
