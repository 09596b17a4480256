//! `cargo xtask train --workers 2` end to end (feature `mpi`; `.ci/run` runs it when an MPI
//! library is installed): the launcher starts `mpirun -n 2` of xtask itself, rank 0 alone
//! prints the summary, two runs give the same bytes, and two workers learn otherwise than one.
//!
//! Resume and faults: a 2-worker DDPG run and a 2-worker TD3 run, SIGKILLed as a whole
//! (the launcher, mpirun and every rank at once) once in the middle of a state set (rank 1's new file
//! complete, rank 0's not yet in place) and once after epoch 1's set, continue with
//! `--resume --workers 2` to the bytes of an uninterrupted 2-worker run; a resume with 1 or 3
//! workers is refused naming both counts. A rank killed alone, and a rank whose state write
//! fails, end the whole job naming that rank; what was written stays loadable and the run
//! resumes to the same bytes. The kill points are reached through the test-only
//! `HERD_TEST_PAUSE_AT` / `HERD_TEST_PAUSE_RANK` hook of `xtask train`.

mod common;

use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{Lines, assert_same_run, csv_without_wall_time};

const PENDULUM_TINY: &str = r#"
[env]
kind = "pendulum"
[algo]
kind = "ddpg"
hidden = [32, 32]
polyak = 0.99
target_update = "update"
action_l2 = 0.0
clip_target = false
[her]
strategy = "none"
[exploration]
noise_eps = 0.1
random_eps = 0.1
warmup_steps = 200
[training]
n_epochs = 2
n_cycles = 2
n_envs = 2
n_batches = 20
batch_size = 64
n_test_rollouts = 2
seed = 3
save_every = 1
"#;

fn train(config: &Path, run_dir: &Path, workers: usize) -> (String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .arg("train")
        .arg("--config")
        .arg(config)
        .arg("--run-dir")
        .arg(run_dir)
        .args([
            "--workers",
            &workers.to_string(),
            "--threads",
            "1",
            "--json",
        ])
        .output()
        .expect("running xtask");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(
        out.status.success(),
        "xtask train --workers {workers} failed\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
    );
    (stdout, stderr)
}

#[test]
fn two_worker_runs_are_identical_and_written_once() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tiny.toml");
    std::fs::write(&config, PENDULUM_TINY).unwrap();
    let (a, b, single) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("single"),
    );
    let (stdout, _) = train(&config, &a, 2);
    // One summary line: rank 0's.
    let summaries: Vec<&str> = stdout.lines().filter(|l| l.starts_with('{')).collect();
    assert_eq!(summaries.len(), 1, "expected one JSON summary:\n{stdout}");
    let summary: serde_json::Value = serde_json::from_str(summaries[0]).unwrap();
    train(&config, &b, 2);
    for file in [
        "latest.safetensors",
        "best.safetensors",
        "epoch_0001.safetensors",
    ] {
        let (x, y) = (
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
        );
        assert!(x == y, "{file} differs between two 2-worker runs");
    }
    assert_eq!(csv_without_wall_time(&a), csv_without_wall_time(&b));
    // Rank 0 is seeded as the single process is, and logs its own steps (as the reference
    // logs per-worker figures): the same counts, but other weights, since rank 1's gradients
    // and normaliser sums were averaged in.
    let (single_out, _) = train(&config, &single, 1);
    let single_summary: serde_json::Value = serde_json::from_str(
        single_out
            .lines()
            .find(|l| l.starts_with('{'))
            .expect("a JSON summary"),
    )
    .unwrap();
    assert_eq!(summary["env_steps"], single_summary["env_steps"]);
    assert_eq!(summary["updates"], single_summary["updates"]);
    assert!(
        std::fs::read(a.join("latest.safetensors")).unwrap()
            != std::fs::read(single.join("latest.safetensors")).unwrap(),
        "2 workers trained exactly as 1"
    );
}

