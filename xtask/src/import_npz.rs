//! `cargo xtask import-npz`: a reference `.npz` demo file (either layout, see
//! `docs/demo-format.md`) into an MCAP demo file for one arm task.

use std::path::PathBuf;

use anyhow::{Context, Result, bail, ensure};
use clap::Args;
use herd_core::Env;
use herd_record::{DemoMeta, DemoWriter, EpisodeKind};
use herd_sim::{ArmEnv, ArmEnvConfig};

/// Arguments of `cargo xtask import-npz`.
#[derive(Args)]
pub struct ImportNpzArgs {
    /// The `.npz` file: the reference's own layout (`acs`, `obs`, `info` with per-step dicts)
    /// or the stacked numeric one.
    input: PathBuf,
    /// The arm task the demos are for: `reach`, `push`, `slide`, `pick_place` or `stack`.
    #[arg(long)]
    task: String,
    /// Number of blocks, for `--task stack`.
    #[arg(long, default_value_t = 2)]
    n_blocks: usize,
    /// The MCAP demo file to write.
    #[arg(long)]
    out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    overwrite: bool,
    #[arg(long)]
    json: bool,
}

/// Runs `cargo xtask import-npz`.
pub fn run(args: ImportNpzArgs) -> Result<()> {
    let ImportNpzArgs {
        input,
        task,
        n_blocks,
        out,
        overwrite,
        json,
    } = args;
    if out.exists() && !overwrite {
        bail!("{}: exists; pass --overwrite to replace it", out.display());
    }
    ensure!(
        out.canonicalize().ok() != input.canonicalize().ok() || !out.exists(),
        "{}: --out is the input file",
        out.display()
    );
    let mut config = ArmEnvConfig::for_task(herd_demos::parse_task(&task)?);
    config.n_blocks = n_blocks;
    let env = ArmEnv::new(config.clone())?;
    let spec = env.spec();
    let episodes = herd_record::import_npz(&input)?;
    ensure!(!episodes.is_empty(), "{}: no episodes", input.display());
    for (field, expected, found) in [
        (
            "observation_dim",
            spec.observation_dim,
            episodes[0].observation_dim,
        ),
        ("goal_dim", spec.goal_dim, episodes[0].goal_dim),
        (
            "action_dim",
            spec.action.slice_len(),
            episodes[0].action_dim,
        ),
    ] {
        ensure!(
            expected == found,
            "{}: {field} is {found}, task `{task}` needs {expected}",
            input.display()
        );
    }
    let mut meta = DemoMeta::new(
        spec.name.as_str(),
        spec.observation_dim,
        spec.goal_dim,
        spec.action.slice_len(),
    );
    meta.kind = EpisodeKind::Demo;
    let robot = config.robot.urdf_source()?;
    meta.robot = robot.label.display().to_string();
    meta.robot_sha256 = herd_record::sha256_hex(robot.text.as_bytes());
    meta.step_duration_ns = (config.physics.control_period * 1e9).round() as u64;
    meta.generator
        .insert("demonstrator".into(), "import-npz".into());
    meta.generator
        .insert("source".into(), input.display().to_string());
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("{}: create", parent.display()))?;
    }
    let mut writer = DemoWriter::create(&out, &meta)?;
    for episode in &episodes {
        writer.write_episode(episode, None, None)?;
    }
    let report = writer.finish()?;
    let success = episodes.iter().filter(|e| e.success()).count() as f64 / episodes.len() as f64;
    if json {
        crate::output::print(format_args!(
            "{}",
            serde_json::json!({
                "out": out.display().to_string(),
                "episodes": report.episodes,
                "steps": report.steps,
                "bytes": report.bytes,
                "success_rate": success,
            })
        ))?;
    } else {
        crate::output::print(format_args!(
            "{}: {} episodes, {} steps, success rate {success:.3}, {} bytes",
            out.display(),
            report.episodes,
            report.steps,
            report.bytes
        ))?;
    }
    Ok(())
}
