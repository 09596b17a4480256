//! `cargo xtask eval`: a checkpoint (or the scripted demonstrator) scored over seeded
//! deterministic episodes, optionally recorded to MCAP.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

/// Most episodes one `eval` runs (recorded ones are held in memory before writing).
const MAX_EPISODES: usize = 100_000;

/// Arguments of `cargo xtask eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// Checkpoint to score.
    #[arg(
        long,
        required_unless_present = "scripted",
        conflicts_with = "scripted"
    )]
    checkpoint: Option<PathBuf>,
    /// Score the scripted demonstrator of this arm task instead (`pick_place`, …).
    #[arg(long)]
    scripted: Option<String>,
    /// Episodes to run, 1..=100000.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also write the episodes to this MCAP file (with the arm's scene channel for
    /// Foxglove; `cargo xtask inspect` reads it).
    /// With `--scripted`, the demonstrator's episodes (the same as `gen-demos --seed` of
    /// the same seed makes). An existing file is replaced only with `--overwrite`, and never
    /// when it is the checkpoint being scored.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replace the `--record` file if it exists.
    #[arg(long, requires = "record")]
    overwrite: bool,
    /// Judge success (and the reported return) at this goal distance, metres, instead of the
    /// checkpoint's own `env.distance_threshold`: to compare runs trained at different
    /// thresholds on one scale (arm tasks only). The policy acts as trained.
    #[arg(long, conflicts_with = "scripted")]
    distance_threshold: Option<f64>,
    /// Threads stepping the environments, 1..=256 [default: the checkpoint's
    /// `training.threads`]; the scores do not depend on it.
    #[arg(long, conflicts_with = "scripted")]
    threads: Option<usize>,
    #[arg(long)]
    json: bool,
}

/// Runs `cargo xtask eval`.
pub fn run(args: EvalArgs) -> Result<()> {
    anyhow::ensure!(
        (1..=MAX_EPISODES).contains(&args.episodes),
        "--episodes {}: must be in 1..={MAX_EPISODES} (a success rate over no episode is no data)",
        args.episodes
    );
    if let Some(record) = &args.record {
        let inputs: Vec<&Path> = args.checkpoint.iter().map(PathBuf::as_path).collect();
        crate::output::check_target(record, "--record", args.overwrite, &inputs)?;
    }
    match (&args.checkpoint, &args.scripted) {
        (None, Some(task)) => scripted(
            task,
            args.episodes,
            args.seed,
            args.record.as_deref(),
            args.json,
        ),
        (Some(checkpoint), _) => {
            let options = herd_runner::eval::EvalOptions {
                record: args.record,
                distance_threshold: args.distance_threshold,
                threads: args.threads,
            };
            policy(checkpoint, args.episodes, args.seed, &options, args.json)
        }
        (None, None) => unreachable!("clap requires --checkpoint without --scripted"),
    }
}

fn scripted(
    task: &str,
    episodes: usize,
    seed: u64,
    record: Option<&Path>,
    json: bool,
) -> Result<()> {
    let config = herd_sim::ArmEnvConfig::for_task(herd_demos::parse_task(task)?);
    // The scenes only for a recording; they do not change the episodes.
    let options = herd_demos::DemoOptions {
        record_scene: record.is_some(),
        ..Default::default()
    };
    let generated = herd_demos::generate(&config, episodes, seed, &options, 2, None)?;
    let r = &generated.report;
    if let Some(path) = record {
        // The demo file's metadata (demonstrator, revision, settings) under the kind of an
        // evaluation's recording.
        let mut meta = herd_demos::demo_meta(&config, seed, &options, &generated)?;
        meta.kind = herd_record::EpisodeKind::Recording;
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)?;
        }
        herd_demos::write_generated(path, &meta, &generated)?;
        if !json {
            crate::output::print(format_args!(
                "recorded {} episodes to {}",
                generated.episodes.len(),
                path.display()
            ))?;
        }
    }
    if json {
        let line = serde_json::json!({
            "policy": "scripted",
            "task": task,
            "success_rate": r.success_rate,
            "mean_return": r.mean_return,
            "episodes": r.episodes,
            "env_steps": (r.mean_length * r.episodes as f64).round() as u64,
            "seed": seed,
        });
        crate::output::print(line)
    } else {
        crate::output::print(format_args!(
            "scripted {task}: success {:.3}, mean return {:.2} over {} episodes (seed {seed})",
            r.success_rate, r.mean_return, r.episodes
        ))
    }
}

fn policy(
    checkpoint: &Path,
    episodes: usize,
    seed: u64,
    options: &herd_runner::eval::EvalOptions,
    json: bool,
) -> Result<()> {
    let summary = herd_runner::eval::evaluate_with(checkpoint, episodes, seed, options)?;
    if let Some(path) = &options.record
        && !json
    {
        crate::output::print(format_args!(
            "recorded {} episodes to {}",
            summary.episodes,
            path.display()
        ))?;
    }
    if json {
        crate::output::print(serde_json::to_string(&summary)?)?;
    } else {
        let judged = match summary.distance_threshold {
            Some(d) => format!(" (judged at {d} m)"),
            None => String::new(),
        };
        crate::output::print(format_args!(
            "{}: success {:.3}, mean return {:.2} over {} episodes (seed {seed}){judged}",
            checkpoint.display(),
            summary.success_rate,
            summary.mean_return,
            summary.episodes
        ))?;
        if let Some(d) = &summary.driving {
            crate::output::print(format_args!(
                "driving: mean track position {:+.2} (std {:.2}), mean speed {:.1} km/h",
                d.mean_track_pos, d.std_track_pos, d.mean_speed_kmh
            ))?;
        }
    }
    Ok(())
}