#[test]
fn workers_must_match_the_launchers_world() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tiny.toml");
    std::fs::write(&config, PENDULUM_TINY).unwrap();
    let version = Command::new("mpirun").arg("--version").output().unwrap();
    let mut mpirun = Command::new("mpirun");
    if String::from_utf8_lossy(&version.stdout).contains("Open MPI") {
        mpirun.args(["--oversubscribe", "--allow-run-as-root"]);
    }
    let out = mpirun
        .args(["-n", "2"])
        .arg(env!("CARGO_BIN_EXE_xtask"))
        .arg("train")
        .arg("--config")
        .arg(&config)
        .arg("--run-dir")
        .arg(dir.path().join("run"))
        .args(["--workers", "3", "--json"])
        .output()
        .expect("running mpirun");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--workers 3, but the MPI launcher started 2 processes"),
        "{stderr}"
    );
    assert!(
        !dir.path().join("run").exists(),
        "a mismatched job wrote a run"
    );
}

/// `PENDULUM_TINY` with three epochs (and TD3 when `td3`).
fn three_epochs(td3: bool) -> String {
    let mut c = PENDULUM_TINY.replace("n_epochs = 2", "n_epochs = 3");
    if td3 {
        c = c.replace("kind = \"ddpg\"", "kind = \"ddpg\"\ntd3 = true");
    }
    c
}

fn xtask(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.args(args);
    c
}

fn fresh_args<'a>(config: &'a str, dir: &'a str) -> Vec<&'a str> {
    vec![
        "train",
        "--config",
        config,
        "--run-dir",
        dir,
        "--workers",
        "2",
        "--threads",
        "1",
        "--json",
    ]
}

fn resume_args(dir: &str, workers: usize) -> Vec<String> {
    let mut v: Vec<String> = ["train", "--resume", dir, "--threads", "1", "--json"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if workers != 1 {
        v.extend(["--workers".to_string(), workers.to_string()]);
    }
    v
}

/// Longest a short job may take before the test calls it hung.
const JOB_TIMEOUT: Duration = Duration::from_secs(300);

/// Runs `cmd` to its end (in its own session, killed as a whole after
/// [`JOB_TIMEOUT`]); returns whether it succeeded and its stderr.
fn finish(mut cmd: Command) -> (bool, String) {
    let mut child = own_session(&mut cmd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawning xtask");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stderr.read_to_string(&mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > JOB_TIMEOUT {
            kill_job(&child);
            child.wait().ok();
            panic!("{cmd:?} still running after {JOB_TIMEOUT:?} (hung)");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    (status.success(), reader.join().unwrap_or_default())
}

/// Starts every job in a session of its own: Open MPI's `mpirun` puts each rank into a
/// process group of its own, but they all stay in the launcher's session.
fn own_session(cmd: &mut Command) -> &mut Command {
    // SAFETY: setsid(2) is async-signal-safe and touches no memory of the parent.
    unsafe {
        cmd.pre_exec(|| {
            libc::setsid();
            Ok(())
        })
    }
}

/// The live (not zombie) processes of session `sid`, from `/proc`.
fn session_members(sid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // After the command in parentheses: state, ppid, pgrp, session, …
        let Some((_, rest)) = stat.rsplit_once(')') else {
            continue;
        };
        let fields: Vec<&str> = rest.split_whitespace().collect();
        if fields.len() > 3 && fields[0] != "Z" && fields[3] == sid.to_string() {
            out.push(pid);
        }
    }
    out
}

/// SIGKILLs every process of the job (the launcher, mpirun and every rank) at once.
fn kill_job(child: &std::process::Child) {
    for pid in session_members(child.id()) {
        // SAFETY: kill(2) of one process; no memory is involved.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGKILL);
        }
    }
}

/// Starts `args` (with `env`) in its own session and waits (at most [`common::WAIT`]) for
/// the first `herd-test: paused at <point>` line; returns the job, that line and the rest of
/// its stderr (kept open: the job would die of a closed pipe otherwise). A job that ends or
/// stays silent first is killed and the test fails with what it printed.
fn start_until_paused(
    args: &[String],
    env: &[(&str, String)],
    point: &str,
) -> (std::process::Child, String, Lines) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_xtask"));
    own_session(&mut cmd)
        .args(args)
        .envs(env.iter().map(|(k, v)| (k, v)))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("spawning xtask");
    let mut stderr = Lines::new(child.stderr.take().unwrap());
    let prefix = format!("herd-test: paused at {point}");
    match stderr.wait_until(|line| line.trim_end().starts_with(&prefix)) {
        Ok(line) => (child, line.trim_end().to_string(), stderr),
        Err(report) => {
            kill_job(&child);
            let status = child.wait().unwrap();
            panic!("{args:?} ({status}) did not pause at {point}: {report}");
        }
    }
}

