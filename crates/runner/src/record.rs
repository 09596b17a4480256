//! Recording episodes as MCAP files in herd-record's format (`docs/demo-format.md`):
//! `eval --record` for a learned policy, and demo files made by any [`Policy`] on any
//! environment of a config (the driving track's hand-coded driver gives Zuo et al.'s demos).
//!
//! [`generate_demos`] is the one entry of demo generation (`cargo xtask gen-demos`, and
//! `train` making a missing demo file): a [`DemoSource`] names the demonstrator, herd-demos'
//! scripted one for the arm tasks (generated there, in parallel) or a [`Policy`] run here.
//!
//! Every recorded episode starts from a seeded reset, so a file can be replayed exactly. For
//! the arm the episodes are replayed once more in a fresh environment to draw the
//! `foxglove.SceneUpdate` channel; the replay must reproduce every recorded observation bit
//! for bit, or the recording is refused (it would show something other than what was scored).

use std::path::Path;

use herd_core::{ActionSpace, EnvSpec, Episode, Policy};
use herd_record::{DemoMeta, DemoWriter, EpisodeKind, SceneFrame, WriteReport};

use crate::RunError;
use crate::config::EnvConfig;
use crate::envs::make_env;

/// File metadata for episodes of `env` (whose spec is `spec`): task, dimensions, robot file
/// and hash and action mode for the arm (herd-demos' [`herd_demos::arm_meta`]), the simulated
/// step duration.
pub fn recording_meta(
    env: &EnvConfig,
    spec: &EnvSpec,
    kind: EpisodeKind,
    seed: u64,
) -> Result<DemoMeta, RunError> {
    let dims = [spec.observation_dim, spec.goal_dim, spec.action.slice_len()];
    let mut meta = DemoMeta::new(&spec.name, dims[0], dims[1], dims[2]);
    match env {
        // The arm's metadata is herd-demos' (the same for generated demos and recordings).
        EnvConfig::Arm(arm) => {
            return Ok(herd_demos::arm_meta(arm, dims, kind, seed)?);
        }
        EnvConfig::Pendulum => meta.step_duration_ns = 50_000_000,
        EnvConfig::Driving { .. } => {
            meta.step_duration_ns = (herd_envs::DrivingConfig::default().dt * 1e9).round() as u64;
        }
        EnvConfig::BitFlip { .. } => {}
    }
    meta.kind = kind;
    meta.seed = Some(seed);
    meta.action_mode = match spec.action {
        ActionSpace::Continuous { .. } => "continuous".into(),
        ActionSpace::Discrete { .. } => "discrete".into(),
    };
    Ok(meta)
}

/// Writes `episodes` (episode `k` reset with `seeds[k]` in an environment of `env`) to `path`
/// (atomically: herd-record's writer renames its temporary file at the end). For the arm each
/// state also gets its scene, drawn by replaying the episode in one fresh arm; a replay that
/// departs from the recording is an error.
pub fn write_episodes(
    path: &Path,
    env: &EnvConfig,
    meta: &DemoMeta,
    episodes: &[Episode],
    seeds: &[u64],
) -> Result<WriteReport, RunError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| RunError::Io {
            path: path.to_path_buf(),
            action: "creating its directory",
            source,
        })?;
    }
    // One arm for every replay: a seeded reset fully determines the episode's start.
    let mut arm = match env {
        EnvConfig::Arm(config) => {
            Some(
                herd_sim::ArmEnv::new(config.clone()).map_err(|e| RunError::EnvBuild {
                    env: format!("arm {}", config.task),
                    source: e.into(),
                })?,
            )
        }
        _ => None,
    };
    let mut writer = DemoWriter::create(path, meta)?;
    for (k, (episode, &seed)) in episodes.iter().zip(seeds).enumerate() {
        let scenes = match &mut arm {
            Some(arm) => Some(replay_scenes(arm, episode, seed, k)?),
            None => None,
        };
        writer.write_episode(episode, Some(seed), scenes.as_deref())?;
    }
    Ok(writer.finish()?)
}

