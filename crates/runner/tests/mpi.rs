//! Data-parallel workers over MPI, with two ranks (feature `mpi`; `.ci/run` runs it when an
//! MPI library is installed).
//!
//! This test binary is its own worker: run by `cargo test`, it launches itself under
//! `mpirun -n 2` once per scenario (the scenario named in `HERD_MPI_SCENARIO`), then checks
//! what the ranks wrote and printed. Each scenario takes well under a second of work.
//!
//! * `weights`: ranks start from different weights; after broadcasting rank 0's state and
//!   K synced updates on different batches, every rank holds the same bytes; a second job
//!   writes the same bytes again.
//! * `gradient`: the gradient averaged over two ranks' half-batches equals the gradient of
//!   one process on the whole batch.
//! * `sums`: `sum_f64`, `average` of a short buffer and `agree` on success.
//! * `fail`: a rank that reports an error stops both, and both name it.
//! * `die`: a rank that exits without a word does not leave the other waiting.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use herd_core::Batch;
use herd_learner::{Ddpg, DdpgConfig, TensorData, TensorMap};
use herd_runner::collective::mpi::{MpiCollective, MpiSession};
use herd_runner::collective::{Collective, broadcast_tensors};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SCENARIO_VAR: &str = "HERD_MPI_SCENARIO";
const OUT_VAR: &str = "HERD_MPI_OUT";
/// Longest a two-rank job may take before the test calls it hung.
const JOB_TIMEOUT: Duration = Duration::from_secs(120);
/// Synced updates of the `weights` scenario.
const K_UPDATES: usize = 5;

fn config(seed: u64) -> DdpgConfig {
    let mut c = DdpgConfig::reference(5, 2, 2, 50);
    c.hidden = vec![16, 12];
    c.batch_capacity = 32;
    c.seed = seed;
    c
}

fn random_batch(c: &DdpgConfig, rows: usize, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut b = Batch::with_capacity(c.observation_dim, c.goal_dim, c.action_dim, rows);
    for _ in 0..rows {
        for _ in 0..c.observation_dim {
            b.observations.push(rng.random_range(-1.0..1.0));
            b.next_observations.push(rng.random_range(-1.0..1.0));
        }
        for _ in 0..c.goal_dim {
            b.desired_goals.push(rng.random_range(-1.0..1.0));
        }
        for _ in 0..c.action_dim {
            b.actions.push(rng.random_range(-1.0..1.0));
        }
        b.rewards
            .push(if rng.random_bool(0.2) { 0.0 } else { -1.0 });
        b.terminated.push(0.0);
        b.is_demo.push(false);
    }
    b
}

/// Rows `range` of `b` as a batch of their own.
fn rows_of(b: &Batch, c: &DdpgConfig, range: std::ops::Range<usize>) -> Batch {
    let (o, g, a) = (c.observation_dim, c.goal_dim, c.action_dim);
    let mut out = Batch::with_capacity(o, g, a, range.len());
    out.observations
        .extend_from_slice(&b.observations[range.start * o..range.end * o]);
    out.next_observations
        .extend_from_slice(&b.next_observations[range.start * o..range.end * o]);
    out.desired_goals
        .extend_from_slice(&b.desired_goals[range.start * g..range.end * g]);
    out.actions
        .extend_from_slice(&b.actions[range.start * a..range.end * a]);
    out.rewards.extend_from_slice(&b.rewards[range.clone()]);
    out.terminated
        .extend_from_slice(&b.terminated[range.clone()]);
    out.is_demo.extend_from_slice(&b.is_demo[range]);
    out
}

