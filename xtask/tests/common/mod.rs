//! What the tests that run the `xtask` binary share: running it from the workspace root,
//! comparing two run directories, and waiting for a line or an exit with a bound, so that a
//! run that hangs fails the test with what it printed instead of hanging CI.

// Each test binary uses its own part of these helpers.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// Longest a test waits for one expected line, or for a process to end once it should.
pub const WAIT: Duration = Duration::from_secs(120);

/// The workspace root (where `configs/` is).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The `xtask` binary, run from the workspace root.
pub fn xtask() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.current_dir(workspace());
    c
}

/// Runs `xtask args` to its end and fails the test, with its stderr, unless it succeeds.
pub fn run_ok(args: &[&str]) {
    let out = xtask().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The names in `dir`, sorted.
pub fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// `progress.csv` of `dir` without its `wall_s` column (the only field that may differ
/// between two runs of the same config).
pub fn csv_without_wall_time(dir: &Path) -> String {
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

/// The same files, the same log (but wall time) and the same checkpoint and config bytes.
pub fn assert_same_run(reference: &Path, resumed: &Path) {
    assert_eq!(files(reference), files(resumed));
    assert_eq!(
        csv_without_wall_time(reference),
        csv_without_wall_time(resumed)
    );
    for name in files(reference) {
        if name.ends_with(".safetensors") || name == "config.toml" {
            assert!(
                std::fs::read(reference.join(&name)).unwrap()
                    == std::fs::read(resumed.join(&name)).unwrap(),
                "{name} differs after resuming"
            );
        }
    }
}

/// The lines a child prints on a pipe, read by a thread of their own (which keeps the pipe
/// open and drained while the test waits, so the child never blocks on it or dies of it).
pub struct Lines {
    lines: Receiver<String>,
    /// Every line received so far.
    pub seen: Vec<String>,
}

impl Lines {
    /// Starts reading `pipe` (a child's stderr or stdout).
    pub fn new(pipe: impl Read + Send + 'static) -> Self {
        let (send, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines() {
                let Ok(line) = line else { break };
                if send.send(line).is_err() {
                    break;
                }
            }
        });
        Lines {
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits at most [`WAIT`] for a line for which `found` holds and returns it; otherwise
    /// an error saying whether the pipe closed or time ran out, with every line seen.
    pub fn wait_until(&mut self, found: impl Fn(&str) -> bool) -> Result<String, String> {
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if found(&line) {
                        return Ok(line);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!(
                        "nothing expected within {WAIT:?}; it printed:\n{}",
                        self.seen.join("\n")
                    ));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(format!(
                        "the pipe closed (the process ended); it printed:\n{}",
                        self.seen.join("\n")
                    ));
                }
            }
        }
    }

    /// [`Lines::wait_until`] a line containing `what`; on failure `child` is killed and the
    /// test fails with what it printed.
    pub fn expect(&mut self, child: &mut Child, what: &str) -> String {
        match self.wait_until(|line| line.contains(what)) {
            Ok(line) => line,
            Err(report) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("waiting for {what:?}: {report}");
            }
        }
    }

    /// The lines still to come, up to the pipe's end (at most [`WAIT`] of silence), joined.
    pub fn rest(mut self) -> String {
        while let Ok(line) = self.lines.recv_timeout(WAIT) {
            self.seen.push(line);
        }
        self.seen.join("\n")
    }
}

/// Waits at most `limit` for `child` to end; past it, calls `kill` (which must end it) and
/// fails the test with `hung`.
pub fn wait_bounded(
    child: &mut Child,
    limit: Duration,
    kill: impl FnOnce(&mut Child),
    hung: &str,
) -> ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            kill(child);
            let _ = child.wait();
            panic!("{hung} (still running after {limit:?})");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// [`wait_bounded`] with [`WAIT`], killing just `child`.
pub fn wait_or_kill(child: &mut Child, hung: &str) -> ExitStatus {
    wait_bounded(
        child,
        WAIT,
        |c| {
            let _ = c.kill();
        },
        hung,
    )
}
