//! The command line refuses to clobber and survives a closed or full standard output.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn xtask(args: &[&str]) -> Output {
    common::xtask().args(args).output().expect("xtask runs")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// `xtask inspect path`'s summary; the test fails unless it succeeds.
fn inspect(path: &str) -> String {
    let output = xtask(&["inspect", path]);
    assert!(output.status.success(), "{}", stderr(&output));
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn gen_demos(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "gen-demos",
        "--task",
        "driving",
        "--n",
        "2",
        "--driving-steps",
        "20",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    xtask(&args)
}

#[test]
fn gen_demos_refuses_an_existing_file_unless_overwrite_and_never_a_device() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    let first = gen_demos(&out, &[]);
    assert!(first.status.success(), "{}", stderr(&first));
    let bytes = std::fs::read(&out).unwrap();

    // A config that happens to sit at the target is not replaced.
    let config = dir.path().join("precious.toml");
    std::fs::write(&config, "keep me").unwrap();
    let refused = gen_demos(&config, &[]);
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("pass --overwrite"),
        "{}",
        stderr(&refused)
    );
    assert_eq!(std::fs::read_to_string(&config).unwrap(), "keep me");

    let again = gen_demos(&out, &["--overwrite"]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(std::fs::read(&out).unwrap(), bytes, "same seed, same bytes");

    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let device = gen_demos(Path::new("/dev/null"), &["--overwrite"]);
        assert!(!device.status.success());
        assert!(
            stderr(&device).contains("not a regular file"),
            "{}",
            stderr(&device)
        );
        assert!(
            std::fs::metadata("/dev/null")
                .unwrap()
                .file_type()
                .is_char_device()
        );
    }
    let directory = gen_demos(dir.path(), &["--overwrite"]);
    assert!(!directory.status.success());

    for n in ["0", "1000000"] {
        let output = xtask(&[
            "gen-demos",
            "--task",
            "reach",
            "--n",
            n,
            "--out",
            dir.path().join("n.mcap").to_str().unwrap(),
        ]);
        assert!(!output.status.success());
        assert!(
            stderr(&output).contains(&format!("--n {n}: must be in 1..=")),
            "{}",
            stderr(&output)
        );
    }
    // No temporary file is left behind by any of these runs.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".herd-tmp-")), "{names:?}");
}

#[test]
fn gen_demos_takes_n_blocks_for_stack_only_and_within_its_range() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stack3.mcap");
    let path = out.to_str().unwrap();
    let wrong_task = xtask(&[
        "gen-demos",
        "--task",
        "push",
        "--n-blocks",
        "3",
        "--out",
        path,
    ]);
    assert!(!wrong_task.status.success());
    assert!(
        stderr(&wrong_task).contains("--n-blocks applies to --task stack only"),
        "{}",
        stderr(&wrong_task)
    );
    for bad in ["0", "7"] {
        let refused = xtask(&[
            "gen-demos",
            "--task",
            "stack",
            "--n-blocks",
            bad,
            "--out",
            path,
        ]);
        assert!(!refused.status.success());
        assert!(
            stderr(&refused).contains(&format!("--n-blocks {bad}"))
                && stderr(&refused).contains("n_blocks"),
            "{}",
            stderr(&refused)
        );
    }
    assert!(!out.exists(), "nothing written for refused arguments");
    let made = xtask(&[
        "gen-demos",
        "--task",
        "stack",
        "--n-blocks",
        "3",
        "--n",
        "1",
        "--threads",
        "1",
        "--out",
        path,
        "--json",
    ]);
    assert!(made.status.success(), "{}", stderr(&made));
    let summary: serde_json::Value = serde_json::from_slice(&made.stdout).unwrap();
    assert_eq!(summary["episodes"], 1);
    let text = inspect(path);
    assert!(text.contains("observation 55, goal 9, action 4"), "{text}");
    assert!(text.contains("n_blocks = 3"), "{text}");
}

