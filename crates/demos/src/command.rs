//! The library side of `cargo xtask gen-demos` and `cargo xtask inspect`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use herd_sim::{ArmEnvConfig, Task};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::{DemoError, DemoOptions, generate, write_demo_file};

/// What `gen-demos` prints (`--json`: one line of this).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenDemosSummary {
    /// The task's name.
    pub task: String,
    /// The MCAP file written.
    pub file: PathBuf,
    /// Episodes written.
    pub episodes: usize,
    /// Episodes run (more than `episodes` with `only_successful`).
    pub attempted: usize,
    /// The demonstrator's success rate over every attempted episode.
    pub success_rate: f64,
    /// Mean length of the kept episodes, steps.
    pub mean_length: f64,
    /// Mean undiscounted return of the kept episodes.
    pub mean_return: f64,
    /// Size of the written file.
    pub bytes: u64,
    /// Base seed of the generation.
    pub seed: u64,
    /// Threads used.
    pub threads: usize,
    /// Wall time of generation and writing, s (not part of the file).
    pub wall_s: f64,
}

/// Parses a snake_case task name (`reach`, `push`, `slide`, `pick_place`, `stack`).
pub fn parse_task(task: &str) -> Result<Task, DemoError> {
    task.parse::<Task>()
        .map_err(|_| DemoError::UnknownTask(task.to_string()))
}

/// `gen-demos` with the default environment of `task` (herd-sim's bundled robot; Stack with
/// 2 blocks): generates `n` demos with `seed`
/// on `threads` threads and writes them to `out`.
pub fn gen_demos_command(
    task: &str,
    n: usize,
    out: &Path,
    seed: u64,
    threads: usize,
    options: DemoOptions,
    show_progress: bool,
) -> Result<GenDemosSummary, DemoError> {
    let config = ArmEnvConfig::for_task(parse_task(task)?);
    gen_demos_with_config(&config, n, out, seed, threads, options, show_progress)
}

/// `gen-demos` for any environment config (e.g. another robot file or Stack with 3 blocks).
pub fn gen_demos_with_config(
    config: &ArmEnvConfig,
    n: usize,
    out: &Path,
    seed: u64,
    threads: usize,
    options: DemoOptions,
    show_progress: bool,
) -> Result<GenDemosSummary, DemoError> {
    let start = Instant::now();
    let bar = if show_progress {
        let bar = ProgressBar::new(n as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} episodes, {per_sec}, eta {eta}",
            )
            .expect("the template is valid")
            .progress_chars("=> "),
        );
        bar.set_prefix(format!("gen-demos {}", config.task));
        bar
    } else {
        ProgressBar::hidden()
    };
    let report_progress = |done: usize| bar.set_position(done as u64);
    let generated = generate(config, n, seed, &options, threads, Some(&report_progress))?;
    bar.finish_and_clear();
    let written = write_demo_file(out, config, seed, &options, &generated)?;
    Ok(GenDemosSummary {
        task: config.task.name().to_string(),
        file: out.to_path_buf(),
        episodes: generated.report.episodes,
        attempted: generated.report.attempted,
        success_rate: generated.report.success_rate,
        mean_length: generated.report.mean_length,
        mean_return: generated.report.mean_return,
        bytes: written.bytes,
        seed,
        threads: threads.max(1),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// `inspect`: the summary of any demo or recorded-episode file, as text (herd-record's
/// [`herd_record::Summary`] `Display`); an error names the file and the reason.
pub fn inspect_command(path: &Path) -> Result<String, DemoError> {
    Ok(herd_record::inspect(path)?.to_string())
}