/// The scene of every state of `episode`, replayed from `seed` in `env`.
fn replay_scenes(
    env: &mut herd_sim::ArmEnv,
    episode: &Episode,
    seed: u64,
    k: usize,
) -> Result<Vec<SceneFrame>, RunError> {
    use herd_core::Env;
    let diverged = |t: usize| {
        RunError::Env(format!(
            "episode {k} (seed {seed}) does not replay: the observation after {t} steps differs from the recording"
        ))
    };
    let first = env.reset(Some(seed));
    if first.observation != episode.observation(0) {
        return Err(diverged(0));
    }
    let mut scenes = Vec::with_capacity(episode.len() + 1);
    scenes.push(herd_demos::scene_frame(&env.scene()));
    for (t, action) in episode.actions.chunks_exact(episode.action_dim).enumerate() {
        let step = env.step(action);
        if step.obs.observation != episode.observation(t + 1) {
            return Err(diverged(t + 1));
        }
        scenes.push(herd_demos::scene_frame(&env.scene()));
    }
    Ok(scenes)
}

/// Runs `n` episodes of `policy` in environments of `env` (episode `k` reset with
/// [`herd_demos::episode_seed`]`(seed, k)`), keeping only successful ones if asked. Returns the kept
/// episodes, their seeds and the success rate over all `n`.
pub fn policy_episodes(
    env: &EnvConfig,
    policy: &mut dyn Policy,
    n: usize,
    seed: u64,
    only_successful: bool,
) -> Result<(Vec<Episode>, Vec<u64>, f64), RunError> {
    let mut environment = make_env(env, seed)?;
    let spec = environment.spec().clone();
    let mut action = vec![0.0f32; spec.action.slice_len()];
    let (mut episodes, mut seeds, mut successes) = (Vec::new(), Vec::new(), 0usize);
    for k in 0..n {
        let reset_seed = herd_demos::episode_seed(seed, k as u64);
        let mut obs = environment.reset(Some(reset_seed));
        policy.reset();
        let episode_err = |source| RunError::Episode {
            env: spec.name.clone(),
            source,
        };
        let mut episode = Episode::start(&spec, &obs).map_err(episode_err)?;
        loop {
            policy.act(&obs, &mut action);
            let step = environment.step(&action);
            if let Some(i) = step.obs.first_non_finite() {
                return Err(RunError::Env(format!(
                    "`{}` step returned a non-finite observation value at index {i} (episode {k})",
                    spec.name
                )));
            }
            episode
                .push(&obs.desired_goal, &action, &step)
                .map_err(episode_err)?;
            let done = step.done();
            obs = step.obs;
            if done {
                break;
            }
        }
        let success = episode.success();
        successes += success as usize;
        if success || !only_successful {
            episodes.push(episode);
            seeds.push(reset_seed);
        }
    }
    Ok((episodes, seeds, successes as f64 / n.max(1) as f64))
}

/// Which demonstrator a demo file comes from.
#[derive(Debug, Clone, PartialEq)]
// One value per generation: the arm variant's size costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
pub enum DemoSource {
    /// herd-demos' scripted demonstrator in an arm environment.
    Scripted(herd_sim::ArmEnvConfig),
    /// The driving track's hand-coded driver ([`herd_envs::HandCodedDriver`], default track),
    /// `max_steps` per episode.
    Driver {
        /// Episode length, steps.
        max_steps: usize,
    },
}

impl DemoSource {
    /// The demonstrator `gen-demos --task` names: `driving` (episodes of `driving_steps`), or
    /// an arm task with its default environment (herd-sim's bundled robot; Stack with 2
    /// blocks).
    pub fn by_name(task: &str, driving_steps: usize) -> Result<Self, RunError> {
        if task == "driving" {
            return Ok(DemoSource::Driver {
                max_steps: driving_steps,
            });
        }
        let task = herd_demos::parse_task(task)?;
        Ok(DemoSource::Scripted(herd_sim::ArmEnvConfig::for_task(task)))
    }

