//! The public entry of training: [`train`] runs a [`Trainer`] in one process on a thread pool
//! of `training.threads` threads, [`train_workers`] the same as one of several workers;
//! [`resume`] and [`resume_workers`] continue a run from its state. The loop itself lives in
//! [`crate::trainer`].

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use herd_core::Env;
use serde::Serialize;

use crate::RunError;
use crate::agent::Explorer;
use crate::checkpoint::{self, FileWriter};
use crate::collective::{Collective, SingleProcess};
use crate::config::TrainConfig;
use crate::envs::{RunEnv, WORKER_SEED_STRIDE};
use crate::rollout::Rollouts;
use crate::trainer::Trainer;

/// Options of a run that are not part of the experiment.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Replace a run already in the run directory (its files are removed first).
    pub overwrite: bool,
    /// Raised (e.g. by a Ctrl-C handler), the run stops after the current cycle, writes its
    /// state and returns [`RunError::Interrupted`].
    pub stop: Option<Arc<AtomicBool>>,
    /// Test-only: called at named points of the loop (see [`Hook`]).
    pub hook: Hook,
    /// How files are written (tests inject failing writers).
    pub writer: FileWriter,
    /// Draw a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
    /// Start from the weights, optimiser and normaliser of this checkpoint.
    pub init_from: Option<PathBuf>,
    /// Data-parallel workers: seed every worker with `training.seed` instead of
    /// `training.seed + rank` (rank 0 is the same either way).
    pub same_seed_on_every_rank: bool,
}

/// A function the trainer calls at named points, for tests that kill or pause a run there:
/// `cycle` (after each cycle), `epoch.checkpoints` (checkpoints of an epoch written),
/// `epoch.files` (its log and plot written), `state.write` (the state's temporary file
/// complete, not yet renamed; with several workers, rank 0's file, once every other rank's
/// new file is complete), `epoch.state` (the epoch's state in place). Every worker calls it.
/// Not for production use: the default does nothing.
#[derive(Clone, Default)]
pub struct Hook(Option<Arc<HookFn>>);

/// The function of a [`Hook`].
pub type HookFn = dyn Fn(&str) + Send + Sync;

impl Hook {
    /// A hook calling `f` with the name of each point reached.
    pub fn new(f: Arc<HookFn>) -> Self {
        Hook(Some(f))
    }
    /// Calls the hook with the point's name.
    pub fn call(&self, point: &str) {
        if let Some(f) = &self.0 {
            f(point)
        }
    }
}

impl std::fmt::Debug for Hook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Hook(set)"
        } else {
            "Hook(none)"
        })
    }
}

/// The one-line summary of a run (`--json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TrainSummary {
    /// Test success rate of the last epoch; `None` ("no data") without test episodes.
    pub success_rate: Option<f64>,
    /// Mean test return of the last epoch; `None` without test episodes.
    pub mean_return: Option<f64>,
    /// Best test success rate over the measured epochs.
    pub best_success_rate: Option<f64>,
    /// Epochs completed.
    pub epochs: usize,
    /// Training episodes collected.
    pub episodes: u64,
    /// Environment steps taken, over all workers.
    pub env_steps: u64,
    /// Learner updates done.
    pub updates: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// The run directory written.
    pub run_dir: PathBuf,
}

