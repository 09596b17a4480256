//! `cargo xtask train --workers N`: data-parallel training over MPI ranks.
//!
//! Three ways a `train` process starts:
//!
//! * **Alone** (no launcher around it, `--workers` absent or 1): one process,
//!   [`SingleProcess`].
//! * **Launcher** (no launcher around it, `--workers N` with N > 1): it starts
//!   `mpirun -n N` of this same binary with the same arguments on the local machine, waits,
//!   and exits as the job did. With Open MPI it adds `--oversubscribe` when N exceeds the
//!   cores (Open MPI refuses more ranks than cores otherwise), `--allow-run-as-root` when run
//!   as root (Open MPI refuses root otherwise) and `--bind-to none` (Open MPI binds each rank
//!   to one core by default, which would put all of a rank's threads on that core), and sets
//!   `OMPI_MCA_mpi_yield_when_idle=1` unless it is set when the ranks' threads outnumber the
//!   cores (waiting ranks then yield their core instead of spinning; with a core per thread
//!   they spin, the faster wait).
//! * **Rank** (under `mpirun`, started by the launcher or by a user with a hostfile): it joins
//!   `MPI_COMM_WORLD` through `MpiCollective`; `--workers`, if given, must equal the world
//!   size. The launcher is recognised by the variables it sets (`OMPI_COMM_WORLD_SIZE` for
//!   Open MPI, `PMI_SIZE` for MPICH's Hydra and Slurm's PMI).
//!
//! A rank that dies ends the job: Open MPI's `mpirun` kills every other rank as soon as one
//! exits with a non-zero status (or without finalising MPI) and names it; the launcher then
//! exits non-zero.

use anyhow::{Context, Result, bail};
use herd_runner::collective::{Collective, SingleProcess};

/// What keeps MPI up while this process trains (nothing for one process); drop it after
/// the collective, on this thread.
pub struct Session {
    #[cfg(feature = "mpi")]
    _mpi: Option<herd_runner::collective::mpi::MpiSession>,
}

impl Session {
    fn none() -> Self {
        Session {
            #[cfg(feature = "mpi")]
            _mpi: None,
        }
    }
}

/// Where this process stands.
pub enum Role {
    /// This process trains: alone, or as one rank of an MPI job.
    Train(Box<dyn Collective>, Session),
    /// This process launched `mpirun`, which has finished successfully.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    Launched,
}

/// The world size the MPI launcher around this process announced, if any.
fn launcher_world_size() -> Result<Option<usize>> {
    for var in ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"] {
        if let Ok(value) = std::env::var(var) {
            let size = value
                .parse::<usize>()
                .with_context(|| format!("{var}={value}: not a process count"))?;
            return Ok(Some(size));
        }
    }
    Ok(None)
}

/// Sets up the workers of `cargo xtask train` (see the module header). `args` are this
/// process's arguments after the program name, passed on unchanged to every rank.
pub fn start(workers: Option<usize>, threads: usize, args: &[String]) -> Result<Role> {
    if workers == Some(0) {
        bail!("--workers must be positive");
    }
    match launcher_world_size()? {
        Some(size) => {
            if let Some(n) = workers
                && n != size
            {
                bail!("--workers {n}, but the MPI launcher started {size} processes");
            }
            join(size)
        }
        None => match workers {
            None | Some(1) => Ok(Role::Train(Box::new(SingleProcess), Session::none())),
            Some(n) => launch(n, threads, args),
        },
    }
}

#[cfg(feature = "mpi")]
fn join(size: usize) -> Result<Role> {
    let (session, mpi) = herd_runner::collective::mpi::MpiSession::init()
        .context("starting MPI for data-parallel training")?;
    if mpi.size() != size {
        bail!(
            "the MPI launcher announced {size} processes, but MPI_COMM_WORLD has {}",
            mpi.size()
        );
    }
    Ok(Role::Train(
        Box::new(mpi),
        Session {
            _mpi: Some(session),
        },
    ))
}

#[cfg(not(feature = "mpi"))]
fn join(size: usize) -> Result<Role> {
    if size == 1 {
        return Ok(Role::Train(Box::new(SingleProcess), Session::none()));
    }
    bail!(
        "started by an MPI launcher with {size} processes, but this xtask was built without \
         the `mpi` feature (build it with `cargo build --release -p xtask --features mpi`)"
    )
}

/// Runs `step` on one rank after the other (rank 0 first), every rank waiting for the
/// previous one: for work that must not race on a shared file system (generating a missing
/// demo file), and that ranks on machines without a shared file system do for themselves.
/// Any rank's error stops every rank, naming it.
pub fn in_rank_order(
    collective: &mut dyn Collective,
    mut step: impl FnMut() -> Result<()>,
) -> Result<()> {
    for turn in 0..collective.size() {
        let outcome = if turn == collective.rank() {
            step().map_err(|e| crate::output::error_chain(&e))
        } else {
            Ok(())
        };
        collective.agree(outcome)?;
    }
    Ok(())
}

