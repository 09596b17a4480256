//! # xtask — the herd command line
//!
//! A thin layer over the library crates: it parses arguments, calls the runner, prints
//! summaries (`--json`: one JSON line at the end, for scripts) and turns errors into a non-zero
//! exit with the reason. It owns no logic of its own. `cargo xtask …` is an alias (see
//! `.cargo/config.toml`) that builds this binary optimised, because the heavy work (training,
//! demo generation, benchmarks) runs in-process. One module per command.
//!
//! It may depend on any herd crate; nothing depends on it. It is the only crate that uses
//! `anyhow` and `clap`. Ctrl-C or SIGTERM stops `train` after its current cycle with its state
//! saved (exit 130, the resume command printed); a second one exits at once. Commands that
//! write refuse an existing target unless `--overwrite` and never write over their input; all
//! printing goes through `output`: a closed standard output stops the printing quietly (the
//! command still finishes with its own status), a full one is an error. Limitations: several processes
//! only through MPI (`train --workers N`, feature `mpi`: see `workers`); other commands stop
//! at once on Ctrl-C (their files are written atomically).

mod bench;
mod eval;
mod gen_demos;
mod import_npz;
mod inspect;
mod output;
mod probe;
mod report;
mod signals;
mod train;
mod workers;

use anyhow::Result;
use clap::{Parser, Subcommand};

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
    Train(train::TrainArgs),
    /// Generate scripted demonstrations into an MCAP file.
    GenDemos(gen_demos::GenDemosArgs),
    /// Summarise a demo or recorded-episode file; non-zero exit if it cannot be read.
    Inspect(inspect::InspectArgs),
    /// Score a checkpoint over seeded deterministic episodes.
    Eval(eval::EvalArgs),
    /// Overlay learning curves of groups of runs (mean line, min–max band): each argument is
    /// a run directory, a directory of runs (e.g. one per seed) or `label=dir1,dir2,…`.
    Plot(report::PlotArgs),
    /// A Markdown table over groups of runs (same arguments as `plot`): the metric at fixed
    /// epochs (mean ± std, min–max) and, with `--reach`, the first epoch each run reached it.
    Table(report::TableArgs),
    /// Speed figures (not tests).
    Bench(bench::BenchArgs),
    /// How well a checkpoint's critic ranks demo actions against the policy's (the Q-filter's
    /// decision), measured by rollouts from demo states.
    ProbeQFilter(probe::ProbeArgs),
    /// Convert a reference `.npz` demo file (pickled per-step dicts or numeric) to MCAP.
    ImportNpz(import_npz::ImportNpzArgs),
}

fn main() {
    let stop = signals::install();
    if let Err(e) = run(Cli::parse(), stop) {
        output::eprint(format_args!("error: {}", output::error_chain(&e)));
        std::process::exit(1);
    }
}

fn run(cli: Cli, stop: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Result<()> {
    match cli.command {
        Command::Train(args) => train::run(args, stop),
        Command::GenDemos(args) => gen_demos::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Plot(args) => report::plot(args),
        Command::Table(args) => report::table(args),
        Command::Bench(args) => bench::run(args),
        Command::ImportNpz(args) => import_npz::run(args),
        Command::ProbeQFilter(args) => probe::run(args),
    }
}
