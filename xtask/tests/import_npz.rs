//! `cargo xtask import-npz` on the reference-layout fixture of herd-record: the MCAP file it
//! writes holds the fixture's values, and an existing `--out` is refused without
//! `--overwrite`.

mod common;

use herd_record::{Expect, ReadMode, import_npz, read_demo_file};

use common::workspace as root;

fn xtask(args: &[&str]) -> std::process::Output {
    common::xtask().args(args).output().unwrap()
}

#[test]
fn reference_npz_imports_to_mcap_with_the_fixture_values() {
    let dir = std::env::temp_dir().join(format!("herd-xtask-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("demos.mcap");
    let data = root().join("crates/record/tests/data");
    let input = data.join("reference_pick_place.npz");
    let args = [
        "import-npz",
        input.to_str().unwrap(),
        "--task",
        "pick_place",
        "--out",
        out.to_str().unwrap(),
    ];
    let run = xtask(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let file = read_demo_file(
        &out,
        &Expect {
            task: Some("pick_place".into()),
            ..Expect::default()
        },
        ReadMode::Strict,
    )
    .unwrap();
    // The numeric twin holds the same values stacked; the file keeps them exactly.
    let twin = import_npz(&data.join("reference_pick_place_numeric.npz")).unwrap();
    assert_eq!(file.episodes, twin);
    assert_eq!(
        file.meta.generator.get("demonstrator").map(String::as_str),
        Some("import-npz")
    );

    // A second run onto the same file is refused, and leaves it as it was.
    let before = std::fs::read(&out).unwrap();
    let again = xtask(&args);
    assert!(!again.status.success());
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(
        stderr.contains("demos.mcap") && stderr.contains("--overwrite"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);

    // A task of other dimensions is refused naming the field.
    let wrong = xtask(&[
        "import-npz",
        input.to_str().unwrap(),
        "--task",
        "reach",
        "--out",
        dir.join("reach.mcap").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&wrong.stderr);
    assert!(
        !wrong.status.success() && stderr.contains("observation_dim"),
        "{stderr}"
    );

    // The pickle that calls os.system is refused, naming the file.
    let evil = xtask(&[
        "import-npz",
        data.join("reference_evil.npz").to_str().unwrap(),
        "--task",
        "pick_place",
        "--out",
        dir.join("evil.mcap").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&evil.stderr);
    assert!(
        !evil.status.success()
            && stderr.contains("reference_evil.npz")
            && stderr.contains("posix.system"),
        "{stderr}"
    );
    assert!(!dir.join("evil.mcap").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