/// Every tensor's name and bytes, in name order.
fn state_bytes(map: &TensorMap) -> Vec<u8> {
    let mut out = Vec::new();
    for (name, tensor) in map {
        out.extend_from_slice(name.as_bytes());
        match &tensor.data {
            TensorData::F32(v) => v.iter().for_each(|x| out.extend(x.to_le_bytes())),
            TensorData::F64(v) => v.iter().for_each(|x| out.extend(x.to_le_bytes())),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// The ranks' side.

/// Runs `scenario` on this rank; an error names the rank.
fn worker(scenario: &str, out: &Path) -> Result<(), String> {
    let (_session, mut mpi) = MpiSession::init().map_err(|e| format!("rank ?: {e}"))?;
    let rank = mpi.rank();
    run_scenario(&mut mpi, scenario, out).map_err(|e| format!("rank {rank}: {e}"))
}

fn run_scenario(mpi: &mut MpiCollective, scenario: &str, out: &Path) -> Result<(), String> {
    let rank = mpi.rank();
    if mpi.size() != 2 && scenario != "sums" {
        return Err(format!("expected 2 ranks, got {}", mpi.size()));
    }
    match scenario {
        "weights" => {
            // Different seeds: the ranks' initial weights differ until rank 0's are broadcast.
            let mut ddpg = Ddpg::new(config(3 + rank as u64)).map_err(|e| e.to_string())?;
            let mut state = ddpg.export_tensors();
            std::fs::write(out.join(format!("initial{rank}.bin")), state_bytes(&state))
                .map_err(|e| e.to_string())?;
            broadcast_tensors(mpi, &mut state);
            ddpg.import_tensors(&state).map_err(|e| e.to_string())?;
            let c = config(0);
            for k in 0..K_UPDATES {
                // Each rank learns from its own data, as each has its own rollouts.
                let b = random_batch(&c, 16, 100 * rank as u64 + k as u64);
                ddpg.update_synced(&b, false, mpi)
                    .map_err(|e| e.to_string())?;
                ddpg.update_target();
            }
            std::fs::write(
                out.join(format!("final{rank}.bin")),
                state_bytes(&ddpg.export_tensors()),
            )
            .map_err(|e| e.to_string())?;
            println!("rank {rank}: weights written");
        }
        "gradient" => {
            let c = config(7);
            let full = random_batch(&c, 32, 9);
            let mut ddpg = Ddpg::new(c.clone()).map_err(|e| e.to_string())?;
            ddpg.compute_gradients(&full, false)
                .map_err(|e| e.to_string())?;
            let (critic_full, actor_full) = (
                ddpg.critic_gradient().to_vec(),
                ddpg.actor_gradient().to_vec(),
            );
            let half = rows_of(&full, &c, 16 * rank..16 * (rank + 1));
            ddpg.compute_gradients(&half, false)
                .map_err(|e| e.to_string())?;
            let (mut critic, mut actor) = (
                ddpg.critic_gradient().to_vec(),
                ddpg.actor_gradient().to_vec(),
            );
            let own_critic = critic.clone();
            use herd_learner::GradientSync;
            mpi.average(&mut critic);
            mpi.average(&mut actor);
            let worst = |a: &[f32], b: &[f32]| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).abs() / (1e-3 + y.abs()))
                    .fold(0.0f32, f32::max)
            };
            let (e_critic, e_actor) = (worst(&critic, &critic_full), worst(&actor, &actor_full));
            let moved = worst(&own_critic, &critic_full);
            println!(
                "rank {rank}: gradient error critic {e_critic:e} actor {e_actor:e}; \
                 own half-batch vs whole {moved:e}"
            );
            if e_critic > 1e-4 || e_actor > 1e-4 {
                return Err(format!(
                    "averaged gradient differs from the whole batch's: critic {e_critic:e}, \
                     actor {e_actor:e}"
                ));
            }
            if moved < 1e-2 {
                return Err(format!(
                    "the half-batches' gradients are too close to the whole batch's ({moved:e}) \
                     for the comparison to mean anything"
                ));
            }
            println!("rank {rank}: gradient ok");
        }
        "sums" => {
            // Any number of ranks (the launcher runs 2); 3 values, so slices are padded.
            let n = mpi.size() as f64;
            let mut v = vec![rank as f64 + 0.5, 10.0 * rank as f64, 1e-17];
            mpi.sum_f64(&mut v);
            let expected = [n * n / 2.0, 5.0 * n * (n - 1.0), n * 1e-17];
            if v.iter()
                .zip(&expected)
                .any(|(a, b)| (a - b).abs() > 1e-12 * b.abs())
            {
                return Err(format!("sum_f64 gave {v:?}, expected {expected:?}"));
            }
            let mut g: Vec<f32> = (0..7).map(|i| (i * (rank + 1)) as f32).collect();
            use herd_learner::GradientSync;
            mpi.average(&mut g);
            let mean_factor = (n + 1.0) / 2.0;
            for (i, x) in g.iter().enumerate() {
                if (*x as f64 - i as f64 * mean_factor).abs() > 1e-5 {
                    return Err(format!("average gave {g:?}"));
                }
            }
            mpi.agree(Ok(()))
                .map_err(|e| format!("agree on success: {e}"))?;
            println!("rank {rank}: sums ok");
        }
        "fail" => {
            let outcome = if rank == 1 {
                Err("the environment exploded at step 7".to_string())
            } else {
                Ok(())
            };
            if let Err(e) = mpi.agree(outcome) {
                // Each rank reports before any exits: mpirun ends the job at the first
                // non-zero exit, which could kill the other rank before it prints (seen on a
                // loaded machine).
                report(&format!("rank {rank}: {e}"));
                mpi.barrier();
                return Err("stopped after the failure was agreed".into());
            }
            return Err("agree returned Ok although rank 1 failed".into());
        }
        "die" => {
            if rank == 1 {
                // Gone without MPI_Finalize, as a crash would be.
                std::process::exit(7);
            }
            // Rank 0 waits for a rank that never comes; the launcher must end the job.
            mpi.agree(Ok(())).map_err(|e| e.to_string())?;
            return Err("agree returned although rank 1 is gone".into());
        }
        other => return Err(format!("unknown scenario {other}")),
    }
    Ok(())
}

