//! Round trips, determinism and damage handling of the demo format.

use std::path::{Path, PathBuf};

use herd_core::Episode;
use herd_record::bench::synthetic_episode;
use herd_record::{
    DemoMeta, DemoWriter, EpisodeKind, Expect, Pose, ReadMode, RecordError, SceneEntity,
    SceneFrame, Shape, SkipReason, WriteSettings, export_npz, import_npz, inspect, read_demo_file,
};

const OBS: usize = 25;
const GOAL: usize = 3;
const ACT: usize = 4;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("herd-record-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn meta() -> DemoMeta {
    let mut meta = DemoMeta::new("pick_place", OBS, GOAL, ACT);
    meta.robot = "configs/robots/panda.urdf".into();
    meta.robot_sha256 = "00".repeat(32);
    meta.seed = Some(42);
    meta.generator.insert("action_noise".into(), "0.05".into());
    meta.generator.insert("poor_fraction".into(), "0.1".into());
    meta
}

fn episodes(count: usize, length: usize) -> Vec<Episode> {
    (0..count)
        .map(|e| {
            // Vary the length a little so per-episode bookkeeping is exercised.
            let mut episode = synthetic_episode(e, length + e % 3, OBS, GOAL, ACT);
            if e % 5 == 1 {
                let last = episode.len() - 1;
                episode.terminated[last] = true;
                episode.truncated = false;
            }
            episode
        })
        .collect()
}

fn scene(e: usize, t: usize) -> SceneFrame {
    SceneFrame {
        entities: vec![
            SceneEntity {
                id: "block0".into(),
                frame_id: "world".into(),
                shapes: vec![Shape::Cube {
                    pose: Pose {
                        position: [1.3 + 0.001 * t as f64, 0.7 + 0.01 * e as f64, 0.425],
                        orientation: [0.0, 0.0, 0.0, 1.0],
                    },
                    size: [0.05; 3],
                    color: [0.8, 0.1, 0.1, 1.0],
                }],
            },
            SceneEntity {
                id: "goal".into(),
                frame_id: "world".into(),
                shapes: vec![Shape::Sphere {
                    pose: Pose::default(),
                    size: [0.02; 3],
                    color: [0.1, 0.8, 0.1, 0.6],
                }],
            },
        ],
    }
}

fn write(
    path: &Path,
    meta: &DemoMeta,
    episodes: &[Episode],
    settings: &WriteSettings,
    with_scene: bool,
) {
    let mut writer = DemoWriter::create_with(path, meta, settings).unwrap();
    for (e, episode) in episodes.iter().enumerate() {
        let frames: Vec<SceneFrame> = (0..=episode.len()).map(|t| scene(e, t)).collect();
        let scenes = with_scene.then_some(frames.as_slice());
        writer
            .write_episode(episode, Some(1000 + e as u64), scenes)
            .unwrap();
    }
    writer.finish().unwrap();
}

fn small_chunks() -> WriteSettings {
    WriteSettings {
        chunk_size: 16 * 1024,
        ..WriteSettings::default()
    }
}