/// Builds `n` environments with the reference worker seeds `base + stride · rank`.
pub(crate) fn build_rollouts(
    config: &TrainConfig,
    n: usize,
    base_seed: u64,
) -> Result<Rollouts, RunError> {
    let envs = (0..n)
        .map(|rank| {
            RunEnv::new(
                &config.env,
                base_seed.wrapping_add(WORKER_SEED_STRIDE * rank as u64),
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let action = envs[0].spec().action;
    let explorers = (0..n)
        .map(|_| Explorer::new(&config.exploration, action))
        .collect();
    Rollouts::new(envs, explorers, config.training.threads > 1)
}

/// Files a run creates in its directory (besides `epoch_NNNN.safetensors`, state files and
/// their temporary files): what `--overwrite` removes and what marks a directory as a run.
const RUN_FILES: [&str; 5] = [
    "config.toml",
    "progress.csv",
    "latest.safetensors",
    "best.safetensors",
    "learning_curve.png",
];

/// Whether `name` is a file a run writes.
fn is_run_file(name: &str) -> bool {
    let base = herd_record::temp::temporary_target(name).unwrap_or(name);
    RUN_FILES.contains(&base)
        || (base.starts_with("epoch_") && base.ends_with(".safetensors"))
        || (base.starts_with("state") && base.ends_with(".herd"))
}

/// The run files in `run_dir` (sorted), empty when it does not exist.
fn run_files(run_dir: &Path) -> Result<Vec<PathBuf>, RunError> {
    let entries = match std::fs::read_dir(run_dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => {
            return Err(RunError::Io {
                path: run_dir.to_path_buf(),
                action: "listing the run directory",
                source: e,
            });
        }
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter(|e| e.file_name().to_str().is_some_and(is_run_file))
        .map(|e| e.path())
        .collect();
    files.sort();
    Ok(files)
}

/// The rayon pool of `config.training.threads` threads.
pub(crate) fn thread_pool(config: &TrainConfig) -> Result<rayon::ThreadPool, RunError> {
    let threads = config.training.threads;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| RunError::ThreadPool { threads, source })
}

/// Trains as `config` says, writing everything into `run_dir`. A directory that already
/// holds a run is refused unless `options.overwrite` (then the old run's files are removed
/// first; other files are left alone). The state is written once before the first cycle, so
/// a run killed at any later point can be resumed. A run refused before that (demos, robot
/// or checkpoint for `init_from` that do not fit) leaves no run behind: the files it wrote are
/// removed, and the directory too if this call created it, so the same command can be run
/// again once the cause is fixed.
pub fn train(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
) -> Result<TrainSummary, RunError> {
    train_workers(config, run_dir, options, Box::new(SingleProcess))
}

/// [`train`] as the worker `collective.rank()` of `collective.size()` data-parallel workers
/// (every worker calls it with the same config); rank 0 alone checks, creates and writes
/// `run_dir` (each rank writes its own state file there, see [`crate::trainer`]).
pub fn train_workers(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
    collective: Box<dyn Collective>,
) -> Result<TrainSummary, RunError> {
    let rank0 = collective.rank() == 0;
    let created = rank0 && !run_dir.exists();
    if rank0 {
        let existing = run_files(run_dir)?;
        if !existing.is_empty() {
            if !options.overwrite {
                let names: Vec<String> = existing
                    .iter()
                    .take(3)
                    .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect();
                return Err(RunError::RunExists {
                    run_dir: run_dir.to_path_buf(),
                    found: names.join(", "),
                });
            }
            for file in &existing {
                std::fs::remove_file(file).map_err(|source| RunError::Io {
                    path: file.clone(),
                    action: "removing it (--overwrite)",
                    source,
                })?;
            }
        }
        std::fs::create_dir_all(run_dir).map_err(|source| RunError::Io {
            path: run_dir.to_path_buf(),
            action: "creating the run directory",
            source,
        })?;
        checkpoint::write_atomic_with(
            &run_dir.join("config.toml"),
            config.to_toml().as_bytes(),
            &options.writer,
            &|| {},
        )?;
    }
    thread_pool(config)?.install(|| {
        let started = Trainer::new(config, run_dir, options, collective).and_then(|mut t| {
            t.write_state()?;
            Ok(t)
        });
        match started {
            Ok(mut trainer) => trainer.run(),
            Err(e) => {
                if rank0 {
                    discard_unstarted(run_dir, created);
                }
                Err(e)
            }
        }
    })
}

/// Removes what a run refused before its first state file left in `run_dir` (its run files,
/// and the directory when `created` and empty). Best effort: the refusal is what the caller
/// reports, a file that cannot be removed only means a later run needs `--overwrite`.
fn discard_unstarted(run_dir: &Path, created: bool) {
    for file in run_files(run_dir).unwrap_or_default() {
        let _ = std::fs::remove_file(file);
    }
    if created {
        let _ = std::fs::remove_dir(run_dir);
    }
}

/// Continues the run in `run_dir` from its state file. `config` must equal the run's own
/// (`run_dir/config.toml`) except for `training.n_epochs`, which may grow; any other
/// difference is refused naming the field. The resumed run's log and checkpoints are the
/// bytes an uninterrupted run would have written (same thread count).
pub fn resume(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
) -> Result<TrainSummary, RunError> {
    resume_workers(config, run_dir, options, Box::new(SingleProcess))
}

/// [`resume`] as the worker `collective.rank()` of `collective.size()`: every worker
/// continues from its own state file (see [`Trainer::load_state`]); a run trained by another
/// number of workers is refused, naming both counts. Rank 0 alone rewrites `config.toml`
/// when `training.n_epochs` changed, once every state file was read.
pub fn resume_workers(
    config: &TrainConfig,
    run_dir: &Path,
    options: &RunOptions,
    mut collective: Box<dyn Collective>,
) -> Result<TrainSummary, RunError> {
    let file = run_dir.join("config.toml");
    let checked = TrainConfig::load(&file)
        .and_then(|original| check_resumable(&original, config, &file).map(|()| original));
    let agreed = collective.agree(checked.as_ref().map(|_| ()).map_err(ToString::to_string));
    let original = checked?;
    agreed?;
    let options = RunOptions {
        init_from: None,
        ..options.clone()
    };
    thread_pool(config)?.install(|| {
        let mut trainer = Trainer::new(config, run_dir, &options, collective)?;
        trainer.load_state()?;
        let extended = original.training.n_epochs != config.training.n_epochs;
        if extended && trainer.rank() == 0 {
            checkpoint::write_atomic_with(
                &file,
                config.to_toml().as_bytes(),
                &options.writer,
                &|| {},
            )?;
        }
        trainer.run()
    })
}

/// Refuses a config that differs from the run's in anything but `training.n_epochs`.
fn check_resumable(
    original: &TrainConfig,
    config: &TrainConfig,
    file: &Path,
) -> Result<(), RunError> {
    let mut a = original.clone();
    a.training.n_epochs = config.training.n_epochs;
    let (x, y): (toml::Value, toml::Value) = (
        toml::Value::try_from(&a).expect("configs serialise"),
        toml::Value::try_from(config).expect("configs serialise"),
    );
    if let Some((field, was, now)) = first_difference(&x, &y, "") {
        return Err(RunError::ResumeMismatch {
            file: file.to_path_buf(),
            field,
            was,
            now,
        });
    }
    Ok(())
}

/// The first dotted path at which two TOML values differ, with both values.
fn first_difference(
    a: &toml::Value,
    b: &toml::Value,
    path: &str,
) -> Option<(String, String, String)> {
    let show = |v: Option<&toml::Value>| v.map_or("absent".to_string(), |v| v.to_string());
    match (a, b) {
        (toml::Value::Table(x), toml::Value::Table(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for key in keys {
                let sub = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                match (x.get(key), y.get(key)) {
                    (Some(p), Some(q)) => {
                        if let Some(d) = first_difference(p, q, &sub) {
                            return Some(d);
                        }
                    }
                    (p, q) => return Some((sub, show(p), show(q))),
                }
            }
            None
        }
        _ if a == b => None,
        _ => Some((path.to_string(), show(Some(a)), show(Some(b)))),
    }
}