/// Runs `args` until a rank pauses at the `n`-th `point`, then SIGKILLs the whole job (the
/// launcher, mpirun and every rank) and waits until they are gone.
fn kill_job_at(args: &[String], point: &str, n: usize) {
    let (mut child, _, stderr) = start_until_paused(
        args,
        &[("HERD_TEST_PAUSE_AT", format!("{point}:{n}"))],
        point,
    );
    kill_job(&child);
    child.wait().unwrap();
    wait_job_gone(child.id());
    drop(stderr);
}

/// Waits for a job to end (killing its group and failing with `hung` after [`JOB_TIMEOUT`])
/// and for all its processes to be gone; returns its status and the rest of its stderr.
fn wait_for(
    mut child: std::process::Child,
    stderr: Lines,
    hung: &str,
) -> (std::process::ExitStatus, String) {
    let status = common::wait_bounded(&mut child, JOB_TIMEOUT, |c| kill_job(c), hung);
    wait_job_gone(child.id());
    (status, stderr.rest())
}

/// Waits until no process of the job's session `sid` is left (the ranks may outlive mpirun
/// by a moment).
fn wait_job_gone(sid: u32) {
    let start = Instant::now();
    while !session_members(sid).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "processes of session {sid} still alive: {:?}",
            session_members(sid)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn owned(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn reference_run(config: &Path, dir: &Path) {
    let (c, d) = (config.to_str().unwrap(), dir.to_str().unwrap());
    let (ok, stderr) = finish(xtask(&fresh_args(c, d)));
    assert!(ok, "the reference run failed:\n{stderr}");
}

fn sigkill_and_resume(td3: bool) {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("pendulum.toml");
    std::fs::write(&config, three_epochs(td3)).unwrap();
    let reference = tmp.path().join("reference");
    reference_run(&config, &reference);
    let killed = tmp.path().join("killed");
    let (c, k) = (config.to_str().unwrap(), killed.to_str().unwrap());
    // The third state write of rank 0 is epoch 1's (after the start's and epoch 0's): rank
    // 1's new file is complete, rank 0's is not in place, so the set of epoch 0 must be used.
    kill_job_at(&owned(&fresh_args(c, k)), "state.write", 3);
    assert!(
        killed.join("state.rank1.next.herd").exists(),
        "the kill did not fall between the ranks' writes: {:?}",
        common::files(&killed)
    );
    // Resumed, then killed again once epoch 1's set is in place.
    kill_job_at(&resume_args(k, 2), "epoch.state", 1);
    let (ok, stderr) = finish(xtask(
        &resume_args(k, 2)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    ));
    assert!(ok, "the final resume failed:\n{stderr}");
    assert_same_run(&reference, &killed);

    // Another worker count is refused, naming both, and changes nothing.
    let before = std::fs::read(killed.join("progress.csv")).unwrap();
    for (workers, says) in [
        (1, "trained by 2 workers and this resume has 1 worker"),
        (3, "trained by 2 workers and this resume has 3 workers"),
    ] {
        let args = resume_args(k, workers);
        let (ok, stderr) = finish(xtask(&args.iter().map(String::as_str).collect::<Vec<_>>()));
        assert!(!ok, "a resume with {workers} workers was accepted");
        assert!(
            stderr.contains(says) && stderr.contains("--workers 2"),
            "{workers} workers: {stderr}"
        );
    }
    assert_eq!(std::fs::read(killed.join("progress.csv")).unwrap(), before);
    assert_same_run(&reference, &killed);
}

#[test]
fn two_worker_ddpg_resumes_bit_exactly_after_sigkill() {
    sigkill_and_resume(false);
}

#[test]
fn two_worker_td3_resumes_bit_exactly_after_sigkill() {
    sigkill_and_resume(true);
}

/// The rank and pid of a `herd-test: paused at … on rank R pid P` line.
fn rank_and_pid(line: &str) -> (usize, u32) {
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = |key: &str| {
        let i = words.iter().position(|w| *w == key).expect(line);
        words[i + 1].parse::<u32>().expect(line)
    };
    (at("rank") as usize, at("pid"))
}

/// Evaluates a checkpoint with xtask: it must load.
fn assert_loadable(checkpoint: &Path) {
    let out = xtask(&[
        "eval",
        "--checkpoint",
        checkpoint.to_str().unwrap(),
        "--episodes",
        "1",
        "--json",
    ])
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "{} does not load: {}",
        checkpoint.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_rank_that_dies_or_fails_ends_the_job_naming_it_and_the_run_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("pendulum.toml");
    std::fs::write(&config, three_epochs(false)).unwrap();
    let reference = tmp.path().join("reference");
    reference_run(&config, &reference);
    let c = config.to_str().unwrap();

    // Rank 1 killed alone after epoch 1's files, before epoch 1's state: rank 0 waits in its
    // next exchange, and the launcher ends the job.
    let died = tmp.path().join("died");
    let (child, line, stderr) = start_until_paused(
        &owned(&fresh_args(c, died.to_str().unwrap())),
        &[
            ("HERD_TEST_PAUSE_AT", "epoch.files:2".into()),
            ("HERD_TEST_PAUSE_RANK", "1".into()),
        ],
        "epoch.files",
    );
    let (rank, pid) = rank_and_pid(&line);
    assert_eq!(rank, 1, "{line}");
    // SAFETY: signals one process.
    unsafe {
        libc::kill(pid as libc::pid_t, libc::SIGKILL);
    }
    let (status, rest) = wait_for(child, stderr, "the job went on after rank 1 died");
    assert!(!status.success(), "the job succeeded although rank 1 died");
    assert!(
        rest.contains("rank 1") && (rest.contains("signal 9") || rest.contains("Killed")),
        "the launcher did not name the dead rank:\n{rest}"
    );
    for name in common::files(&died) {
        if name.ends_with(".safetensors") {
            assert_loadable(&died.join(name));
        }
    }
    let args = resume_args(died.to_str().unwrap(), 2);
    let (ok, stderr) = finish(xtask(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(ok, "resuming after a dead rank failed:\n{stderr}");
    assert_same_run(&reference, &died);

    // Rank 1 cannot write its state (its pending file's name is a directory):
    // both ranks stop, rank 0 naming worker 1 and the cause; epoch 0's files stay loadable.
    let failed = tmp.path().join("failed");
    let (child, line, stderr) = start_until_paused(
        &owned(&fresh_args(c, failed.to_str().unwrap())),
        &[
            ("HERD_TEST_PAUSE_AT", "epoch.files:1".into()),
            ("HERD_TEST_PAUSE_RANK", "1".into()),
        ],
        "epoch.files",
    );
    let obstacle = failed.join("state.rank1.next.herd");
    std::fs::create_dir(&obstacle).unwrap();
    // Rank 1 goes on when asked to stop (Ctrl-C), and then fails its state write.
    let (_, pid) = rank_and_pid(&line);
    // SAFETY: signals one process.
    unsafe {
        libc::kill(pid as libc::pid_t, libc::SIGINT);
    }
    let (status, rest) = wait_for(child, stderr, "the job went on after rank 1 failed");
    assert!(!status.success());
    assert!(
        rest.contains("worker 1 failed") && rest.contains("state.rank1.next.herd"),
        "rank 0 did not name worker 1 and its failure:\n{rest}"
    );
    assert!(rest.contains("Is a directory"), "{rest}");
    assert_loadable(&failed.join("latest.safetensors"));
    std::fs::remove_dir(&obstacle).unwrap();
    let args = resume_args(failed.to_str().unwrap(), 2);
    let (ok, stderr) = finish(xtask(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(ok, "resuming after a failed rank failed:\n{stderr}");
    assert_same_run(&reference, &failed);
}