#[test]
fn gen_demos_record_intended_needs_action_noise_and_is_recorded_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dart.mcap");
    let path = out.to_str().unwrap();
    let args = |extra: &[&'static str]| {
        let mut args = vec!["gen-demos", "--task", "reach", "--n", "1", "--out", path];
        args.extend_from_slice(extra);
        args
    };
    let refused = xtask(&args(&["--record-intended"]));
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("record_intended") && stderr(&refused).contains("action_noise"),
        "{}",
        stderr(&refused)
    );
    assert!(!out.exists(), "nothing written for refused arguments");
    let made = xtask(&args(&["--record-intended", "--action-noise", "0.05"]));
    assert!(made.status.success(), "{}", stderr(&made));
    let text = inspect(path);
    assert!(text.contains("record_intended = true"), "{text}");
}

#[test]
fn gen_demos_with_a_config_makes_the_demos_in_its_environment() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("target.mcap");
    let path = out.to_str().unwrap();
    // Stack-2 with the commanded tool target observed: 40 + 3 values.
    let config = "configs/experiments/stack2_bc_100demos_focus_target.toml";
    for (extra, says) in [
        (&["--task", "stack"][..], "cannot be used with"),
        (&["--n-blocks", "3"][..], "--n-blocks applies to --task"),
        (
            &["--driving-steps", "200"][..],
            "--driving-steps applies to --task driving only",
        ),
    ] {
        let mut args = vec!["gen-demos", "--config", config, "--out", path];
        args.extend_from_slice(extra);
        let refused = xtask(&args);
        assert!(!refused.status.success());
        assert!(stderr(&refused).contains(says), "{}", stderr(&refused));
    }
    let neither = xtask(&["gen-demos", "--out", path]);
    assert!(!neither.status.success());
    assert!(!out.exists(), "nothing written for refused arguments");
    let made = xtask(&[
        "gen-demos",
        "--config",
        config,
        "--n",
        "1",
        "--threads",
        "1",
        "--out",
        path,
    ]);
    assert!(made.status.success(), "{}", stderr(&made));
    let text = inspect(path);
    assert!(text.contains("observation 43, goal 6, action 4"), "{text}");
}

#[test]
fn eval_never_records_over_its_checkpoint_and_refuses_existing_files_and_zero_episodes() {
    let dir = tempfile::tempdir().unwrap();
    // The checks come before the checkpoint is read, so any file stands in for it.
    let checkpoint = dir.path().join("best.safetensors");
    std::fs::write(&checkpoint, b"weights").unwrap();
    let check = checkpoint.to_str().unwrap();
    let link = dir.path().join("same.mcap");
    std::fs::hard_link(&checkpoint, &link).unwrap();
    for record in [check, link.to_str().unwrap()] {
        for extra in [&[][..], &["--overwrite"][..]] {
            let mut args = vec!["eval", "--checkpoint", check, "--record", record];
            args.extend_from_slice(extra);
            let output = xtask(&args);
            assert!(!output.status.success());
            assert!(
                stderr(&output).contains("refusing to write over it"),
                "{}",
                stderr(&output)
            );
        }
    }
    assert_eq!(std::fs::read(&checkpoint).unwrap(), b"weights");

    let existing = dir.path().join("eval.mcap");
    std::fs::write(&existing, b"an earlier recording").unwrap();
    let output = xtask(&[
        "eval",
        "--checkpoint",
        check,
        "--record",
        existing.to_str().unwrap(),
    ]);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("pass --overwrite"),
        "{}",
        stderr(&output)
    );
    assert_eq!(std::fs::read(&existing).unwrap(), b"an earlier recording");

    for args in [
        &["eval", "--checkpoint", check, "--episodes", "0"][..],
        &["eval", "--scripted", "reach", "--episodes", "0"][..],
    ] {
        let output = xtask(args);
        assert!(!output.status.success());
        assert!(
            stderr(&output).contains("--episodes 0: must be in 1..="),
            "{}",
            stderr(&output)
        );
    }
    // Both options are about a checkpoint; the scripted demonstrator is scored as generated.
    for option in [["--distance-threshold", "0.03"], ["--threads", "1"]] {
        let mut args = vec!["eval", "--scripted", "reach"];
        args.extend_from_slice(&option);
        let output = xtask(&args);
        assert!(!output.status.success());
        assert!(
            stderr(&output).contains("cannot be used with"),
            "{}",
            stderr(&output)
        );
    }
}

