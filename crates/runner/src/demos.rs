//! Demonstrations in a run: loading and validating the demo file against the environment,
//! the demo buffer (Nair et al.'s `R_D`), and the starts of resets to demo states.

use std::path::Path;

use herd_buffers::{ReplayBuffer, demo_buffer_from};
use herd_core::{EnvSpec, Episode};
use herd_record::{Expect, ReadMode};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::RunError;
use crate::config::{DemoSettings, EnvConfig};
use crate::rollout::Start;

/// Demo episodes of a run and their buffer.
pub struct Demos {
    /// The demonstration episodes, as read from the file.
    pub episodes: Vec<Episode>,
    /// Generator seed of each episode, where the file has one (needed for resets).
    pub seeds: Vec<Option<u64>>,
    /// The same episodes in a replay buffer, for batches.
    pub buffer: ReplayBuffer,
    /// The actions a reset replays from each episode's seed, where they are not the file's:
    /// a file that records the demonstrator's intended actions (`generator.record_intended`)
    /// holds states its own actions do not lead to, and these are the executed ones,
    /// regenerated at load with the config's `[demos.generator]` and checked against the
    /// file's states. `None`: a reset replays the file's actions.
    pub reset_actions: Option<Vec<Vec<f32>>>,
}

/// The action-mode name a demo file must carry for this environment.
pub fn action_mode_name(env: &EnvConfig) -> Option<String> {
    match env {
        EnvConfig::Arm(arm) => Some(arm.action_mode.name().to_string()),
        _ => None,
    }
}

/// Refuses a demo file recorded with another robot than the environment's: its
/// `robot_sha256` (the SHA-256 of the robot file's bytes it was recorded with) must be the
/// hash of the environment's robot file. A file without a hash (e.g. recorded for an
/// environment without a robot) is not checked.
pub fn check_robot(
    path: &Path,
    meta: &herd_record::DemoMeta,
    env: &EnvConfig,
) -> Result<(), RunError> {
    let EnvConfig::Arm(arm) = env else {
        return Ok(());
    };
    if meta.robot_sha256.is_empty() {
        return Ok(());
    }
    let robot = arm
        .robot
        .urdf_source()
        .map_err(|e| RunError::ConfigSource {
            file: path.to_path_buf(),
            context: "checking the demos' robot: ".into(),
            source: Box::new(e),
        })?;
    let hash = herd_record::sha256_hex(robot.text.as_bytes());
    if hash == meta.robot_sha256 {
        return Ok(());
    }
    Err(RunError::Config {
        file: path.to_path_buf(),
        message: format!(
            "the demos were recorded with robot `{}` of sha256 {}, but this run's robot `{}` has sha256 {hash}: \
             regenerate the demos with this robot (`cargo xtask gen-demos`)",
            meta.robot,
            meta.robot_sha256,
            robot.label.display()
        ),
    })
}

/// The dotted keys (and both values) where two JSON objects differ.
fn differences(
    prefix: &str,
    a: &serde_json::Map<String, serde_json::Value>,
    b: &serde_json::Map<String, serde_json::Value>,
    out: &mut Vec<String>,
) {
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for key in keys {
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match (a.get(key), b.get(key)) {
            (Some(serde_json::Value::Object(x)), Some(serde_json::Value::Object(y))) => {
                differences(&name, x, y, out)
            }
            (x, y) if x == y => {}
            (x, y) => {
                let show = |v: Option<&serde_json::Value>| {
                    v.map_or("(absent)".to_string(), |v| v.to_string())
                };
                out.push(format!(
                    "{name} = {} in the demos, {} in this run",
                    show(x),
                    show(y)
                ));
            }
        }
    }
}

/// Refuses a demo file recorded with other environment settings than the run's (the
/// controller, the physics, the objects: herd-sim's [`herd_sim::ArmEnvConfig::recorded`]),
/// naming the settings that differ: its actions would not lead to the states it records, and
/// resets replaying them would start elsewhere. A file that does not record its settings
/// (written before herd did, or by another tool) is not checked.
pub fn check_env_config(
    path: &Path,
    meta: &herd_record::DemoMeta,
    env: &EnvConfig,
) -> Result<(), RunError> {
    let EnvConfig::Arm(arm) = env else {
        return Ok(());
    };
    if meta.env_config.is_empty() {
        return Ok(());
    }
    let refuse = |message: String| RunError::Config {
        file: path.to_path_buf(),
        message,
    };
    let recorded: herd_sim::ArmEnvConfig = serde_json::from_str(&meta.env_config).map_err(|e| {
        refuse(format!(
            "the demos' environment settings (metadata `env_config`) do not read as this version's arm config ({e}): \
             regenerate the demos (`cargo xtask gen-demos`)"
        ))
    })?;
    let recorded = recorded.recorded();
    let ours = arm.recorded();
    if recorded == ours {
        return Ok(());
    }
    let as_table = |c: &herd_sim::ArmEnvConfig| match serde_json::to_value(c) {
        Ok(serde_json::Value::Object(map)) => map,
        _ => serde_json::Map::new(),
    };
    let mut diff = Vec::new();
    differences("", &as_table(&recorded), &as_table(&ours), &mut diff);
    if diff.is_empty() {
        diff.push("(settings that differ only below the file's precision)".into());
    }
    Err(refuse(format!(
        "the demos were recorded with other environment settings than this run's: {}; \
         regenerate the demos with this run's settings (a missing demo file a config names is \
         generated first) or run with the demos' settings",
        diff.join("; ")
    )))
}

