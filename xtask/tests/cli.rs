//! The command line refuses to clobber and survives a closed or full standard output.

use std::path::Path;
use std::process::{Command, Output};

fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .output()
        .expect("xtask runs")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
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
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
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
}

#[cfg(unix)]
#[test]
fn inspect_into_a_closed_or_full_stdout_does_not_panic() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    assert!(gen_demos(&out, &[]).status.success());

    // `cargo xtask inspect F | true`: the reader is gone before anything is written.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["inspect", out.to_str().unwrap()])
        .stdout(writer)
        .output()
        .unwrap();
    assert!(!stderr(&output).contains("panicked"), "{}", stderr(&output));
    assert_eq!(
        output.status.signal(),
        Some(libc_sigpipe()),
        "{:?}",
        output.status
    );

    // `> /dev/full`: a clear error and exit 1.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["inspect", out.to_str().unwrap()])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("cannot write to standard output"),
        "{}",
        stderr(&output)
    );
    assert!(!stderr(&output).contains("panicked"), "{}", stderr(&output));
}

/// SIGPIPE's number on Linux and the BSDs (POSIX leaves it to the system; both use 13).
#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}
