//! `cargo xtask gen-demos`: scripted demonstrations (or the driving track's hand-coded
//! driver) into an MCAP file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

/// Most episodes one `gen-demos` run generates: they are all held in memory before writing.
const MAX_EPISODES: usize = 100_000;
/// Longest driving episode (the runner's bound on `[env] max_steps`).
const MAX_DRIVING_STEPS: usize = herd_runner::config::MAX_EPISODE_STEPS;

/// Arguments of `cargo xtask gen-demos`.
#[derive(Args)]
pub struct GenDemosArgs {
    /// `reach`, `push`, `slide`, `pick_place`, `stack`, or `driving` (the driving
    /// track's hand-coded driver, for Zuo et al.'s experiment), with the task's default
    /// settings. Either this or `--config`.
    #[arg(long, required_unless_present = "config", conflicts_with = "config")]
    task: Option<String>,
    /// A training config (TOML, `base` chains followed): the demos are made in its `[env]`,
    /// with every setting it gives (blocks, controller, observation), so the file is the one
    /// `train` with that config accepts (and would generate if it were missing).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Episodes to generate, 1..=100000 (all are held in memory before the file is written).
    #[arg(long, default_value_t = 100)]
    n: usize,
    /// Output MCAP file; an existing file is replaced only with `--overwrite`.
    #[arg(long)]
    out: PathBuf,
    /// Replace `--out` if it exists (never a directory or a device node).
    #[arg(long)]
    overwrite: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Gaussian noise std added to the scripted actions.
    #[arg(long, default_value_t = 0.0)]
    action_noise: f32,
    /// Std (m) of per-episode waypoint offsets.
    #[arg(long, default_value_t = 0.0)]
    waypoint_jitter: f32,
    /// Std (m) of a per-episode horizontal offset of the grasp point alone: blocks held off
    /// centre, placed where they belong all the same.
    #[arg(long, default_value_t = 0.0)]
    grasp_jitter: f32,
    /// Fraction of deliberately poor episodes.
    #[arg(long, default_value_t = 0.0)]
    poor_fraction: f32,
    /// Keep only successful episodes.
    #[arg(long)]
    only_successful: bool,
    /// Record the action the demonstrator meant before `--action-noise` as each step's action
    /// (DART's labels) instead of the executed one; needs `--action-noise`.
    #[arg(long)]
    record_intended: bool,
    /// Episode length of `--task driving` (the env's `max_steps`), 1..=100000, default 1000; with
    /// `--config` the config's `[env] max_steps` counts.
    #[arg(long)]
    driving_steps: Option<usize>,
    /// Number of blocks of `--task stack`, 1..=6 (default 2; episodes are 50 steps plus 50
    /// per block beyond the first).
    #[arg(long)]
    n_blocks: Option<usize>,
    #[arg(long)]
    json: bool,
}

/// Runs `cargo xtask gen-demos`.
pub fn run(args: GenDemosArgs) -> Result<()> {
    let GenDemosArgs {
        task,
        config,
        n,
        out,
        seed,
        threads,
        action_noise,
        waypoint_jitter,
        grasp_jitter,
        poor_fraction,
        only_successful,
        record_intended,
        driving_steps,
        n_blocks,
        json,
        overwrite,
    } = args;
    anyhow::ensure!(
        (1..=MAX_EPISODES).contains(&n),
        "--n {n}: must be in 1..={MAX_EPISODES}"
    );
    if let Some(steps) = driving_steps {
        anyhow::ensure!(
            (1..=MAX_DRIVING_STEPS).contains(&steps),
            "--driving-steps {steps}: must be in 1..={MAX_DRIVING_STEPS}"
        );
        anyhow::ensure!(
            task.as_deref() == Some("driving"),
            "--driving-steps applies to --task driving only (with --config the config's \
             `[env] max_steps` counts)"
        );
    }
    crate::output::check_target(&out, "--out", overwrite, &[])?;
    let options = herd_demos::DemoOptions {
        action_noise,
        waypoint_jitter,
        grasp_jitter,
        poor_fraction,
        only_successful,
        record_intended,
        ..Default::default()
    };

    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent)?;
    }
    let mut source = match (&task, &config) {
        (Some(task), _) => {
            let steps = driving_steps.unwrap_or(herd_runner::config::DEFAULT_DRIVING_STEPS);
            herd_runner::record::DemoSource::by_name(task, steps)?
        }
        (None, Some(path)) => {
            anyhow::ensure!(
                n_blocks.is_none(),
                "--n-blocks applies to --task (with --config the config's `[env] n_blocks` counts)"
            );
            let cfg = herd_runner::config::TrainConfig::load(path)?;
            herd_runner::record::DemoSource::for_env(&cfg.env).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no demonstrator exists for this config's environment",
                    path.display()
                )
            })?
        }
        (None, None) => anyhow::bail!("give --task or --config"),
    };
    if let Some(n_blocks) = n_blocks {
        match &mut source {
            herd_runner::record::DemoSource::Scripted(config)
                if config.task == herd_sim::Task::Stack =>
            {
                config.n_blocks = n_blocks;
                config
                    .validate()
                    .map_err(|e| anyhow::anyhow!("--n-blocks {n_blocks}: {e}"))?;
            }
            _ => anyhow::bail!("--n-blocks applies to --task stack only"),
        }
    }
    anyhow::ensure!(
        source.takes_spoiling()
            || (action_noise == 0.0
                && waypoint_jitter == 0.0
                && grasp_jitter == 0.0
                && poor_fraction == 0.0),
        "--action-noise, --waypoint-jitter, --grasp-jitter and --poor-fraction apply to the arm \
         tasks only"
    );
    let summary =
        herd_runner::record::generate_demos(&source, n, &out, seed, threads, &options, !json)?;
    if json {
        crate::output::print(serde_json::to_string(&summary)?)
    } else if summary.episodes == 0 {
        // Only with --only-successful: nothing to average.
        crate::output::print(format_args!(
            "{}: no {} demo kept (none of the {n} episodes succeeded), {} bytes, {:.1} s",
            out.display(),
            summary.task,
            summary.bytes,
            summary.wall_s
        ))
    } else {
        crate::output::print(format_args!(
            "{}: {} {} demos, success rate {:.3}, mean length {:.1}, {} bytes, {:.1} s",
            out.display(),
            summary.episodes,
            summary.task,
            summary.success_rate,
            summary.mean_length,
            summary.bytes,
            summary.wall_s
        ))
    }
}