/// Refuses a demo file whose recorded demonstrator settings (`generator.<key>` metadata, as
/// herd-demos' `DemoOptions::metadata` writes them; a key the file lacks counts as its
/// default, as in files from before that setting) differ from the config's
/// `[demos.generator]`, naming the first that differs; and a file made by herd's scripted
/// demonstrator (`generator.demonstrator = scripted`) at another revision than this build's
/// (`generator.revision`, absent in files made before revisions were recorded: 0; herd-demos'
/// `demonstrator_revision`), which holds other demonstrations than this build makes with the
/// same settings.
pub fn check_generator(
    path: &Path,
    meta: &herd_record::DemoMeta,
    generator: &crate::config::DemoGenerator,
) -> Result<(), RunError> {
    let scripted = meta
        .generator
        .get("demonstrator")
        .is_some_and(|d| d == "scripted");
    if let (true, Ok(task)) = (scripted, meta.task.parse::<herd_sim::Task>()) {
        let ours = herd_demos::demonstrator_revision(task);
        let value = meta.generator.get("revision").map(String::as_str);
        let recorded = herd_demos::recorded_revision(value);
        if recorded != Some(ours) {
            let found = match (value, recorded) {
                (None, _) => "no `generator.revision` (made before herd recorded the \
                              demonstrator's revision, so by an earlier script)"
                    .to_string(),
                (Some(v), None) => {
                    format!("`generator.revision` = {v:?}, which is not a revision number")
                }
                (Some(v), Some(_)) => format!("`generator.revision` = {v}"),
            };
            return Err(RunError::Config {
                file: path.to_path_buf(),
                message: format!(
                    "the demos have {found}, this build's scripted demonstrator for `{task}` is \
                     revision {ours} (docs/demo-format.md lists what each revision changed): \
                     regenerate them (remove the file and `train` makes it, or `cargo xtask \
                     gen-demos --overwrite …`) or drop [demos.generator] from the config to use \
                     the file as it is"
                ),
            });
        }
    }
    let defaults = herd_demos::DemoOptions::default().metadata();
    for ((key, wanted), (_, default)) in generator.options().metadata().into_iter().zip(defaults) {
        let recorded = meta.generator.get(&key).unwrap_or(&default);
        let same = *recorded == wanted
            || matches!(
                (recorded.parse::<f32>(), wanted.parse::<f32>()),
                (Ok(a), Ok(b)) if a == b
            );
        if !same {
            return Err(RunError::Config {
                file: path.to_path_buf(),
                message: format!(
                    "the demos were generated with `generator.{key}` = {recorded}, the config's \
                     [demos.generator] {key} = {wanted}: regenerate them with the config's \
                     settings (`cargo xtask gen-demos --{} …`, or remove the file and `train` \
                     makes it) or fix the config",
                    key.replace('_', "-")
                ),
            });
        }
    }
    Ok(())
}

/// The executed actions of the demos of `path`, a scripted file that records the intended
/// ones (`generator.record_intended`): the demonstrator is run again from each episode's seed
/// with the config's `[demos.generator]` (which `check_generator` has found equal to the
/// file's), on `threads` threads, and every regenerated episode must pass through the file's
/// states bit for bit.
fn executed_actions(
    path: &Path,
    settings: &DemoSettings,
    env: &EnvConfig,
    episodes: &[Episode],
    seeds: &[Option<u64>],
    threads: usize,
) -> Result<Vec<Vec<f32>>, RunError> {
    let fail = |message: String| RunError::Config {
        file: path.to_path_buf(),
        message,
    };
    let (Some(generator), EnvConfig::Arm(arm)) = (&settings.generator, env) else {
        return Err(fail(
            "the file records the demonstrator's intended actions (`generator.record_intended` \
             = true), which do not lead to its states, so resets to them (`demos.reset_fraction` \
             > 0) regenerate the executed ones: give the settings it was made with as \
             [demos.generator]"
                .into(),
        ));
    };
    let seeds: Vec<u64> = seeds
        .iter()
        .map(|s| s.expect("checked before: every episode has its seed"))
        .collect();
    eprintln!(
        "{}: records intended actions; regenerating the executed actions of {} demos for the \
         resets to demo states",
        path.display(),
        seeds.len()
    );
    let regenerated = herd_demos::executed_episodes(arm, &generator.options(), &seeds, threads)?;
    for (i, (file, made)) in episodes.iter().zip(&regenerated).enumerate() {
        if file.observations != made.observations {
            return Err(fail(format!(
                "episode {i}: the demonstrator run again from its seed {} with \
                 [demos.generator] does not pass through the file's states (another build's \
                 simulation or settings), so resets to them are not available",
                seeds[i]
            )));
        }
    }
    Ok(regenerated.into_iter().map(|e| e.actions).collect())
}