#[test]
fn eval_scripted_records_the_episodes_gen_demos_makes_with_the_same_seed() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("scripted.mcap");
    let demos = dir.path().join("demos.mcap");
    let rec = recording.to_str().unwrap();
    let args = [
        "eval",
        "--scripted",
        "push",
        "--episodes",
        "3",
        "--seed",
        "7",
        "--record",
        rec,
    ];
    let output = xtask(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        String::from_utf8_lossy(&output.stdout).contains("recorded 3 episodes"),
        "{}",
        String::from_utf8_lossy(&output.stdout)
    );
    let output = xtask(&[
        "gen-demos",
        "--task",
        "push",
        "--n",
        "3",
        "--seed",
        "7",
        "--out",
        demos.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));

    let read = |path: &Path| {
        herd_record::read_demo_file(
            path,
            &herd_record::Expect::default(),
            herd_record::ReadMode::Strict,
        )
        .unwrap()
    };
    let (recorded, generated) = (read(&recording), read(&demos));
    assert_eq!(recorded.meta.kind, herd_record::EpisodeKind::Recording);
    assert_eq!(recorded.meta.seed, Some(7));
    assert_eq!(
        recorded
            .meta
            .generator
            .get("demonstrator")
            .map(String::as_str),
        Some("scripted")
    );
    assert!(
        inspect(rec).contains("scene         yes"),
        "{}",
        inspect(rec)
    );
    assert_eq!(recorded.episodes.len(), 3);
    for (r, g) in recorded.episodes.iter().zip(&generated.episodes) {
        assert_eq!(r.observations, g.observations);
        assert_eq!(r.actions, g.actions);
        assert_eq!(r.desired_goals, g.desired_goals);
    }

    // The recording is not replaced without --overwrite, and is with it.
    let before = std::fs::read(&recording).unwrap();
    let again = xtask(&args);
    assert!(!again.status.success());
    assert!(
        stderr(&again).contains("pass --overwrite"),
        "{}",
        stderr(&again)
    );
    assert_eq!(std::fs::read(&recording).unwrap(), before);
    let mut forced = args.to_vec();
    forced.push("--overwrite");
    let output = xtask(&forced);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(read(&recording).episodes, recorded.episodes);
}

#[cfg(unix)]
#[test]
fn inspect_into_a_closed_or_full_stdout_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    assert!(gen_demos(&out, &[]).status.success());

    // `cargo xtask inspect F | true`: the reader is gone before anything is written. The
    // printing stops quietly and the command keeps its own status.
    let output = with_stdout(&["inspect", out.to_str().unwrap()], closed_pipe());
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{:?}", output.status);

    // `cargo xtask inspect F | head -c1` through a real shell pipeline; `pipefail` gives
    // the status of xtask when head succeeded.
    let output = Command::new("bash")
        .args(["-c", "set -o pipefail; \"$0\" inspect \"$1\" | head -c1"])
        .arg(env!("CARGO_BIN_EXE_xtask"))
        .arg(&out)
        .output()
        .unwrap();
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_eq!(output.stdout.len(), 1);

    // `> /dev/full`: a clear error and exit 1.
    let output = with_stdout(&["inspect", out.to_str().unwrap()], dev_full());
    assert_full_stdout_error(&output);
}

/// A tiny DQN + HER bit-flipping run: seconds in the test profile.
const TINY_TRAIN: &str = "[env]\nkind = \"bit_flip\"\nn = 4\n[algo]\nkind = \"dqn\"\nhidden = [8]\n[her]\nstrategy = \"future\"\n[exploration]\nrandom_eps = 0.2\n[training]\nn_epochs = 2\nn_cycles = 1\nn_batches = 1\nbatch_size = 8\nbuffer_size = 200\nn_test_rollouts = 2\nseed = 1\n";

