//! `cargo xtask train`: one experiment, or the default job (train, evaluate, plot).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use herd_runner::config::{TrainConfig, default_run_dir};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use herd_runner::RunError;
use herd_runner::train::{Hook, RunOptions};

use crate::workers;

/// Arguments of `cargo xtask train`.
#[derive(Args)]
pub struct TrainArgs {
    /// Experiment config [the default job].
    #[arg(long)]
    config: Option<PathBuf>,
    /// Seed (overrides `training.seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Run directory (default `runs/<config>-s<seed>`). One that holds a run needs --resume or
    /// --overwrite.
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// Continue the run in this directory from its state (config read from it; --epochs may
    /// change the number of epochs, any other change is refused naming the field; a run of
    /// several workers needs the same --workers).
    #[arg(long, conflicts_with_all = ["run_dir", "overwrite", "init_from"])]
    resume: Option<PathBuf>,
    /// Replace the run in --run-dir: its files are removed first.
    #[arg(long)]
    overwrite: bool,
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
    /// Data-parallel workers: run `mpirun -n N` of this command on this machine (feature
    /// `mpi`; under an MPI launcher, the job's size). Use `--threads 1` per worker.
    #[arg(long)]
    workers: Option<usize>,
}

/// The experiment of the default job.
const DEFAULT_CONFIG: &str = "configs/pick_place_bc.toml";
/// Demo files that a config names but that do not exist yet are generated: 100 episodes
/// (or `demos.n_demos`), seed 0, as `cargo xtask gen-demos` would make them.
const GENERATED_DEMOS_SEED: u64 = 0;

/// Generates the config's demo file if it is missing (an MCAP file for the arm, from the
/// scripted demonstrator with the config's own environment settings and `[demos.generator]`
/// options, or for the driving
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
        crate::output::print(format_args!(
            "{} is missing: generating {n} demos (seed {GENERATED_DEMOS_SEED})",
            demos.file.display()
        ))?;
    }
    let Some(source) = herd_runner::record::DemoSource::for_env(&cfg.env) else {
        anyhow::bail!(
            "{}: not found (no demonstrator exists for this environment to generate it)",
            demos.file.display()
        );
    };
    let summary = herd_runner::record::generate_demos(
        &source,
        n,
        &demos.file,
        GENERATED_DEMOS_SEED,
        cfg.training.threads,
        &demos.generator.map(|g| g.options()).unwrap_or_default(),
        !json,
    )?;
    if !json {
        crate::output::print(format_args!(
            "generated {} ({} demos, demonstrator success {:.3})",
            demos.file.display(),
            summary.episodes,
            summary.success_rate
        ))?;
    }
    Ok(())
}

