//! Demo files: the metadata of generated demos and writing them through herd-record.

use std::path::Path;

use herd_record::{DemoMeta, DemoWriter, EpisodeKind, WriteReport, sha256_hex};
use herd_sim::{ArmEnvConfig, Task};

use crate::{DemoError, DemoOptions, Generated};

/// The metadata of a demo file generated from `config` with `seed` and `options`: task, robot
/// file and its SHA-256, action mode, seed, dimensions, step duration, and the generator
/// settings (`generator.demonstrator`, `generator.revision` from
/// [`crate::demonstrator_revision`], the [`DemoOptions`], `generator.n_blocks` for Stack, and
/// the run's `attempted` / `success_rate`).
pub fn demo_meta(
    config: &ArmEnvConfig,
    seed: u64,
    options: &DemoOptions,
    generated: &Generated,
) -> Result<DemoMeta, DemoError> {
    let points = if config.task == Task::Reach {
        1
    } else {
        config.object_count()
    };
    let observation_dim = config.observation_dim();
    let mut meta = arm_meta(
        config,
        [observation_dim, 3 * points, 4],
        EpisodeKind::Demo,
        seed,
    )?;
    let generator = &mut meta.generator;
    generator.insert("demonstrator".into(), "scripted".into());
    generator.insert(
        "revision".into(),
        crate::demonstrator_revision(config.task).to_string(),
    );
    for (key, value) in options.metadata() {
        generator.insert(key, value);
    }
    if config.task == Task::Stack {
        generator.insert("n_blocks".into(), config.n_blocks.to_string());
    }
    generator.insert("attempted".into(), generated.report.attempted.to_string());
    generator.insert(
        "success_rate".into(),
        generated.report.success_rate.to_string(),
    );
    Ok(meta)
}

/// The metadata every file of episodes of the arm environment `config` carries, demos and
/// recordings alike: task, `dims` (observation, goal and action lengths), `kind`, `seed`, the
/// robot file and its SHA-256, the action mode and the control period as the step duration.
/// Fails when the robot file cannot be read.
pub fn arm_meta(
    config: &ArmEnvConfig,
    dims: [usize; 3],
    kind: EpisodeKind,
    seed: u64,
) -> Result<DemoMeta, DemoError> {
    let [observation_dim, goal_dim, action_dim] = dims;
    let mut meta = DemoMeta::new(config.task.name(), observation_dim, goal_dim, action_dim);
    meta.kind = kind;
    let urdf = config.robot.urdf_source()?;
    meta.robot = urdf.label.display().to_string();
    meta.robot_sha256 = sha256_hex(urdf.text.as_bytes());
    meta.action_mode = config.action_mode.name().into();
    meta.seed = Some(seed);
    meta.step_duration_ns = (config.physics.control_period * 1e9).round() as u64;
    meta.env_config = config.recorded_json();
    Ok(meta)
}

/// Writes `generated` (made from `config` with `seed` and `options`) to the MCAP demo file
/// `path` through herd-record, with the scene channel when the episodes carry scenes.
/// Deterministic: the same inputs give the same bytes.
pub fn write_demo_file(
    path: &Path,
    config: &ArmEnvConfig,
    seed: u64,
    options: &DemoOptions,
    generated: &Generated,
) -> Result<WriteReport, DemoError> {
    write_generated(
        path,
        &demo_meta(config, seed, options, generated)?,
        generated,
    )
}

/// Writes `generated` to the MCAP file `path` under `meta` (e.g. [`demo_meta`] with another
/// [`EpisodeKind`]), with the scene channel when the episodes carry scenes.
pub fn write_generated(
    path: &Path,
    meta: &DemoMeta,
    generated: &Generated,
) -> Result<WriteReport, DemoError> {
    let mut writer = DemoWriter::create(path, meta)?;
    for (i, episode) in generated.episodes.iter().enumerate() {
        let scenes = generated.scenes.as_ref().map(|all| all[i].as_slice());
        writer.write_episode(episode, Some(generated.seeds[i]), scenes)?;
    }
    Ok(writer.finish()?)
}
