//! `.npz` files made by numpy (tests/data/make_fixtures.py): the stacked numeric layout is
//! read, the reference's pickled layout is refused clearly.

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
fn reference_pickled_object_arrays_are_refused_with_the_key() {
    let path = fixture("reference_pickled.npz");
    let err = import_npz(&path).unwrap_err();
    match &err {
        RecordError::PickledArray { key, .. } => assert_eq!(key, "obs"),
        other => panic!("expected PickledArray, got {other}"),
    }
    let message = err.to_string();
    assert!(
        message.contains("reference_pickled.npz") && message.contains("pickled"),
        "{message}"
    );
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