#[cfg(unix)]
#[test]
fn train_plot_and_table_survive_a_closed_or_full_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tiny.toml");
    std::fs::write(&config, TINY_TRAIN).unwrap();
    let config = config.to_str().unwrap();

    // `train --json | head -1` through a real pipeline: one JSON line, exit 0.
    let run = dir.path().join("run");
    let output = Command::new("bash")
        .args(["-c", "set -o pipefail; \"$0\" \"$@\" | head -1"])
        .arg(env!("CARGO_BIN_EXE_xtask"))
        .args(["train", "--json", "--config", config, "--run-dir"])
        .arg(&run)
        .output()
        .unwrap();
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let line = String::from_utf8(output.stdout).unwrap();
    assert_eq!(line.lines().count(), 1, "{line}");
    let summary: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(summary["epochs"], 2, "{line}");

    // `train` into a pipe closed before it starts: the run still finishes, exit 0.
    let closed_run = dir.path().join("closed");
    let output = with_stdout(
        &[
            "train",
            "--config",
            config,
            "--run-dir",
            closed_run.to_str().unwrap(),
        ],
        closed_pipe(),
    );
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(closed_run.join("best.safetensors").exists());
    assert!(closed_run.join("progress.csv").exists());

    // `train > /dev/full`: the run finishes and its summary cannot be printed: exit 1.
    let full_run = dir.path().join("full");
    let output = with_stdout(
        &[
            "train",
            "--config",
            config,
            "--run-dir",
            full_run.to_str().unwrap(),
        ],
        dev_full(),
    );
    assert_full_stdout_error(&output);
    assert!(full_run.join("best.safetensors").exists());

    // `plot` and `table` over the run.
    let run = run.to_str().unwrap();
    let png = dir.path().join("overlay.png");
    let plot = ["plot", run, "--out", png.to_str().unwrap()];
    let output = with_stdout(&plot, closed_pipe());
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(png.exists());
    // The figure it wrote is not replaced without --overwrite, nor any other file.
    let refused = xtask(&plot);
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains(&format!("--out {}", png.display()))
            && stderr(&refused).contains("pass --overwrite"),
        "{}",
        stderr(&refused)
    );
    let precious = dir.path().join("precious.txt");
    std::fs::write(&precious, "keep me").unwrap();
    let refused = xtask(&["plot", run, "--out", precious.to_str().unwrap()]);
    assert!(!refused.status.success(), "{}", stderr(&refused));
    assert_eq!(std::fs::read_to_string(&precious).unwrap(), "keep me");
    let replot = ["plot", run, "--out", png.to_str().unwrap(), "--overwrite"];
    assert_full_stdout_error(&with_stdout(&replot, dev_full()));
    let table = ["table", run, "--epochs", "1,2"];
    let output = with_stdout(&table, closed_pipe());
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_full_stdout_error(&with_stdout(&table, dev_full()));
}

#[cfg(unix)]
#[test]
fn bench_survives_a_closed_or_full_stdout() {
    let bench = ["bench", "--learner-only", "--json", "--seconds", "0.01"];
    let output = with_stdout(&bench, closed_pipe());
    assert_no_panic(&output);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert_full_stdout_error(&with_stdout(&bench, dev_full()));
}

fn with_stdout(args: &[&str], stdout: impl Into<std::process::Stdio>) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .stdout(stdout)
        .output()
        .expect("xtask runs")
}

/// The write end of a pipe whose read end is already closed (`… | true`).
fn closed_pipe() -> std::io::PipeWriter {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    writer
}

/// `/dev/full`: every write fails with "no space left on device".
fn dev_full() -> std::fs::File {
    std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap()
}

fn assert_no_panic(output: &Output) {
    assert!(!stderr(output).contains("panicked"), "{}", stderr(output));
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(output.status.signal(), None, "{:?}", output.status);
    }
}

fn assert_full_stdout_error(output: &Output) {
    assert_no_panic(output);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(output));
    assert!(
        stderr(output).contains("cannot write to standard output"),
        "{}",
        stderr(output)
    );
}

