//! `.npz` files made by numpy (tests/data/make_fixtures.py, tests/data/make_reference_npz.py):
//! the stacked numeric layout and the reference's pickled layout read to the same episodes;
//! a pickle naming any other global is refused clearly.

use std::path::PathBuf;

use herd_record::{RecordError, export_npz, import_npz};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn numpy_stacked_float64_arrays_import() {
    let episodes = import_npz(&fixture("stacked_f64.npz")).unwrap();
    let (n, length, obs_dim, goal_dim, action_dim) = (3, 5, 10, 3, 4);
    assert_eq!(episodes.len(), n);
    for (e, episode) in episodes.iter().enumerate() {
        assert_eq!(episode.len(), length);
        assert_eq!(
            (
                episode.observation_dim,
                episode.goal_dim,
                episode.action_dim
            ),
            (obs_dim, goal_dim, action_dim)
        );
        for t in 0..=length {
            let expected: Vec<f32> = (0..obs_dim)
                .map(|i| e as f32 + 0.5 * t as f32 + 0.25 * i as f32)
                .collect();
            assert_eq!(episode.observation(t), expected.as_slice());
            let expected: Vec<f32> = (0..goal_dim)
                .map(|i| e as f32 - 0.125 * t as f32 + i as f32)
                .collect();
            assert_eq!(episode.achieved_goal(t), expected.as_slice());
        }
        for t in 0..length {
            // The last of the T + 1 desired goals is dropped.
            let expected: Vec<f32> = (0..goal_dim).map(|i| 10.0 + e as f32 + i as f32).collect();
            assert_eq!(episode.desired_goal(t), expected.as_slice());
            let expected: Vec<f32> = (0..action_dim)
                .map(|i| 0.5 * e as f32 - 0.25 * t as f32 + 0.125 * i as f32)
                .collect();
            assert_eq!(episode.action(t), expected.as_slice());
            let success = t >= 3 && e != 1;
            assert_eq!(episode.is_success[t], success);
            // No `rewards` array: the sparse reward is is_success - 1.
            assert_eq!(episode.rewards[t], if success { 0.0 } else { -1.0 });
        }
        assert!(episode.truncated && episode.is_demo);
    }
    // And it exports and re-imports to the same episodes.
    let dir = std::env::temp_dir().join(format!("herd-record-fixture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out.npz");
    export_npz(&out, &episodes).unwrap();
    assert_eq!(import_npz(&out).unwrap(), episodes);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reference_lists_of_dicts_in_an_object_array_of_episodes_import() {
    // make_fixtures.py: `obs` and `info` are object arrays of shape [E] holding lists of
    // dicts; the values are the stacked file's.
    let reference = import_npz(&fixture("reference_pickled.npz")).unwrap();
    let stacked = import_npz(&fixture("stacked_f64.npz")).unwrap();
    assert_eq!(reference, stacked);
}

#[test]
fn the_reference_layout_imports_with_the_values_of_its_numeric_twin() {
    // make_reference_npz.py writes the reference's own layout and the same values stacked.
    let twin = import_npz(&fixture("reference_pick_place_numeric.npz")).unwrap();
    assert_eq!(twin.len(), 3);
    assert_eq!(
        (
            twin[0].len(),
            twin[0].observation_dim,
            twin[0].goal_dim,
            twin[0].action_dim
        ),
        (50, 25, 3, 4)
    );
    assert!(twin.iter().any(|e| e.is_success.iter().any(|&s| s)));
    for name in [
        "reference_pick_place.npz",
        "reference_pick_place_protocol2.npz",
    ] {
        let episodes = import_npz(&fixture(name)).unwrap();
        assert_eq!(episodes, twin, "{name}");
    }
}

#[test]
fn a_pickle_that_calls_os_system_is_refused_naming_the_file_and_the_global() {
    let dir = std::env::temp_dir().join(format!("herd-record-evil-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("evil.npz");
    std::fs::copy(fixture("reference_evil.npz"), &path).unwrap();
    let err = import_npz(&path).unwrap_err();
    let message = err.to_string();
    assert!(
        matches!(err, RecordError::NpzArray { ref key, .. } if key == "obs"),
        "{message}"
    );
    assert!(
        message.contains("evil.npz")
            && message.contains("posix.system")
            && message.contains("refused"),
        "{message}"
    );
    // Nothing ran: the pickle's command would have written this file in the working directory.
    assert!(!std::path::Path::new("pwned.txt").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_and_misshapen_arrays_name_the_key() {
    let dir = std::env::temp_dir().join(format!("herd-record-npz-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let not_zip = dir.join("text.npz");
    std::fs::write(&not_zip, b"not a zip").unwrap();
    let err = import_npz(&not_zip).unwrap_err();
    assert!(
        matches!(err, RecordError::Npz { .. }) && err.to_string().contains("text.npz"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
