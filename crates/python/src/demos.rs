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

/// The metadata of demos for `options`' environment: task, dimensions, robot file and its
/// hash (arm tasks), step duration.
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
    if env.can_render() {
        let robot = herd_sim::RobotConfig {
            urdf: options.urdf.clone(),
            ..Default::default()
        }
        .urdf_source()?;
        meta.robot_sha256 = herd_record::sha256_hex(robot.text.as_bytes());
        meta.robot = robot.label.display().to_string();
        if spec.name == "stack" {
            meta.generator
                .insert("n_blocks".into(), options.n_blocks.unwrap_or(2).to_string());
        }
    } else {
        meta.action_mode = spec.name.clone();
    }
    Ok(meta)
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
/// refused unless `overwrite`.
pub fn save(
    path: &Path,
    options: &EnvOptions,
    episodes: &[Episode],
    seeds: Option<&[u64]>,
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
        let (_, episodes) =
            from_reference_npz(&data.join("reference_pick_place.npz"), &options).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("d.mcap");
        save(&out, &options, &episodes, None, false).unwrap();
        let file = load(&out).unwrap();
        assert_eq!(file.episodes, episodes);
        assert_eq!(file.meta.task, "pick_place");
        let err = save(&out, &options, &episodes, None, false).unwrap_err();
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
}