/// `gen-demos` killed by SIGKILL while it writes leaves its temporary file
/// (`.<name>.herd-tmp-<pid>-<random>`); the next write of the same target removes it and
/// says so, but never a temporary file of a running process, of another target or of
/// another shape.
#[cfg(unix)]
#[test]
fn a_temporary_file_left_by_a_killed_gen_demos_is_removed_by_the_next_write() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    let temporaries = || -> Vec<std::path::PathBuf> {
        std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(".demos.mcap.herd-tmp-")
            })
            .collect()
    };
    // Long enough a write that the temporary file is seen before it is renamed.
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args([
            "gen-demos",
            "--task",
            "driving",
            "--n",
            "400",
            "--driving-steps",
            "1000",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id();
    let start = std::time::Instant::now();
    let left = loop {
        let found = temporaries();
        if !found.is_empty() {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            break found;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "gen-demos ended before its temporary file was seen"
        );
        assert!(
            start.elapsed().as_secs() < 300,
            "no temporary file appeared"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    assert_eq!(left.len(), 1, "{left:?}");
    let name = left[0].file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.starts_with(&format!(".demos.mcap.herd-tmp-{pid}-")),
        "{name}"
    );
    assert!(left[0].exists(), "SIGKILL leaves the temporary file");
    assert!(!out.exists(), "no partial file under the final name");

    // Files that must stay: a live process's temporary file of the same target (this test
    // process is alive), a dead writer's file of another target, an old-style name.
    let live = dir.path().join(format!(
        ".demos.mcap.herd-tmp-{}-keepme",
        std::process::id()
    ));
    let other = dir
        .path()
        .join(format!(".other.mcap.herd-tmp-{pid}-keepme"));
    let unrelated = dir.path().join(format!(".demos.mcap.{pid}.tmp"));
    for path in [&live, &other, &unrelated] {
        std::fs::write(path, b"not gen-demos's to remove").unwrap();
    }

    let again = gen_demos(&out, &[]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(
        stderr(&again).contains(&format!("removed {}", left[0].display())),
        "{}",
        stderr(&again)
    );
    assert!(!left[0].exists());
    assert!(out.exists());
    for path in [&live, &other, &unrelated] {
        assert!(path.exists(), "{} was removed", path.display());
    }
    assert_eq!(temporaries(), vec![live]);
}

/// A Reach run of one cycle with behaviour cloning from the demo file `{demos}`: `{generator}`
/// is the `[demos.generator]` table (or nothing).
fn reach_demos_config(demos: &Path, generator: &str) -> String {
    format!(
        "[env]\nkind = \"arm\"\ntask = \"reach\"\n[algo]\nkind = \"ddpg\"\nhidden = [8]\n\
         [her]\nstrategy = \"future\"\n[training]\nn_epochs = 1\nn_cycles = 1\nn_envs = 1\n\
         n_batches = 1\nbatch_size = 16\nn_test_rollouts = 1\nseed = 1\n\
         [demos]\nfile = {:?}\nn_demos = 2\n{generator}",
        demos.display().to_string()
    )
}

#[test]
fn train_makes_a_missing_demo_file_with_the_configs_generator_and_refuses_one_made_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("reach_demos.mcap");
    let train = |name: &str, generator: &str| {
        let config = dir.path().join(format!("{name}.toml"));
        std::fs::write(&config, reach_demos_config(&demos, generator)).unwrap();
        let run = dir.path().join(name);
        xtask(&[
            "train",
            "--config",
            config.to_str().unwrap(),
            "--run-dir",
            run.to_str().unwrap(),
        ])
    };
    let made = train("jittered", "[demos.generator]\nwaypoint_jitter = 0.004\n");
    assert!(made.status.success(), "{}", stderr(&made));
    let text = inspect(demos.to_str().unwrap());
    assert!(text.contains("waypoint_jitter = 0.004"), "{text}");
    assert!(
        text.contains("2 episodes") || text.contains("episodes      2"),
        "{text}"
    );
    let bytes = std::fs::read(&demos).unwrap();

    // The same file under a config that means clean demos: refused, naming file and key.
    let refused = train("clean", "[demos.generator]\n");
    assert!(!refused.status.success());
    let err = stderr(&refused);
    assert!(
        err.contains("reach_demos.mcap") && err.contains("generator.waypoint_jitter"),
        "{err}"
    );
    // Without the table the file is not checked; nothing rewrote it.
    let unchecked = train("unchecked", "");
    assert!(unchecked.status.success(), "{}", stderr(&unchecked));
    assert_eq!(std::fs::read(&demos).unwrap(), bytes);

    // The table is the arm demonstrator's: refused for another environment, naming it.
    let config = dir.path().join("pendulum.toml");
    std::fs::write(
        &config,
        "[env]\nkind = \"pendulum\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = \"d.mcap\"\n\
         [demos.generator]\nwaypoint_jitter = 0.1\n",
    )
    .unwrap();
    let output = xtask(&["train", "--config", config.to_str().unwrap()]);
    assert!(!output.status.success());
    let err = stderr(&output);
    assert!(
        err.contains("pendulum.toml") && err.contains("[demos] generator"),
        "{err}"
    );
}