impl Demos {
    /// Loads `settings.file`, refusing a file made for another task, action mode, dimensions
    /// or robot before any training starts. What it regenerates (see
    /// [`Demos::reset_actions`]) runs on one thread; [`Demos::load_on`] takes a count.
    pub fn load(
        settings: &DemoSettings,
        env: &EnvConfig,
        spec: &EnvSpec,
    ) -> Result<Self, RunError> {
        Demos::load_on(settings, env, spec, 1)
    }

    /// [`Demos::load`], regenerating the executed actions of an intended-action file (for
    /// resets) on `threads` threads (0 = 1), e.g. a run's `[training] threads`; the result does
    /// not depend on the count.
    pub fn load_on(
        settings: &DemoSettings,
        env: &EnvConfig,
        spec: &EnvSpec,
        threads: usize,
    ) -> Result<Self, RunError> {
        let path: &Path = &settings.file;
        // herd-record's errors name the file already.
        let mut intended = false;
        let (mut episodes, mut seeds) = if path.extension().is_some_and(|e| e == "npz") {
            let episodes = herd_record::import_npz(path)?;
            let n = episodes.len();
            (episodes, vec![None; n])
        } else {
            let mut expect = Expect::from_spec(spec, "");
            expect.action_mode = action_mode_name(env);
            let file = herd_record::read_demo_file(path, &expect, ReadMode::Strict)?;
            check_robot(path, &file.meta, env)?;
            check_env_config(path, &file.meta, env)?;
            if let Some(generator) = &settings.generator {
                check_generator(path, &file.meta, generator)?;
            }
            intended = file
                .meta
                .generator
                .get("record_intended")
                .is_some_and(|v| v == "true");
            (file.episodes, file.seeds)
        };
        for (i, e) in episodes.iter().enumerate() {
            let dims = [
                ("observation_dim", spec.observation_dim, e.observation_dim),
                ("goal_dim", spec.goal_dim, e.goal_dim),
                ("action_dim", spec.action.slice_len(), e.action_dim),
            ];
            for (what, expected, found) in dims {
                if expected != found {
                    return Err(RunError::Config {
                        file: path.to_path_buf(),
                        message: format!(
                            "episode {i}: {what} is {found}, the environment `{}` has {expected}",
                            spec.name
                        ),
                    });
                }
            }
        }
        if let Some(n) = settings.n_demos {
            if n > episodes.len() {
                return Err(RunError::Config {
                    file: path.to_path_buf(),
                    message: format!(
                        "demos.n_demos = {n}, but the file holds {} episodes",
                        episodes.len()
                    ),
                });
            }
            episodes.truncate(n);
            seeds.truncate(n);
        }
        if episodes.is_empty() {
            return Err(RunError::Config {
                file: path.to_path_buf(),
                message: "the demo file holds no episode".into(),
            });
        }
        if settings.reset_fraction > 0.0 && seeds.iter().any(Option::is_none) {
            return Err(RunError::Config {
                file: path.to_path_buf(),
                message: "demos.reset_fraction > 0 needs the generator seed of every episode (MCAP files from `cargo xtask gen-demos`)".into(),
            });
        }
        let reset_actions = if intended && settings.reset_fraction > 0.0 {
            Some(executed_actions(
                path, settings, env, &episodes, &seeds, threads,
            )?)
        } else {
            None
        };
        for e in &mut episodes {
            e.is_demo = true;
        }
        let buffer = demo_buffer_from(episodes.clone())?;
        Ok(Demos {
            episodes,
            seeds,
            buffer,
            reset_actions,
        })
    }

    /// The actions that lead from episode `i`'s seeded reset through its states: the file's,
    /// or the executed ones of [`Demos::reset_actions`].
    pub fn replay_actions(&self, i: usize) -> &[f32] {
        match &self.reset_actions {
            Some(all) => &all[i],
            None => &self.episodes[i].actions,
        }
    }

    /// A start for one training episode: a demo state with probability `fraction`, else fresh.
    ///
    /// A demo start replays demo `i` from its seed for `t` steps (`t` uniform in `0..T`) and
    /// sets that demo's final achieved goal as the goal.
    /// `window` (`demos.reset_window`) narrows `t` to `[lo · T, hi · T)`, at least one step.
    pub fn draw_start(&self, fraction: f32, window: [f32; 2], rng: &mut ChaCha8Rng) -> Start {
        if fraction <= 0.0 || rng.random::<f32>() >= fraction {
            return Start::Fresh;
        }
        let i = rng.random_range(0..self.episodes.len());
        let e = &self.episodes[i];
        let len = e.len();
        if len == 0 {
            return Start::Fresh;
        }
        let first = ((window[0] as f64 * len as f64).floor() as usize).min(len - 1);
        let end = ((window[1] as f64 * len as f64).ceil() as usize).clamp(first + 1, len);
        let t = rng.random_range(first..end);
        Start::Demo {
            seed: self.seeds[i].expect("checked at load"),
            actions: self.replay_actions(i)[..t * e.action_dim].to_vec(),
            goal: e.achieved_goal(e.len()).to_vec(),
        }
    }
}
