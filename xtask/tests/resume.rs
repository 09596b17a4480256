//! Long runs survive: `cargo xtask train` (the real binary) is SIGKILLed at named points of its
//! loop, one of them in the middle of a state write, and continued with `--resume` each time;
//! the result is byte-identical to an uninterrupted run (progress.csv but its wall time, every
//! checkpoint, the config). Ctrl-C stops after the current cycle with exit 130 and prints the
//! resume command. TD3 (whose learner draws target noise during updates) resumes bit for bit
//! too, and a state file of the previous format is refused with a clear message. The points
//! are reached through the test-only `HERD_TEST_PAUSE_AT` hook.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

use common::{
    Lines, assert_same_run, csv_without_wall_time, run_ok, wait_or_kill, workspace, xtask,
};

/// Runs `args` until it pauses at the `n`-th `point`, then SIGKILLs it.
fn kill_at(args: &[&str], point: &str, n: usize) {
    let mut child = xtask()
        .args(args)
        .env("HERD_TEST_PAUSE_AT", format!("{point}:{n}"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = Lines::new(child.stderr.take().unwrap());
    let paused = format!("herd-test: paused at {point}");
    if let Err(report) = stderr.wait_until(|line| line == paused) {
        let _ = child.kill();
        let status = child.wait().unwrap();
        panic!("{args:?} ({status}) did not pause at {point}:{n}: {report}");
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
}

/// Kills a run at each point in turn (resuming in between), then lets it finish.
fn kill_resume_chain(config: &Path, dir: &Path, points: &[(&str, usize)]) {
    let (config, dir) = (config.to_str().unwrap(), dir.to_str().unwrap());
    let fresh = ["train", "--config", config, "--run-dir", dir];
    let resume = ["train", "--resume", dir];
    for (i, (point, n)) in points.iter().enumerate() {
        kill_at(if i == 0 { &fresh } else { &resume }, point, *n);
        assert!(
            Path::new(dir).join("state.herd").exists(),
            "no state after {point}"
        );
    }
    run_ok(&resume);
}

const KILL_POINTS: [(&str, usize); 6] = [
    ("cycle", 2),
    ("state.write", 1),
    ("epoch.checkpoints", 1),
    ("epoch.files", 1),
    ("cycle", 3),
    ("epoch.state", 1),
];

#[test]
fn dqn_her_bit_flipping_resumes_bit_exactly_after_kills() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("bitflip.toml");
    std::fs::write(
        &config,
        r#"
[env]
kind = "bit_flip"
n = 6
[algo]
kind = "dqn"
hidden = [16]
[her]
strategy = "future"
[exploration]
random_eps = 0.2
[training]
n_epochs = 4
n_cycles = 3
n_batches = 4
batch_size = 16
buffer_size = 2000
n_test_rollouts = 4
seed = 5
save_every = 2
"#,
    )
    .unwrap();
    let reference = tmp.path().join("reference");
    run_ok(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--run-dir",
        reference.to_str().unwrap(),
    ]);
    let killed = tmp.path().join("killed");
    kill_resume_chain(&config, &killed, &KILL_POINTS);
    assert_same_run(&reference, &killed);

    // A resume that changes anything but the epochs is refused, naming the field.
    let out = xtask()
        .args(["train", "--resume", killed.to_str().unwrap(), "--seed", "9"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("training.seed"),
        "{err}"
    );
    // A run directory holding a run is not trained over without --overwrite.
    let out = xtask()
        .args([
            "train",
            "--config",
            config.to_str().unwrap(),
            "--run-dir",
            reference.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--overwrite"),
        "{err}"
    );
}

#[test]
fn ddpg_her_arm_with_demos_and_resets_resumes_bit_exactly_after_kills() {
    let tmp = tempfile::tempdir().unwrap();
    let demos = tmp.path().join("reach_demos.mcap");
    let config = tmp.path().join("reach.toml");
    std::fs::write(
        &config,
        format!(
            r#"
[env]
kind = "arm"
task = "reach"
max_episode_steps = 8
[algo]
kind = "ddpg"
hidden = [16, 16]
[her]
strategy = "future"
[exploration]
noise_eps = 0.1
random_eps = 0.1
warmup_steps = 10
[training]
n_epochs = 3
n_cycles = 3
n_envs = 2
n_batches = 3
batch_size = 16
buffer_size = 5000
n_test_rollouts = 2
seed = 2
save_every = 1
[demos]
file = {demos:?}
n_demos = 3
demo_batch_size = 4
reset_fraction = 0.5
[demos.behaviour_cloning]
lambda2_half_life = 1.0
decay_from = 1
q_filter_from = 2
"#
        ),
    )
    .unwrap();
    let reference = tmp.path().join("reference");
    run_ok(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--run-dir",
        reference.to_str().unwrap(),
    ]);
    let killed = tmp.path().join("killed");
    kill_resume_chain(&config, &killed, &KILL_POINTS);
    assert_same_run(&reference, &killed);
}

#[test]
fn ctrl_c_stops_after_the_cycle_with_exit_130_and_the_resumed_run_is_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("bitflip.toml");
    std::fs::write(
        &config,
        "[env]\nkind = \"bit_flip\"\nn = 5\n[algo]\nkind = \"dqn\"\nhidden = [8]\n[her]\nstrategy = \"future\"\n[exploration]\nrandom_eps = 0.2\n[training]\nn_epochs = 3\nn_cycles = 2\nn_batches = 2\nbatch_size = 8\nbuffer_size = 1000\nn_test_rollouts = 2\nseed = 1\nsave_every = 1\n",
    )
    .unwrap();
    let (config, reference, stopped) = (
        config.to_str().unwrap().to_string(),
        tmp.path().join("reference"),
        tmp.path().join("stopped"),
    );
    run_ok(&[
        "train",
        "--config",
        &config,
        "--run-dir",
        reference.to_str().unwrap(),
    ]);
    let mut child = xtask()
        .args([
            "train",
            "--config",
            &config,
            "--run-dir",
            stopped.to_str().unwrap(),
        ])
        .env("HERD_TEST_PAUSE_AT", "cycle:3")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = Lines::new(child.stderr.take().unwrap());
    let stdout = Lines::new(child.stdout.take().unwrap());
    stderr.expect(&mut child, "herd-test: paused at cycle");
    let sigint = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sigint.success());
    let status = wait_or_kill(&mut child, "Ctrl-C did not stop the run");
    assert_eq!(status.code(), Some(130));
    let stdout = stdout.rest();
    let command = format!("cargo xtask train --resume {}", stopped.display());
    assert!(stdout.contains(&command), "{stdout}");
    run_ok(&["train", "--resume", stopped.to_str().unwrap()]);
    assert_same_run(&reference, &stopped);
}

