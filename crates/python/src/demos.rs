//! Demo files for Python: herd's MCAP files in and out, the reference's `.npz` in.

use std::path::Path;

use herd_core::Episode;
use herd_record::{
    DemoFile, DemoMeta, DemoWriter, EpisodeKind, Expect, ReadMode, WriteReport, read_demo_file,
};

use crate::{EnvError, EnvOptions, HerdEnv};

/// Reads a demo or recording file strictly.
pub fn load(path: &Path) -> Result<DemoFile, EnvError> {
    Ok(read_demo_file(path, &Expect::default(), ReadMode::Strict)?)
}

/// The metadata of demos for `options`' environment: task, dimensions, and for the arm tasks
/// the robot file and its hash, the action mode, the step duration and the environment
/// settings (`env_config`, as herd's own files record them, so that a run refuses the demos
/// under other settings).
pub fn meta_for(options: &EnvOptions) -> Result<DemoMeta, EnvError> {
    let env = HerdEnv::new(options)?;
    let spec = env.spec();
    let mut meta = DemoMeta::new(
        &spec.name,
        spec.observation_dim,
        spec.goal_dim,
        spec.action.slice_len(),
    );
    meta.kind = EpisodeKind::Demo;
    match options.arm_config()? {
        Some(config) => {
            let robot = config.robot.urdf_source()?;
            meta.robot_sha256 = herd_record::sha256_hex(robot.text.as_bytes());
            meta.robot = robot.label.display().to_string();
            meta.action_mode = config.action_mode.name().into();
            meta.step_duration_ns = (config.physics.control_period * 1e9).round() as u64;
            meta.env_config = config.recorded_json();
            if spec.name == "stack" {
                meta.generator
                    .insert("n_blocks".into(), config.n_blocks.to_string());
            }
        }
        None => meta.action_mode = spec.name.clone(),
    }
    Ok(meta)
}

/// Replaces the `env_config` of `meta` (the one of `options`' environment) by the one the
/// episodes came with: `Some("")` for episodes that record none (imported from the reference,
/// or read from a file written before herd recorded it), or the settings of a herd file they
/// were read from, which must read as an arm config of the same task.
fn keep_env_config(path: &Path, meta: &mut DemoMeta, given: Option<&str>) -> Result<(), EnvError> {
    let Some(given) = given else {
        return Ok(());
    };
    if given.is_empty() {
        meta.env_config.clear();
        return Ok(());
    }
    let refuse = |detail: String| EnvError::Demos {
        path: path.to_path_buf(),
        detail: format!("meta `env_config`: {detail}"),
    };
    if meta.env_config.is_empty() {
        return Err(refuse(format!(
            "task `{}` has no arm settings to record",
            meta.task
        )));
    }
    let config: herd_sim::ArmEnvConfig = serde_json::from_str(given)
        .map_err(|e| refuse(format!("does not read as an arm config ({e})")))?;
    if config.task.name() != meta.task {
        return Err(refuse(format!(
            "records task `{}`, the demos are for `{}`",
            config.task.name(),
            meta.task
        )));
    }
    meta.env_config = config.recorded_json();
    Ok(())
}

fn check_dims(path: &Path, meta: &DemoMeta, episodes: &[Episode]) -> Result<(), EnvError> {
    for (e, episode) in episodes.iter().enumerate() {
        episode.validate().map_err(|err| EnvError::Demos {
            path: path.to_path_buf(),
            detail: format!("episode {e}: {err}"),
        })?;
        let found = (
            episode.observation_dim,
            episode.goal_dim,
            episode.action_dim,
        );
        let expected = (meta.observation_dim, meta.goal_dim, meta.action_dim);
        if found != expected {
            return Err(EnvError::Demos {
                path: path.to_path_buf(),
                detail: format!(
                    "episode {e}: (observation_dim, goal_dim, action_dim) = {found:?}, task `{}` needs {expected:?}",
                    meta.task
                ),
            });
        }
    }
    Ok(())
}

/// Writes `episodes` as an MCAP demo file for `options`' task; an existing `path` is
/// refused unless `overwrite`. The file records the environment settings of `options`
/// (episodes recorded in herd's Python environments) unless `env_config` gives the ones the
/// episodes came with (see [`meta_for`]; `Some("")` records none).
pub fn save(
    path: &Path,
    options: &EnvOptions,
    episodes: &[Episode],
    seeds: Option<&[u64]>,
    env_config: Option<&str>,
    overwrite: bool,
) -> Result<WriteReport, EnvError> {
    if path.exists() && !overwrite {
        return Err(EnvError::Demos {
            path: path.to_path_buf(),
            detail: "exists; pass overwrite=True to replace it".into(),
        });
    }
    if let Some(seeds) = seeds
        && seeds.len() != episodes.len()
    {
        return Err(EnvError::Demos {
            path: path.to_path_buf(),
            detail: format!("{} seeds for {} episodes", seeds.len(), episodes.len()),
        });
    }
    let mut meta = meta_for(options)?;
    keep_env_config(path, &mut meta, env_config)?;
    meta.generator
        .insert("demonstrator".into(), "python".into());
    check_dims(path, &meta, episodes)?;
    let mut writer = DemoWriter::create(path, &meta)?;
    for (i, episode) in episodes.iter().enumerate() {
        writer.write_episode(episode, seeds.map(|s| s[i]), None)?;
    }
    Ok(writer.finish()?)
}

