//! A second Ctrl-C ends `cargo xtask train` at once with status 130, even in the middle of a
//! state write; the last complete `state.herd` stays and `--resume` finishes the run exactly
//! as an uninterrupted one. The run is held in the write through the test-only
//! `HERD_TEST_PAUSE_AT=<point>:<n>:hold` hook, which the first Ctrl-C does not release.

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};

use common::{Lines, files, run_ok, wait_or_kill, xtask};

fn sigint(pid: u32) {
    let status = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[cfg(unix)]
#[test]
fn a_second_ctrl_c_exits_at_once_and_the_last_complete_state_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("bitflip.toml");
    std::fs::write(
        &config,
        "[env]\nkind = \"bit_flip\"\nn = 5\n[algo]\nkind = \"dqn\"\nhidden = [8]\n[her]\nstrategy = \"future\"\n[exploration]\nrandom_eps = 0.2\n[training]\nn_epochs = 3\nn_cycles = 2\nn_batches = 2\nbatch_size = 8\nbuffer_size = 1000\nn_test_rollouts = 2\nseed = 3\nsave_every = 1\n",
    )
    .unwrap();
    let config = config.to_str().unwrap().to_string();
    let (reference, stopped): (PathBuf, PathBuf) =
        (tmp.path().join("reference"), tmp.path().join("stopped"));
    run_ok(&[
        "train",
        "--config",
        &config,
        "--run-dir",
        reference.to_str().unwrap(),
    ]);

    // Held inside the second state write (epoch 2): its temporary file is complete, not
    // yet renamed; the state of epoch 1 is the last complete one.
    let mut child = xtask()
        .args([
            "train",
            "--config",
            &config,
            "--run-dir",
            stopped.to_str().unwrap(),
        ])
        .env("HERD_TEST_PAUSE_AT", "state.write:2:hold")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = Lines::new(child.stderr.take().unwrap());
    stderr.expect(&mut child, "herd-test: paused at state.write");
    let complete = std::fs::read(stopped.join("state.herd")).unwrap();
    assert!(
        files(&stopped)
            .iter()
            .any(|n| n.starts_with(".state.herd.herd-tmp-")),
        "{:?}",
        files(&stopped)
    );

    sigint(child.id());
    stderr.expect(&mut child, "press Ctrl-C again to exit at once");
    // Still held: the first Ctrl-C waits for the cycle to end.
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the first Ctrl-C ended the run"
    );
    sigint(child.id());
    let start = std::time::Instant::now();
    let status = wait_or_kill(&mut child, "the second Ctrl-C did not end the run");
    assert!(
        start.elapsed().as_secs() < 10,
        "the second Ctrl-C did not exit at once"
    );
    assert_eq!(status.code(), Some(130), "{status:?}");

    // The unfinished write's temporary file is gone, the last complete state is intact.
    assert!(
        files(&stopped).iter().all(|n| !n.contains(".herd-tmp-")),
        "{:?}",
        files(&stopped)
    );
    assert_eq!(std::fs::read(stopped.join("state.herd")).unwrap(), complete);

    // It resumes and ends as the uninterrupted run did.
    run_ok(&["train", "--resume", stopped.to_str().unwrap()]);
    common::assert_same_run(&reference, &stopped);
}