/// Whether this process runs as root (Open MPI's `mpirun` refuses root without a flag).
#[cfg(feature = "mpi")]
fn running_as_root() -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        // /proc/self belongs to the process's effective user (Linux).
        std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0)
    }
    #[cfg(not(unix))]
    {
        false
    }
}

/// Open MPI's switch that makes waiting ranks yield the processor.
#[cfg(any(feature = "mpi", test))]
const YIELD_VAR: &str = "OMPI_MCA_mpi_yield_when_idle";

/// The `mpirun` command line that starts `n` ranks of `exe` with `args` on this machine.
#[cfg(any(feature = "mpi", test))]
fn mpirun_command(
    n: usize,
    threads: usize,
    open_mpi: bool,
    as_root: bool,
    cores: usize,
    exe: &std::path::Path,
    args: &[String],
) -> std::process::Command {
    let mut cmd = std::process::Command::new("mpirun");
    if open_mpi {
        if n > cores {
            cmd.arg("--oversubscribe");
        }
        if as_root {
            cmd.arg("--allow-run-as-root");
        }
        cmd.args(["--bind-to", "none"]);
        // When the ranks' threads outnumber the cores, a rank waiting for the others gives
        // its core away instead of spinning (4 ranks on 2 cores: spinning ranks burn the time
        // slices the others need). With a core per thread, spinning is the faster wait: one
        // epoch of 2 ranks × 1 thread on 2 cores took 17.6 s spinning and 38.4 s yielding
        // (README). The user's own setting wins.
        if n * threads > cores && std::env::var_os(YIELD_VAR).is_none() {
            cmd.env(YIELD_VAR, "1");
        }
    }
    cmd.arg("-n").arg(n.to_string()).arg(exe).args(args);
    cmd
}

#[cfg(feature = "mpi")]
fn launch(n: usize, threads: usize, args: &[String]) -> Result<Role> {
    let version = std::process::Command::new("mpirun")
        .arg("--version")
        .output()
        .context("--workers runs `mpirun`, which is not on PATH (install Open MPI or MPICH)")?;
    let open_mpi = String::from_utf8_lossy(&version.stdout).contains("Open MPI");
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    if n * threads > cores {
        crate::output::eprint(format_args!(
            "note: {n} workers with {threads} thread(s) each on {cores} cores: \
             oversubscribed, the ranks share the cores"
        ));
    }
    let exe = std::env::current_exe().context("locating this executable for mpirun")?;
    let mut cmd = mpirun_command(n, threads, open_mpi, running_as_root(), cores, &exe, args);
    let status = cmd.status().with_context(|| format!("running {cmd:?}"))?;
    if !status.success() {
        bail!("mpirun -n {n} ended with {status} (the failing rank's error is printed above)");
    }
    Ok(Role::Launched)
}

#[cfg(not(feature = "mpi"))]
fn launch(n: usize, _threads: usize, _args: &[String]) -> Result<Role> {
    bail!(
        "--workers {n} needs the `mpi` feature: \
         `cargo run --release -p xtask --features mpi -- train --workers {n} …`"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(cmd: &std::process::Command) -> Vec<String> {
        cmd.get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn open_mpi_gets_its_flags_only_when_they_apply() {
        let exe = std::path::Path::new("/bin/xtask");
        let args = vec!["train".to_string(), "--workers".into(), "4".into()];
        let w = words(&mpirun_command(4, 1, true, true, 2, exe, &args));
        assert_eq!(
            w,
            [
                "--oversubscribe",
                "--allow-run-as-root",
                "--bind-to",
                "none",
                "-n",
                "4",
                "/bin/xtask",
                "train",
                "--workers",
                "4"
            ]
        );
        let yields = |n, threads| {
            mpirun_command(n, threads, true, true, 2, exe, &args)
                .get_envs()
                .any(|(k, v)| k == YIELD_VAR && v.is_some_and(|v| v == "1"))
        };
        let unset = std::env::var_os(YIELD_VAR).is_none();
        // Waiting ranks yield only when the threads outnumber the cores.
        assert_eq!(yields(4, 1), unset);
        assert_eq!(yields(2, 2), unset);
        assert!(!yields(2, 1));
        let w = words(&mpirun_command(2, 1, true, false, 2, exe, &args));
        assert!(!w.contains(&"--oversubscribe".to_string()));
        assert!(!w.contains(&"--allow-run-as-root".to_string()));
        // MPICH's Hydra takes none of Open MPI's flags.
        let w = words(&mpirun_command(4, 1, false, true, 2, exe, &args));
        assert_eq!(w[..3], ["-n", "4", "/bin/xtask"]);
    }
}
