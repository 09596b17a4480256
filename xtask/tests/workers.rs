//! `cargo xtask train --workers 2` end to end (feature `mpi`; `.ci/run` runs it when an MPI
//! library is installed): the launcher starts `mpirun -n 2` of xtask itself, rank 0 alone
//! prints the summary, two runs give the same bytes, and two workers learn otherwise than one.

use std::path::Path;
use std::process::Command;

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

/// `progress.csv` without the wall-time column (the only field that may differ).
fn csv_without_wall_time(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("progress.csv")).unwrap();
    let wall = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "wall_s")
        .expect("a wall_s column");
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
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