/// Test-only: `HERD_TEST_PAUSE_AT=<point>:<n>` pauses the run the `n`-th time it reaches
/// the named point of the loop (see `herd_runner::train::Hook`), printing
/// `herd-test: paused at <point>` on stderr (followed by ` on rank R pid P` in a run of
/// several workers), until a stop is requested (Ctrl-C) or the process is killed;
/// `<point>:<n>:hold` pauses until the process ends (a kill or a second Ctrl-C).
/// `HERD_TEST_PAUSE_RANK=R` pauses worker R only. The kill and Ctrl-C tests of
/// `xtask/tests` use them; nothing else may.
fn test_pause_hook(stop: Arc<AtomicBool>, rank: usize, size: usize) -> Result<Hook> {
    let Ok(spec) = std::env::var("HERD_TEST_PAUSE_AT") else {
        return Ok(Hook::default());
    };
    let (spec, hold) = match spec.strip_suffix(":hold") {
        Some(rest) => (rest, true),
        None => (spec.as_str(), false),
    };
    let (point, n) = spec
        .rsplit_once(':')
        .and_then(|(p, n)| Some((p.to_string(), n.parse::<usize>().ok()?)))
        .context("HERD_TEST_PAUSE_AT must be <point>:<n> or <point>:<n>:hold")?;
    if let Ok(only) = std::env::var("HERD_TEST_PAUSE_RANK") {
        let only: usize = only
            .parse()
            .context("HERD_TEST_PAUSE_RANK must be a rank")?;
        if only != rank {
            return Ok(Hook::default());
        }
    }
    let seen = AtomicUsize::new(0);
    let whom = match size {
        1 => String::new(),
        _ => format!(" on rank {rank} pid {}", std::process::id()),
    };
    Ok(Hook::new(Arc::new(move |at: &str| {
        if at == point && seen.fetch_add(1, Ordering::SeqCst) + 1 == n {
            crate::output::eprint(format_args!("herd-test: paused at {at}{whom}"));
            while hold || !stop.load(Ordering::SeqCst) {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        }
    })))
}

/// Runs `cargo xtask train`.
pub fn run(args: TrainArgs, stop: Arc<AtomicBool>) -> Result<()> {
    let TrainArgs {
        config,
        seed,
        run_dir,
        resume,
        overwrite,
        init_from,
        epochs,
        threads,
        json,
        workers,
    } = args;
    let default_job = config.is_none() && resume.is_none();
    let config = match (&config, &resume) {
        (Some(c), _) => c.clone(),
        (None, Some(dir)) => dir.join("config.toml"),
        (None, None) => PathBuf::from(DEFAULT_CONFIG),
    };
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
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let (mut collective, _session) = match workers::start(workers, cfg.training.threads, &argv)? {
        workers::Role::Launched => return Ok(()),
        workers::Role::Train(collective, session) => (collective, session),
    };
    let (rank, size) = (collective.rank(), collective.size());
    // Rank 0 alone prints (and draws the progress bar).
    let json = json || rank != 0;
    workers::in_rank_order(collective.as_mut(), || ensure_demos(&cfg, json))?;
    let run_dir = resume
        .clone()
        .or(run_dir)
        .unwrap_or_else(|| default_run_dir(&config, cfg.training.seed));
    crate::signals::watch_run_dir(&run_dir);
    let options = RunOptions {
        progress: !json,
        init_from,
        overwrite,
        hook: test_pause_hook(stop.clone(), rank, size)?,
        stop: Some(stop),
        ..RunOptions::default()
    };
    let result = match &resume {
        Some(dir) => herd_runner::train::resume_workers(&cfg, dir, &options, collective),
        None => herd_runner::train::train_workers(&cfg, &run_dir, &options, collective),
    };
    let trained = match result {
        Err(RunError::Interrupted {
            epoch,
            cycle,
            state,
        }) => {
            if rank == 0 {
                crate::output::eprint(format_args!(
                    "stopped after epoch {epoch} cycle {cycle}; state saved in {}",
                    state.display()
                ));
                let workers = match size {
                    1 => String::new(),
                    n => format!(" --workers {n}"),
                };
                // The state is saved whatever happens to standard output: exit 130 still.
                if let Err(e) = crate::output::print(format_args!(
                    "resume with: cargo xtask train --resume {}{workers}",
                    run_dir.display()
                )) {
                    crate::output::eprint(format_args!(
                        "error: {}",
                        crate::output::error_chain(&e)
                    ));
                }
            }
            std::process::exit(130);
        }
        other => other.with_context(|| format!("training {}", config.display())),
    };
    let summary = match size {
        1 => trained?,
        _ => trained.with_context(|| format!("rank {rank} of {size}"))?,
    };
    if rank != 0 {
        return Ok(());
    }
    if json && !default_job {
        crate::output::print(format_args!("{}", serde_json::to_string(&summary)?))?;
    } else if !json {
        let figures = match (summary.success_rate, summary.mean_return) {
            (Some(s), Some(r)) => format!("test success {s:.3}, mean return {r:.2}"),
            _ => "no test episodes".to_string(),
        };
        crate::output::print(format_args!(
            "{}: {figures} after {} epochs, {} env steps, {:.1} s -> {}",
            config.display(),
            summary.epochs,
            summary.env_steps,
            summary.wall_s,
            summary.run_dir.display()
        ))?;
    }
    if default_job {
        let best = run_dir.join("best.safetensors");
        let eval = herd_runner::eval::evaluate(&best, 100, cfg.training.seed + 7)?;
        if json {
            crate::output::print(format_args!(
                "{}",
                serde_json::to_string(&serde_json::json!({ "train": summary, "eval": eval }))?
            ))?;
        } else {
            crate::output::print(format_args!(
                "best checkpoint: success {:.3} over {} evaluation episodes; curve in {}",
                eval.success_rate,
                eval.episodes,
                run_dir.join("learning_curve.png").display()
            ))?;
        }
    }
    Ok(())
}