/// Writes `line` to stderr in one write, so that mpirun does not interleave the ranks' lines
/// mid-line (`eprintln!` may write a formatted line in several pieces).
fn report(line: &str) {
    use std::io::Write;
    let _ = std::io::stderr().write_all(format!("{line}\n").as_bytes());
}

// ---------------------------------------------------------------------------------------
// The launcher's side.

struct Job {
    success: bool,
    stdout: String,
    stderr: String,
}

/// `mpirun -n 2` of this binary with `scenario`; `Err` if it did not end in time.
fn run_job(scenario: &str, out: &Path) -> Result<Job, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let version = Command::new("mpirun")
        .arg("--version")
        .output()
        .map_err(|e| format!("mpirun not found ({e}); the mpi feature needs an MPI library"))?;
    let open_mpi = String::from_utf8_lossy(&version.stdout).contains("Open MPI");
    let mut cmd = Command::new("mpirun");
    if open_mpi {
        // Two ranks even on a machine with fewer free slots; CI runs as root, which Open
        // MPI refuses without the flag (harmless for other users).
        cmd.args(["--oversubscribe", "--allow-run-as-root"]);
    }
    cmd.args(["-n", "2"])
        .arg(&exe)
        .env(SCENARIO_VAR, scenario)
        .env(OUT_VAR, out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().map_err(|e| format!("spawning mpirun: {e}"))?;
    let mut stdout = child.stdout.take().expect("piped");
    let mut stderr = child.stderr.take().expect("piped");
    let out_reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).ok();
        s
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        stderr.read_to_string(&mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            break status;
        }
        if start.elapsed() > JOB_TIMEOUT {
            child.kill().ok();
            child.wait().ok();
            return Err(format!(
                "scenario {scenario}: mpirun still running after {JOB_TIMEOUT:?} (hung)"
            ));
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Ok(Job {
        success: status.success(),
        stdout: out_reader.join().unwrap_or_default(),
        stderr: err_reader.join().unwrap_or_default(),
    })
}

fn read(path: PathBuf) -> Result<Vec<u8>, String> {
    std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))
}

