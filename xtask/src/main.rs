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
use herd_runner::config::{default_run_dir, TrainConfig};
use herd_runner::train::RunOptions;

#[derive(Parser)]
#[command(name = "cargo xtask", about = "herd: HER + demonstrations on a simulated arm")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train as a config says (configs/*.toml).
    Train {
        /// Experiment config.
        #[arg(long)]
        config: PathBuf,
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
        /// Print one JSON summary line at the end.
        #[arg(long)]
        json: bool,
    },
    /// Score a checkpoint over seeded deterministic episodes.
    Eval {
        #[arg(long)]
        checkpoint: PathBuf,
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
    /// Overlay learning curves of runs: `--group label=dir1,dir2 …` (mean and min–max band).
    Plot {
        /// `label=run_dir[,run_dir…]`, repeatable; a bare directory is its own group.
        #[arg(long = "group", required = true)]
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
    /// Speed figures (not tests).
    Bench {
        #[arg(long)]
        json: bool,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Train { config, seed, run_dir, init_from, epochs, json } => {
            let mut cfg = TrainConfig::load(&config)?;
            if let Some(seed) = seed {
                cfg.training.seed = seed;
            }
            if let Some(epochs) = epochs {
                cfg.training.n_epochs = epochs;
            }
            let run_dir = run_dir.unwrap_or_else(|| default_run_dir(&config, cfg.training.seed));
            let summary = herd_runner::train::train(&cfg, &run_dir, &RunOptions { progress: !json, init_from })
                .with_context(|| format!("training {}", config.display()))?;
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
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
        }
        Command::Eval { checkpoint, episodes, seed, json } => {
            let summary = herd_runner::eval::evaluate(&checkpoint, episodes, seed)?;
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
            }
        }
        Command::Plot { groups, metric, x, out } => {
            let mut parsed = Vec::new();
            for g in &groups {
                let (label, dirs) = match g.split_once('=') {
                    Some((l, d)) => (l.to_string(), d.to_string()),
                    None => (g.clone(), g.clone()),
                };
                let mut tables = Vec::new();
                for dir in dirs.split(',') {
                    let path = PathBuf::from(dir).join("progress.csv");
                    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
                    tables.push(
                        herd_runner::log::ProgressTable::parse(&text)
                            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?,
                    );
                }
                parsed.push((label, tables));
            }
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent)?;
            }
            herd_runner::plot::overlay_runs(&parsed, &metric, &x, &out, &metric)?;
            println!("wrote {}", out.display());
        }
        Command::Bench { json, seconds } => bench::run(json, seconds)?,
    }
    Ok(())
}