/// Reads a reference `.npz` file (either layout) for `options`' task and checks its
/// dimensions against the task.
pub fn from_reference_npz(
    path: &Path,
    options: &EnvOptions,
) -> Result<(DemoMeta, Vec<Episode>), EnvError> {
    let episodes = herd_record::import_npz(path)?;
    let mut meta = meta_for(options)?;
    // Recorded by the reference's simulator, not under herd's settings.
    meta.env_config.clear();
    meta.generator
        .insert("demonstrator".into(), "import-npz".into());
    meta.generator
        .insert("source".into(), path.display().to_string());
    check_dims(path, &meta, &episodes)?;
    Ok((meta, episodes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_npz_saves_and_loads_back_equal() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../record/tests/data");
        let options = EnvOptions {
            task: "pick_place".into(),
            ..EnvOptions::default()
        };
        let (meta, episodes) =
            from_reference_npz(&data.join("reference_pick_place.npz"), &options).unwrap();
        assert_eq!(
            meta.env_config, "",
            "imported demos record no herd settings"
        );
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("d.mcap");
        save(
            &out,
            &options,
            &episodes,
            None,
            Some(&meta.env_config),
            false,
        )
        .unwrap();
        let file = load(&out).unwrap();
        assert_eq!(file.episodes, episodes);
        assert_eq!(file.meta.task, "pick_place");
        assert_eq!(file.meta.env_config, "");
        let err = save(&out, &options, &episodes, None, None, false).unwrap_err();
        assert!(err.to_string().contains("overwrite"), "{err}");
        let reach = EnvOptions {
            task: "reach".into(),
            ..EnvOptions::default()
        };
        let err = from_reference_npz(&data.join("reference_pick_place.npz"), &reach).unwrap_err();
        assert!(
            err.to_string().contains("reference_pick_place.npz"),
            "{err}"
        );
    }

    fn stack_episode(options: &EnvOptions) -> Episode {
        let mut env = HerdEnv::new(options).unwrap();
        let spec = env.spec().clone();
        let mut obs = env.reset(Some(3));
        let mut episode = Episode::start(&spec, &obs).unwrap();
        let action = vec![0.0; spec.action.slice_len()];
        for _ in 0..3 {
            let step = env.step(&action).unwrap();
            episode.push(&obs.desired_goal, &action, &step).unwrap();
            obs = step.obs;
        }
        episode.is_demo = true;
        episode
    }

    #[test]
    fn saved_arm_demos_record_the_settings_herd_files_record() {
        let options = EnvOptions {
            task: "stack".into(),
            n_blocks: Some(3),
            ..EnvOptions::default()
        };
        let episodes = vec![stack_episode(&options)];
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("s.mcap");
        save(&out, &options, &episodes, None, None, false).unwrap();
        let file = load(&out).unwrap();
        let mut config = herd_sim::ArmEnvConfig::for_task(herd_sim::Task::Stack);
        config.n_blocks = 3;
        // What `cargo xtask gen-demos --task stack --n-blocks 3` records.
        assert_eq!(file.meta.env_config, config.recorded_json());
        assert_eq!(file.meta.action_mode, "cartesian");
        assert_eq!(file.meta.generator["n_blocks"], "3");
        assert!(file.meta.step_duration_ns > 0);

        // Read back and saved again, the file keeps the settings it came with (here another
        // control period), not the defaults of the options.
        let mut other = config.clone();
        other.physics.control_period *= 2.0;
        let again = dir.path().join("again.mcap");
        let json = other.recorded_json();
        save(&again, &options, &episodes, None, Some(&json), false).unwrap();
        assert_eq!(load(&again).unwrap().meta.env_config, json);

        // Settings that do not read, or that belong to another task, are refused naming the
        // field and the file.
        let bad = dir.path().join("bad.mcap");
        let err = save(
            &bad,
            &options,
            &episodes,
            None,
            Some("{\"task\": 7}"),
            false,
        )
        .unwrap_err();
        let message = err.to_string();
        assert!(
            message.contains("bad.mcap") && message.contains("env_config"),
            "{message}"
        );
        let push = herd_sim::ArmEnvConfig::for_task(herd_sim::Task::Push).recorded_json();
        let err = save(&bad, &options, &episodes, None, Some(&push), false).unwrap_err();
        assert!(err.to_string().contains("`push`"), "{err}");
        assert!(!bad.exists());
        // Tasks without the arm record no settings.
        let flip = EnvOptions {
            task: "bit_flip".into(),
            n: Some(4),
            ..EnvOptions::default()
        };
        assert_eq!(meta_for(&flip).unwrap().env_config, "");
        let err = keep_env_config(&bad, &mut meta_for(&flip).unwrap(), Some(&push)).unwrap_err();
        assert!(err.to_string().contains("env_config"), "{err}");
    }
}