fn check(name: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let out = dir.path();
    let ok = |job: &Job, scenario: &str| {
        if job.success {
            Ok(())
        } else {
            Err(format!(
                "scenario {scenario} failed\n--- stdout\n{}\n--- stderr\n{}",
                job.stdout, job.stderr
            ))
        }
    };
    match name {
        "weights_identical_on_every_rank_after_k_updates" => {
            let job = run_job("weights", out)?;
            ok(&job, "weights")?;
            let (i0, i1) = (
                read(out.join("initial0.bin"))?,
                read(out.join("initial1.bin"))?,
            );
            if i0 == i1 {
                return Err("the ranks started from the same weights: nothing was tested".into());
            }
            let (f0, f1) = (read(out.join("final0.bin"))?, read(out.join("final1.bin"))?);
            if f0 != f1 {
                return Err(format!(
                    "weights differ between ranks after {K_UPDATES} updates"
                ));
            }
            if f0 == i0 {
                return Err("the weights did not move".into());
            }
        }
        "two_jobs_write_the_same_bytes" => {
            let first = tempfile::tempdir().map_err(|e| e.to_string())?;
            ok(&run_job("weights", first.path())?, "weights")?;
            ok(&run_job("weights", out)?, "weights")?;
            for rank in 0..2 {
                let file = format!("final{rank}.bin");
                if read(first.path().join(&file))? != read(out.join(&file))? {
                    return Err(format!("{file} differs between two identical jobs"));
                }
            }
        }
        "averaged_gradient_is_the_whole_batch_gradient" => {
            let job = run_job("gradient", out)?;
            ok(&job, "gradient")?;
            for rank in 0..2 {
                if !job.stdout.contains(&format!("rank {rank}: gradient ok")) {
                    return Err(format!("rank {rank} did not report:\n{}", job.stdout));
                }
            }
        }
        "sums_and_agreement" => {
            let job = run_job("sums", out)?;
            ok(&job, "sums")?;
            for rank in 0..2 {
                if !job.stdout.contains(&format!("rank {rank}: sums ok")) {
                    return Err(format!("rank {rank} did not report:\n{}", job.stdout));
                }
            }
        }
        "a_failing_rank_stops_every_rank_naming_it" => {
            let job = run_job("fail", out)?;
            if job.success {
                return Err("the job succeeded although rank 1 failed".into());
            }
            let expected = "worker 1 failed: the environment exploded at step 7";
            for rank in 0..2 {
                let line = format!("rank {rank}: {expected}");
                if !job.stderr.contains(&line) {
                    return Err(format!("no `{line}` in stderr:\n{}", job.stderr));
                }
            }
        }
        "a_rank_that_dies_ends_the_job" => {
            let job = run_job("die", out)?;
            if job.success {
                return Err("the job succeeded although rank 1 died".into());
            }
            if job.stdout.contains("agree returned") || job.stderr.contains("agree returned") {
                return Err(format!("rank 0 went on past a dead rank:\n{}", job.stderr));
            }
        }
        other => return Err(format!("unknown test {other}")),
    }
    Ok(())
}

const TESTS: &[&str] = &[
    "weights_identical_on_every_rank_after_k_updates",
    "two_jobs_write_the_same_bytes",
    "averaged_gradient_is_the_whole_batch_gradient",
    "sums_and_agreement",
    "a_failing_rank_stops_every_rank_naming_it",
    "a_rank_that_dies_ends_the_job",
];

fn main() -> ExitCode {
    if let Ok(scenario) = std::env::var(SCENARIO_VAR) {
        let out = PathBuf::from(std::env::var(OUT_VAR).unwrap_or_default());
        return match worker(&scenario, &out) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                report(&e);
                ExitCode::FAILURE
            }
        };
    }
    // Launcher: `cargo test` passes harness flags and maybe a name filter; honour the filter.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let mut passed = 0;
    let mut failed = 0;
    for name in TESTS {
        if filter.as_deref().is_some_and(|f| !name.contains(f)) {
            continue;
        }
        let start = Instant::now();
        match check(name) {
            Ok(()) => {
                passed += 1;
                println!(
                    "test {name} ... ok ({:.1} s)",
                    start.elapsed().as_secs_f64()
                );
            }
            Err(e) => {
                failed += 1;
                println!("test {name} ... FAILED\n{e}");
            }
        }
    }
    println!("mpi: {passed} passed, {failed} failed");
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