    /// The demonstrator of a run's environment (the arm's with the config's own settings);
    /// `None` for an environment without one.
    pub fn for_env(env: &EnvConfig) -> Option<Self> {
        match env {
            EnvConfig::Arm(arm) => Some(DemoSource::Scripted(arm.clone())),
            EnvConfig::Driving { max_steps } => Some(DemoSource::Driver {
                max_steps: *max_steps,
            }),
            EnvConfig::Pendulum | EnvConfig::BitFlip { .. } => None,
        }
    }

    /// Whether the demonstrator takes `DemoOptions`' spoiling options (action noise,
    /// waypoint jitter, poor episodes); the driver takes only `only_successful`.
    pub fn takes_spoiling(&self) -> bool {
        matches!(self, DemoSource::Scripted(_))
    }
}

/// Generates `n` demos of `source` with `seed` and writes them to `out` (atomically); the
/// scripted demonstrator runs on `threads` threads with `options` and, if asked, a progress
/// bar, the driver on one thread with `options.only_successful` (its other options must be
/// off). Deterministic for a seed, whatever the thread count.
pub fn generate_demos(
    source: &DemoSource,
    n: usize,
    out: &Path,
    seed: u64,
    threads: usize,
    options: &herd_demos::DemoOptions,
    show_progress: bool,
) -> Result<herd_demos::GenDemosSummary, RunError> {
    match source {
        DemoSource::Scripted(arm) => Ok(herd_demos::gen_demos_with_config(
            arm,
            n,
            out,
            seed,
            threads,
            options.clone(),
            show_progress,
        )?),
        DemoSource::Driver { max_steps } => {
            let spoiled = [
                ("action_noise", options.action_noise),
                ("waypoint_jitter", options.waypoint_jitter),
                ("grasp_jitter", options.grasp_jitter),
                ("poor_fraction", options.poor_fraction),
            ];
            // record_intended needs action_noise, which the driver does not take.
            options.validate()?;
            if let Some(&(field, value)) = spoiled.iter().find(|(_, v)| *v != 0.0) {
                return Err(herd_demos::DemoError::Option {
                    field,
                    expected: "0 for the driving track's driver (an arm task option)",
                    found: value.to_string(),
                }
                .into());
            }
            gen_driving_demos(n, *max_steps, out, seed, options.only_successful)
        }
    }
}

/// `cargo xtask gen-demos --task driving`: `n` episodes of the driving track's hand-coded
/// driver ([`herd_envs::HandCodedDriver`], default track, `max_steps` per episode), written as
/// a demo file for Zuo et al.'s experiment. Deterministic for a seed.
pub fn gen_driving_demos(
    n: usize,
    max_steps: usize,
    out: &Path,
    seed: u64,
    only_successful: bool,
) -> Result<herd_demos::GenDemosSummary, RunError> {
    let start = std::time::Instant::now();
    let env = EnvConfig::Driving { max_steps };
    let spec = make_env(&env, seed)?.spec().clone();
    let mut driver = herd_envs::HandCodedDriver::new(&herd_envs::DrivingConfig {
        max_steps,
        ..herd_envs::DrivingConfig::default()
    });
    let (episodes, seeds, success_rate) =
        policy_episodes(&env, &mut driver, n, seed, only_successful)?;
    let mut meta = recording_meta(&env, &spec, EpisodeKind::Demo, seed)?;
    meta.generator
        .insert("demonstrator".into(), "hand_coded_driver".into());
    meta.generator
        .insert("max_steps".into(), max_steps.to_string());
    meta.generator
        .insert("success_rate".into(), success_rate.to_string());
    let report = write_episodes(out, &env, &meta, &episodes, &seeds)?;
    let count = episodes.len().max(1) as f64;
    Ok(herd_demos::GenDemosSummary {
        task: spec.name.clone(),
        file: out.to_path_buf(),
        episodes: episodes.len(),
        attempted: n,
        success_rate,
        mean_length: episodes.iter().map(|e| e.len() as f64).sum::<f64>() / count,
        mean_return: episodes
            .iter()
            .map(|e| e.episode_return() as f64)
            .sum::<f64>()
            / count,
        bytes: report.bytes,
        seed,
        threads: 1,
        wall_s: start.elapsed().as_secs_f64(),
    })
}