#[test]
fn mcap_episodes_mcap_round_trip_is_byte_identical() {
    let dir = temp_dir("roundtrip");
    let data = episodes(12, 20);
    for with_scene in [false, true] {
        let first = dir.join(format!("first-{with_scene}.mcap"));
        write(&first, &meta(), &data, &small_chunks(), with_scene);
        let file = read_demo_file(&first, &Expect::default(), ReadMode::Strict).unwrap();
        assert_eq!(file.meta, meta());
        assert!(file.skipped.is_empty());
        assert_eq!(file.episodes.len(), data.len());
        for (read, written) in file.episodes.iter().zip(&data) {
            assert!(read.is_demo);
            assert_eq!(read, written);
        }
        assert_eq!(
            file.seeds,
            (0..12).map(|e| Some(1000 + e)).collect::<Vec<_>>()
        );
        assert_eq!(file.scenes.iter().all(Option::is_some), with_scene);

        let second = dir.join(format!("second-{with_scene}.mcap"));
        let mut writer = DemoWriter::create_with(&second, &file.meta, &small_chunks()).unwrap();
        for ((episode, seed), scenes) in file.episodes.iter().zip(&file.seeds).zip(&file.scenes) {
            writer
                .write_episode(episode, *seed, scenes.as_deref())
                .unwrap();
        }
        writer.finish().unwrap();
        assert_eq!(
            std::fs::read(&first).unwrap(),
            std::fs::read(&second).unwrap(),
            "scene: {with_scene}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn same_input_gives_byte_identical_file() {
    let dir = temp_dir("determinism");
    let data = episodes(5, 50);
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    write(&a, &meta(), &data, &WriteSettings::default(), true);
    write(&b, &meta(), &data, &WriteSettings::default(), true);
    let bytes_a = std::fs::read(&a).unwrap();
    assert_eq!(bytes_a, std::fs::read(&b).unwrap());
    // And a different seed in the metadata gives a different file.
    let mut other = meta();
    other.seed = Some(43);
    write(&b, &other, &data, &WriteSettings::default(), true);
    assert_ne!(bytes_a, std::fs::read(&b).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unfinished_writer_leaves_no_file() {
    let dir = temp_dir("atomic");
    let path = dir.join("demo.mcap");
    {
        let mut writer = DemoWriter::create(&path, &meta()).unwrap();
        writer
            .write_episode(&episodes(1, 10)[0], None, None)
            .unwrap();
        // Dropped without finish, as after an error or a panic.
    }
    assert!(!path.exists());
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "temporary file left behind"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn writer_refuses_wrong_dimensions_and_scene_counts() {
    let dir = temp_dir("refuse");
    let path = dir.join("demo.mcap");
    let mut writer = DemoWriter::create(&path, &meta()).unwrap();
    let narrow = synthetic_episode(0, 10, 10, GOAL, ACT);
    let err = writer.write_episode(&narrow, None, None).unwrap_err();
    assert!(matches!(err, RecordError::InvalidEpisode { .. }), "{err}");
    assert!(err.to_string().contains("observation_dim"), "{err}");
    let episode = synthetic_episode(0, 10, OBS, GOAL, ACT);
    let frames = vec![SceneFrame::default(); 10];
    let err = writer
        .write_episode(&episode, None, Some(&frames))
        .unwrap_err();
    assert!(
        matches!(
            err,
            RecordError::SceneCount {
                expected: 11,
                found: 10,
                ..
            }
        ),
        "{err}"
    );
    drop(writer);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_file_is_a_clear_error_and_salvage_keeps_complete_episodes() {
    let dir = temp_dir("truncated");
    let path = dir.join("demo.mcap");
    let data = episodes(20, 30);
    write(&path, &meta(), &data, &small_chunks(), false);
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();

    let err = read_demo_file(&cut, &Expect::default(), ReadMode::Strict).unwrap_err();
    assert!(matches!(err, RecordError::Truncated { .. }), "{err}");
    assert!(
        err.to_string().contains(&cut.display().to_string()),
        "{err}"
    );
    assert!(inspect(&cut).is_err());

    let file = read_demo_file(&cut, &Expect::default(), ReadMode::Salvage).unwrap();
    assert!(
        !file.episodes.is_empty() && file.episodes.len() < data.len(),
        "{}",
        file.episodes.len()
    );
    for (episode, index) in file.episodes.iter().zip(&file.episode_indices) {
        assert_eq!(episode, &data[*index as usize]);
    }
    assert!(
        file.skipped
            .iter()
            .any(|s| matches!(s, SkipReason::Truncated { .. })),
        "{:?}",
        file.skipped
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Chunk record positions: opcode 0x06, u64 length; walks the top-level records.
fn chunk_ranges(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut ranges = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let length = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if opcode == 0x06 {
            ranges.push((at, at + 9 + length));
        }
        if opcode == 0x02 {
            break; // footer
        }
        at += 9 + length;
    }
    ranges
}

#[test]
fn flipped_byte_in_a_chunk_is_a_clear_error_and_salvage_keeps_the_rest() {
    let dir = temp_dir("flipped");
    let path = dir.join("demo.mcap");
    let data = episodes(20, 30);
    write(&path, &meta(), &data, &small_chunks(), false);
    let mut bytes = std::fs::read(&path).unwrap();
    let chunks = chunk_ranges(&bytes);
    assert!(chunks.len() >= 4, "only {} chunks", chunks.len());
    // Flip a byte in the middle of the compressed data of the second chunk.
    let (start, end) = chunks[1];
    bytes[(start + end) / 2] ^= 0x5a;
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();

    let err = read_demo_file(&damaged, &Expect::default(), ReadMode::Strict).unwrap_err();
    assert!(
        matches!(err, RecordError::CorruptChunk { chunk: 1, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains(&damaged.display().to_string()),
        "{err}"
    );

    let file = read_demo_file(&damaged, &Expect::default(), ReadMode::Salvage).unwrap();
    assert!(
        file.skipped
            .iter()
            .any(|s| matches!(s, SkipReason::DamagedChunk { chunk: 1, .. })),
        "{:?}",
        file.skipped
    );
    let lost: Vec<u64> = file
        .skipped
        .iter()
        .flat_map(|s| match s {
            SkipReason::Episode { episode, .. } => *episode..*episode + 1,
            SkipReason::MissingEpisodes { first, count } => *first..*first + *count,
            _ => 0..0,
        })
        .collect();
    assert!(!lost.is_empty());
    assert_eq!(file.episodes.len() + lost.len(), data.len());
    assert!(
        file.episodes.len() >= data.len() / 2,
        "salvaged only {}",
        file.episodes.len()
    );
    for (episode, index) in file.episodes.iter().zip(&file.episode_indices) {
        assert_eq!(episode, &data[*index as usize]);
        assert!(!lost.contains(index));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn file_for_another_task_or_dimension_is_refused() {
    let dir = temp_dir("mismatch");
    let path = dir.join("push.mcap");
    let mut push = meta();
    push.task = "push".into();
    write(
        &path,
        &push,
        &episodes(2, 5),
        &WriteSettings::default(),
        false,
    );
    let expect = Expect {
        task: Some("pick_place".into()),
        ..Expect::default()
    };
    let err = read_demo_file(&path, &expect, ReadMode::Salvage).unwrap_err();
    match &err {
        RecordError::Mismatch {
            field,
            expected,
            found,
            ..
        } => {
            assert_eq!(
                (*field, expected.as_str(), found.as_str()),
                ("task", "pick_place", "push")
            );
        }
        other => panic!("expected a task mismatch, got {other}"),
    }
    let message = err.to_string();
    assert!(
        message.contains(&path.display().to_string()) && message.contains("pick_place"),
        "{message}"
    );

    let expect = Expect {
        task: Some("push".into()),
        action_mode: Some("cartesian".into()),
        observation_dim: Some(OBS),
        goal_dim: Some(6),
        action_dim: Some(ACT),
    };
    let err = read_demo_file(&path, &expect, ReadMode::Strict).unwrap_err();
    assert!(
        matches!(
            err,
            RecordError::Mismatch {
                field: "goal_dim",
                ..
            }
        ),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn not_an_mcap_file_is_refused() {
    let dir = temp_dir("notmcap");
    let path = dir.join("notes.mcap");
    std::fs::write(&path, b"hello, this is text").unwrap();
    let err = read_demo_file(&path, &Expect::default(), ReadMode::Salvage).unwrap_err();
    assert!(matches!(err, RecordError::NotMcap { .. }), "{err}");
    let err = read_demo_file(
        &dir.join("absent.mcap"),
        &Expect::default(),
        ReadMode::Strict,
    )
    .unwrap_err();
    assert!(
        matches!(err, RecordError::Io { .. }) && err.to_string().contains("absent.mcap"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn recordings_read_back_as_non_demos_and_inspect_summarises() {
    let dir = temp_dir("inspect");
    let path = dir.join("eval.mcap");
    let mut recording = meta();
    recording.kind = EpisodeKind::Recording;
    recording.env_config =
        r#"{"control":{"max_lead":0.05,"gains":[1.0,2.0]},"observe_tool_target":true}"#.into();
    let data: Vec<Episode> = episodes(8, 50)
        .into_iter()
        .map(|mut e| {
            e.is_demo = false;
            e
        })
        .collect();
    write(&path, &recording, &data, &WriteSettings::default(), true);
    let file = read_demo_file(&path, &Expect::default(), ReadMode::Strict).unwrap();
    assert!(file.episodes.iter().all(|e| !e.is_demo));
    assert_eq!(file.episodes, data);

    let summary = inspect(&path).unwrap();
    assert_eq!(summary.episodes, 8);
    assert_eq!(summary.steps, data.iter().map(Episode::len).sum::<usize>());
    let successes = data.iter().filter(|e| e.success()).count();
    assert_eq!(summary.success_rate, successes as f64 / 8.0);
    assert_eq!(
        (
            summary.observation_dim,
            summary.goal_dim,
            summary.action_dim
        ),
        (OBS, GOAL, ACT)
    );
    assert!(summary.has_scene);
    assert_eq!(summary.bytes, std::fs::metadata(&path).unwrap().len());
    let text = summary.to_string();
    for needle in [
        "pick_place",
        "panda.urdf",
        "recording",
        "success rate",
        "action_noise = 0.05",
        "env           control.gains = [1.0,2.0]",
        "env           control.max_lead = 0.05",
        "env           observe_tool_target = true",
    ] {
        assert!(text.contains(needle), "`{needle}` missing from\n{text}");
    }
    // Environment settings that are not a JSON object are named, not printed as garbage.
    for bad in ["{\"control\": ", "[1, 2]"] {
        let other = dir.join("bad_env.mcap");
        let mut broken = recording.clone();
        broken.env_config = bad.into();
        write(&other, &broken, &data, &WriteSettings::default(), true);
        let err = inspect(&other).unwrap_err().to_string();
        assert!(
            err.contains("bad_env.mcap") && err.contains("env_config"),
            "{err}"
        );
        std::fs::remove_file(&other).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn npz_mcap_npz_round_trip_is_exact() {
    let dir = temp_dir("npz");
    // Equal lengths: npz arrays are rectangular.
    let data: Vec<Episode> = (0..6)
        .map(|e| synthetic_episode(e, 50, OBS, GOAL, ACT))
        .collect();
    let first = dir.join("first.npz");
    export_npz(&first, &data).unwrap();
    let imported = import_npz(&first).unwrap();
    assert_eq!(imported, data);

    let mcap = dir.join("demo.mcap");
    write(&mcap, &meta(), &imported, &WriteSettings::default(), false);
    let file = read_demo_file(&mcap, &Expect::default(), ReadMode::Strict).unwrap();
    let second = dir.join("second.npz");
    export_npz(&second, &file.episodes).unwrap();
    // Same arrays, and with the fixed zip timestamps even the same bytes.
    assert_eq!(import_npz(&second).unwrap(), data);
    assert_eq!(
        std::fs::read(&first).unwrap(),
        std::fs::read(&second).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_refuses_ragged_episodes() {
    let dir = temp_dir("ragged");
    let data = vec![
        synthetic_episode(0, 10, OBS, GOAL, ACT),
        synthetic_episode(1, 11, OBS, GOAL, ACT),
    ];
    let err = export_npz(&dir.join("x.npz"), &data).unwrap_err();
    assert!(
        matches!(err, RecordError::InvalidEpisode { episode: 1, .. }),
        "{err}"
    );
    assert!(!dir.join("x.npz").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn byte_flips_anywhere_never_crash_and_never_yield_wrong_episodes() {
    let dir = temp_dir("sweep");
    let path = dir.join("demo.mcap");
    let data = episodes(6, 20);
    write(
        &path,
        &meta(),
        &data,
        &WriteSettings {
            chunk_size: 8 * 1024,
            ..WriteSettings::default()
        },
        true,
    );
    let original = std::fs::read(&path).unwrap();
    let step = (original.len() / 400).max(1);
    let mut strict_errors = 0;
    for position in (0..original.len()).step_by(step) {
        let mut bytes = original.clone();
        bytes[position] ^= 0xff;
        let damaged = dir.join("damaged.mcap");
        match herd_record::read_demo_bytes(&damaged, &bytes, &Expect::default(), ReadMode::Strict) {
            Ok(file) => assert_eq!(
                file.episodes, data,
                "flip at {position} changed episodes silently"
            ),
            Err(err) => {
                strict_errors += 1;
                assert!(err.to_string().contains("damaged.mcap"), "{err}");
            }
        }
        if let Ok(file) =
            herd_record::read_demo_bytes(&damaged, &bytes, &Expect::default(), ReadMode::Salvage)
        {
            for (episode, index) in file.episodes.iter().zip(&file.episode_indices) {
                assert_eq!(
                    episode, &data[*index as usize],
                    "flip at {position}: salvaged a wrong episode"
                );
            }
        }
    }
    assert!(strict_errors > 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn writer_refuses_a_target_that_is_not_a_regular_file_and_keeps_normal_permissions() {
    let dir = temp_dir("nonregular");
    let sub = dir.join("a_directory.mcap");
    std::fs::create_dir(&sub).unwrap();
    let err = DemoWriter::create(&sub, &meta())
        .err()
        .expect("a directory is refused");
    assert!(
        err.to_string().contains("a_directory.mcap")
            && err.to_string().contains("not a regular file"),
        "{err}"
    );
    #[cfg(unix)]
    {
        let err = DemoWriter::create(Path::new("/dev/null"), &meta())
            .err()
            .expect("a device node is refused");
        assert!(err.to_string().contains("/dev/null"), "{err}");
        let path = dir.join("demo.mcap");
        write(
            &path,
            &meta(),
            &episodes(1, 5),
            &WriteSettings::default(),
            false,
        );
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        // The mode of any new file (0o666 less the umask), not a temporary file's 0o600.
        let plain = dir.join("plain");
        std::fs::write(&plain, b"x").unwrap();
        let expected = std::fs::metadata(&plain).unwrap().permissions().mode() & 0o777;
        assert_eq!(
            mode, expected,
            "mode {mode:o}, a new file gets {expected:o}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
