//! # xtask — the herd command line
//!
//! A thin layer over the library crates: it parses arguments, calls the runner, prints
//! summaries (`--json`: one JSON line at the end, for scripts) and turns errors into a non-zero
//! exit with the reason. It owns no logic of its own. `cargo xtask …` is an alias (see
//! `.cargo/config.toml`) that builds this binary optimised, because the heavy work (training,
//! demo generation, benchmarks) runs in-process.
//!
//! It may depend on any herd crate; nothing depends on it. It is the only crate that uses
//! `anyhow` and `clap`. Limitations: one process; long jobs are interrupted by Ctrl-C without
//! a final summary (checkpoints written so far stay valid, they are written atomically).

mod bench;

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use herd_runner::config::{TrainConfig, default_run_dir};
use herd_runner::train::RunOptions;

#[derive(Parser)]
#[command(
    name = "cargo xtask",
    about = "herd: HER + demonstrations on a simulated arm"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train as a config says (configs/*.toml); a missing demo file the config names is
    /// generated first (`demos.n_demos` episodes, else 100; seed 0). Without `--config`: the default job (train
    /// configs/pick_place_bc.toml, evaluate the best checkpoint, write the learning curve).
    Train {
        /// Experiment config [the default job].
        #[arg(long)]
        config: Option<PathBuf>,
        /// Seed (overrides `training.seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Run directory [runs/<config>-s<seed>].
        #[arg(long)]
        run_dir: Option<PathBuf>,
        /// Start from this checkpoint's weights, optimiser and normaliser.
        #[arg(long)]
        init_from: Option<PathBuf>,
        /// Override `training.n_epochs`.
        #[arg(long)]
        epochs: Option<usize>,
        /// Override `training.threads` (results are reproducible per thread count; use 1 per
        /// job when running two jobs side by side on two cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON summary line at the end.
        #[arg(long)]
        json: bool,
    },
    /// Generate scripted demonstrations into an MCAP file.
    GenDemos {
        /// `reach`, `push`, `slide`, `pick_place`, `stack`, or `driving` (the driving
        /// track's hand-coded driver, for Zuo et al.'s experiment).
        #[arg(long)]
        task: String,
        #[arg(long, default_value_t = 100)]
        n: usize,
        #[arg(long)]
        out: PathBuf,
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
        /// Fraction of deliberately poor episodes.
        #[arg(long, default_value_t = 0.0)]
        poor_fraction: f32,
        /// Keep only successful episodes.
        #[arg(long)]
        only_successful: bool,
        /// Episode length of `--task driving` (the env's `max_steps`).
        #[arg(long, default_value_t = 1000)]
        driving_steps: usize,
        #[arg(long)]
        json: bool,
    },
    /// Summarise a demo or recorded-episode file; non-zero exit if it cannot be read.
    Inspect { file: PathBuf },
    /// Score a checkpoint over seeded deterministic episodes.
    Eval {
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
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also write the episodes to this MCAP file (with the arm's scene channel for
        /// Foxglove; `cargo xtask inspect` reads it).
        #[arg(long, conflicts_with = "scripted")]
        record: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Overlay learning curves of groups of runs (mean line, min–max band): each argument is
    /// a run directory, a directory of runs (e.g. one per seed) or `label=dir1,dir2,…`.
    Plot {
        /// Groups: `runs/pick_place_demos runs/pick_place` or `demos=runs/a/s1,runs/a/s2`.
        #[arg(required = true)]
        groups: Vec<String>,
        /// Column to plot [test_success].
        #[arg(long, default_value = "test_success")]
        metric: String,
        /// Column on the x axis [epoch].
        #[arg(long, default_value = "epoch")]
        x: String,
        #[arg(long, default_value = "runs/overlay.png")]
        out: PathBuf,
    },
    /// A Markdown table over groups of runs (same arguments as `plot`): the metric at fixed
    /// epochs (mean ± std, min–max) and, with `--reach`, the first epoch each run reached it.
    Table {
        #[arg(required = true)]
        groups: Vec<String>,
        #[arg(long, default_value = "test_success")]
        metric: String,
        /// Epochs to quote, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "5,10,20")]
        epochs: Vec<usize>,
        /// Threshold for "first epoch reaching".
        #[arg(long)]
        reach: Option<f64>,
    },
    /// Speed figures (not tests).
    Bench {
        #[arg(long)]
        json: bool,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
}

/// The experiment of the default job.
const DEFAULT_CONFIG: &str = "configs/pick_place_bc.toml";
/// Demo files that a config names but that do not exist yet are generated: 100 episodes
/// (or `demos.n_demos`), seed 0, as `cargo xtask gen-demos` would make them.
const GENERATED_DEMOS_SEED: u64 = 0;

/// Generates the config's demo file if it is missing (an MCAP file for the arm, from the
/// scripted demonstrator with the config's own environment settings, or for the driving
/// track, from its hand-coded driver). Deterministic, so a missing file is as good as a
/// shipped one.
fn ensure_demos(cfg: &TrainConfig, json: bool) -> Result<()> {
    let Some(demos) = &cfg.demos else {
        return Ok(());
    };
    if demos.file.exists() || demos.file.extension().is_none_or(|e| e != "mcap") {
        return Ok(());
    }
    let n = demos.n_demos.unwrap_or(100);
    if let Some(parent) = demos.file.parent() {
        std::fs::create_dir_all(parent)?;
    }
    if !json {
        println!(
            "{} is missing: generating {n} demos (seed {GENERATED_DEMOS_SEED})",
            demos.file.display()
        );
    }
    let summary = match &cfg.env {
        herd_runner::config::EnvConfig::Arm(arm) => herd_demos::gen_demos_with_config(
            arm,
            n,
            &demos.file,
            GENERATED_DEMOS_SEED,
            cfg.training.threads,
            Default::default(),
            !json,
        )?,
        herd_runner::config::EnvConfig::Driving { max_steps } => {
            herd_runner::record::gen_driving_demos(
                n,
                *max_steps,
                &demos.file,
                GENERATED_DEMOS_SEED,
                false,
            )?
        }
        _ => anyhow::bail!(
            "{}: not found (no demonstrator exists for this environment to generate it)",
            demos.file.display()
        ),
    };
    if !json {
        println!(
            "generated {} ({} demos, demonstrator success {:.3})",
            demos.file.display(),
            summary.episodes,
            summary.success_rate
        );
    }
    Ok(())
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn load_groups(specs: &[String]) -> Result<Vec<herd_runner::summary::RunGroup>> {
    specs
        .iter()
        .map(|g| Ok(herd_runner::summary::RunGroup::load(g)?))
        .collect()
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Train {
            config,
            seed,
            run_dir,
            init_from,
            epochs,
            threads,
            json,
        } => {
            let default_job = config.is_none();
            let config = config.unwrap_or_else(|| PathBuf::from(DEFAULT_CONFIG));
            let mut cfg = TrainConfig::load(&config)?;
            if let Some(seed) = seed {
                cfg.training.seed = seed;
            }
            if let Some(epochs) = epochs {
                cfg.training.n_epochs = epochs;
            }
            if let Some(threads) = threads {
                anyhow::ensure!(threads > 0, "--threads must be positive");
                cfg.training.threads = threads;
            }
            ensure_demos(&cfg, json)?;
            let run_dir = run_dir.unwrap_or_else(|| default_run_dir(&config, cfg.training.seed));
            let summary = herd_runner::train::train(
                &cfg,
                &run_dir,
                &RunOptions {
                    progress: !json,
                    init_from,
                },
            )
            .with_context(|| format!("training {}", config.display()))?;
            if json && !default_job {
                println!("{}", serde_json::to_string(&summary)?);
            } else if !json {
                println!(
                    "{}: test success {:.3}, mean return {:.2} after {} epochs, {} env steps, {:.1} s -> {}",
                    config.display(),
                    summary.success_rate,
                    summary.mean_return,
                    summary.epochs,
                    summary.env_steps,
                    summary.wall_s,
                    summary.run_dir.display()
                );
            }
            if default_job {
                let best = run_dir.join("best.safetensors");
                let eval = herd_runner::eval::evaluate(&best, 100, cfg.training.seed + 7)?;
                if json {
                    println!(
                        "{}",
                        serde_json::to_string(
                            &serde_json::json!({ "train": summary, "eval": eval })
                        )?
                    );
                } else {
                    println!(
                        "best checkpoint: success {:.3} over {} evaluation episodes; curve in {}",
                        eval.success_rate,
                        eval.episodes,
                        run_dir.join("learning_curve.png").display()
                    );
                }
            }
        }
        Command::GenDemos {
            task,
            n,
            out,
            seed,
            threads,
            action_noise,
            waypoint_jitter,
            poor_fraction,
            only_successful,
            driving_steps,
            json,
        } => {
            let options = herd_demos::DemoOptions {
                action_noise,
                waypoint_jitter,
                poor_fraction,
                only_successful,
                ..Default::default()
            };
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent)?;
            }
            let summary = if task == "driving" {
                anyhow::ensure!(
                    action_noise == 0.0 && waypoint_jitter == 0.0 && poor_fraction == 0.0,
                    "--action-noise, --waypoint-jitter and --poor-fraction apply to the arm tasks only"
                );
                herd_runner::record::gen_driving_demos(
                    n,
                    driving_steps,
                    &out,
                    seed,
                    only_successful,
                )?
            } else {
                herd_demos::gen_demos_command(&task, n, &out, seed, threads, options, !json)?
            };
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!(
                    "{}: {} {} demos, success rate {:.3}, mean length {:.1}, {} bytes, {:.1} s",
                    out.display(),
                    summary.episodes,
                    summary.task,
                    summary.success_rate,
                    summary.mean_length,
                    summary.bytes,
                    summary.wall_s
                );
            }
        }
        Command::Inspect { file } => {
            println!("{}", herd_demos::inspect_command(&file)?);
        }
        Command::Eval {
            checkpoint: None,
            scripted: Some(task),
            episodes,
            seed,
            json,
            ..
        } => {
            let config = herd_sim::ArmEnvConfig::for_task(herd_demos::parse_task(&task)?);
            let generated =
                herd_demos::generate(&config, episodes, seed, &Default::default(), 2, None)?;
            let r = &generated.report;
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
                println!("{line}");
            } else {
                println!(
                    "scripted {task}: success {:.3}, mean return {:.2} over {} episodes (seed {seed})",
                    r.success_rate, r.mean_return, r.episodes
                );
            }
        }
        Command::Eval {
            checkpoint,
            episodes,
            seed,
            record,
            json,
            ..
        } => {
            let checkpoint = checkpoint.expect("clap requires --checkpoint without --scripted");
            let summary = herd_runner::eval::evaluate_and_record(
                &checkpoint,
                episodes,
                seed,
                record.as_deref(),
            )?;
            if let Some(path) = &record
                && !json
            {
                println!(
                    "recorded {} episodes to {}",
                    summary.episodes,
                    path.display()
                );
            }
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!(
                    "{}: success {:.3}, mean return {:.2} over {} episodes (seed {seed})",
                    checkpoint.display(),
                    summary.success_rate,
                    summary.mean_return,
                    summary.episodes
                );
                if let Some(d) = &summary.driving {
                    println!(
                        "driving: mean track position {:+.2} (std {:.2}), mean speed {:.1} km/h",
                        d.mean_track_pos, d.std_track_pos, d.mean_speed_kmh
                    );
                }
            }
        }
        Command::Plot {
            groups,
            metric,
            x,
            out,
        } => {
            let parsed = load_groups(&groups)?
                .into_iter()
                .map(|g| (g.label, g.runs))
                .collect::<Vec<_>>();
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent)?;
            }
            herd_runner::plot::overlay_runs(&parsed, &metric, &x, &out, &metric)?;
            println!("wrote {}", out.display());
        }
        Command::Table {
            groups,
            metric,
            epochs,
            reach,
        } => {
            let groups = load_groups(&groups)?;
            print!(
                "{}",
                herd_runner::summary::markdown_table(&groups, &metric, &epochs, reach)?
            );
        }
        Command::Bench { json, seconds } => bench::run(json, seconds)?,
    }
    Ok(())
}