const PENDULUM_TD3: &str = r#"
[env]
kind = "pendulum"
[algo]
kind = "ddpg"
td3 = true
hidden = [16, 16]
[her]
strategy = "none"
[exploration]
noise_eps = 0.1
random_eps = 0.1
warmup_steps = 100
[training]
n_epochs = 4
n_cycles = 3
n_envs = 2
n_batches = 5
batch_size = 32
n_test_rollouts = 2
seed = 4
save_every = 1
"#;

#[test]
fn td3_resumes_bit_exactly_after_kills_and_old_state_files_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("td3.toml");
    std::fs::write(&config, PENDULUM_TD3).unwrap();
    let reference = tmp.path().join("reference");
    run_ok(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--run-dir",
        reference.to_str().unwrap(),
    ]);
    let killed = tmp.path().join("killed");
    kill_resume_chain(&config, &killed, &KILL_POINTS);
    assert_same_run(&reference, &killed);

    // A state of format version 1 (which lacked the learner's generator) is refused.
    let state = killed.join("state.herd");
    let mut bytes = std::fs::read(&state).unwrap();
    bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
    std::fs::write(&state, bytes).unwrap();
    let out = xtask()
        .args([
            "train",
            "--resume",
            killed.to_str().unwrap(),
            "--epochs",
            "5",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("state.herd")
            && err.contains("format version 1")
            && err.contains("start the run again"),
        "{err}"
    );
    // Refused before anything was written: the config still says 4 epochs.
    assert_eq!(
        std::fs::read(killed.join("config.toml")).unwrap(),
        std::fs::read(reference.join("config.toml")).unwrap()
    );
}

/// A run written before the config structs became the libraries' (herd-learner's and
/// herd-buffers' settings read with their `serde` feature):
/// `tests/data/run_before_library_settings/` holds the state, checkpoint, config and demo file
/// of one epoch of its `drive.toml` (every `[her]` and `[demos.*]` table set) as that code
/// wrote them, and in `expected/` what it wrote at the end of a fresh two-epoch run. Today's code loads the checkpoint and resumes the state to the same bits.
#[test]
fn a_run_written_by_the_previous_config_code_resumes_to_the_same_bits() {
    let data = workspace().join("xtask/tests/data/run_before_library_settings");
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("run")).unwrap();
    for name in [
        "state.herd",
        "config.toml",
        "progress.csv",
        "latest.safetensors",
    ] {
        std::fs::copy(
            data.join("run").join(name),
            tmp.path().join("run").join(name),
        )
        .unwrap();
    }
    std::fs::copy(
        data.join("drive_demos.mcap"),
        tmp.path().join("drive_demos.mcap"),
    )
    .unwrap();
    let old = herd_runner::checkpoint::load(&tmp.path().join("run/latest.safetensors")).unwrap();
    let herd_runner::config::EnvConfig::Driving { max_steps } = old.config.env else {
        panic!("{:?}", old.config.env)
    };
    assert_eq!(max_steps, 20);
    let demos = old.config.demos.as_ref().unwrap();
    assert_eq!(demos.supervised_critic.unwrap().runner.xi_episodes, 3);
    assert_eq!(demos.integrated_replay.unwrap().library.demo, 0.3);
    assert_eq!(old.config.her.relabel_only_if_object_moved, Some(0.01));

    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(tmp.path())
        .args(["train", "--resume", "run", "--epochs", "2"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let resumed =
        herd_runner::checkpoint::load(&tmp.path().join("run/latest.safetensors")).unwrap();
    let expected =
        herd_runner::checkpoint::load(&data.join("expected/latest.safetensors")).unwrap();
    assert!(
        resumed.tensors == expected.tensors,
        "the resumed run's tensors differ"
    );
    assert_eq!(
        csv_without_wall_time(&tmp.path().join("run")),
        csv_without_wall_time(&data.join("expected"))
    );
}
