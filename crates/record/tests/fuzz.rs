//! Fuzzing the demo-file reader on stable Rust: proptest mutates valid files (byte flips,
//! overwritten length and count fields, cut, deleted and repeated ranges, numbers in the
//! JSON replaced by hostile ones) and every read must end in episodes that pass their checks
//! or a clear error naming the file: never a panic, a hang, or memory beyond a fixed multiple
//! of the file's size (a counting allocator measures the peak of every read).
//!
//! The default suite runs `HERD_FUZZ_CASES` cases per corpus (3,000 unless set); with
//! `HERD_LONG=1`, 100,000. The run is seeded, so a failure reproduces; proptest shrinks it to
//! a minimal mutation list, which is then kept below as a named regression test.

#[path = "common/peak_alloc.rs"]
mod peak_alloc;

#[global_allocator]
static ALLOC: peak_alloc::Counting = peak_alloc::Counting;

use std::path::{Path, PathBuf};
use std::time::Instant;

use herd_core::Episode;
use herd_record::bench::synthetic_episode;
use herd_record::{
    DemoFile, DemoMeta, DemoWriter, Expect, Pose, ReadMode, RecordError, SceneEntity, SceneFrame,
    Shape, SkipReason, WriteSettings, read_demo_bytes,
};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// The most a read may hold, as a multiple of the file's size. A valid file's read holds
/// its decompressed records (herd's files inflate about 5×, the reader allows 64×) and the
/// decoded episodes (4-byte floats from JSON numbers of 2 bytes or more).
const PEAK_LIMIT: usize = 64 * 4 + 64;

fn cases() -> u32 {
    if let Ok(text) = std::env::var("HERD_FUZZ_CASES") {
        return text.parse().expect("HERD_FUZZ_CASES is a number");
    }
    if std::env::var("HERD_LONG").is_ok_and(|v| v == "1") {
        100_000
    } else {
        3_000
    }
}

fn meta() -> DemoMeta {
    let mut meta = DemoMeta::new("pick_place", 6, 3, 4);
    meta.robot = "configs/robots/panda.urdf".into();
    meta.robot_sha256 = "ab".repeat(32);
    meta.seed = Some(9);
    meta
}

fn scene(t: usize) -> SceneFrame {
    SceneFrame {
        entities: vec![SceneEntity {
            id: "block0".into(),
            frame_id: "world".into(),
            shapes: vec![Shape::Cube {
                pose: Pose {
                    position: [1.3 + 0.01 * t as f64, 0.7, 0.425],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                },
                size: [0.05; 3],
                color: [0.8, 0.1, 0.1, 1.0],
            }],
        }],
    }
}

fn episodes() -> Vec<Episode> {
    (0..3)
        .map(|e| synthetic_episode(e, 4 + e, 6, 3, 4))
        .collect()
}

/// A valid file of three short episodes with scenes, as bytes.
fn valid_file(settings: &WriteSettings) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("valid.mcap");
    let mut writer = DemoWriter::create_with(&path, &meta(), settings).unwrap();
    for (e, episode) in episodes().iter().enumerate() {
        let frames: Vec<SceneFrame> = (0..=episode.len()).map(scene).collect();
        writer
            .write_episode(episode, Some(e as u64), Some(&frames))
            .unwrap();
    }
    writer.finish().unwrap();
    std::fs::read(&path).unwrap()
}

fn compressed() -> Vec<u8> {
    valid_file(&WriteSettings {
        chunk_size: 1024,
        ..WriteSettings::default()
    })
}

fn plain() -> Vec<u8> {
    valid_file(&WriteSettings {
        chunk_size: 1024,
        compress: false,
        checksums: false,
        ..WriteSettings::default()
    })
}

/// Values an attacker writes into a length, count or size field.
const HOSTILE_U64: [u64; 7] = [
    0,
    1,
    u64::MAX,
    u64::MAX / 2,
    1 << 40,
    1 << 32,
    4_000_000_000,
];
/// Numbers an attacker writes into the JSON.
const HOSTILE_NUMBERS: [&str; 10] = [
    "1e39",
    "-1e39",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999",
    "-1",
    "0",
    "1e-50",
    "4294967296",
    "1000000000000000",
];

#[derive(Debug, Clone)]
enum Mutation {
    Flip(Index, u8),
    U64(Index, usize),
    U32(Index, usize),
    Cut(Index),
    Delete(Index, usize),
    Repeat(Index, usize),
    Number(Index, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<Index>(), 1..=255u8).prop_map(|(i, m)| Mutation::Flip(i, m)),
        (any::<Index>(), 0..HOSTILE_U64.len()).prop_map(|(i, v)| Mutation::U64(i, v)),
        (any::<Index>(), 0..HOSTILE_U64.len()).prop_map(|(i, v)| Mutation::U32(i, v)),
        any::<Index>().prop_map(Mutation::Cut),
        (any::<Index>(), 1..200usize).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<Index>(), 1..200usize).prop_map(|(i, n)| Mutation::Repeat(i, n)),
        (any::<Index>(), 0..HOSTILE_NUMBERS.len()).prop_map(|(i, v)| Mutation::Number(i, v)),
    ]
}

/// Byte ranges of the decimal numbers in `bytes` (runs of ASCII digits after `:`, `[` or `,`).
fn numbers(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 1;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() && matches!(bytes[i - 1], b':' | b'[' | b',' | b'-') {
            let start = i;
            while i < bytes.len()
                && (bytes[i].is_ascii_digit() || matches!(bytes[i], b'.' | b'e' | b'-'))
            {
                i += 1;
            }
            out.push((start, i));
        }
        i += 1;
    }
    out
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    if bytes.is_empty() {
        return;
    }
    let len = bytes.len();
    match *m {
        Mutation::Flip(i, mask) => bytes[i.index(len)] ^= mask,
        Mutation::U64(i, v) => {
            let at = i
                .index(len.saturating_sub(8).max(1))
                .min(len.saturating_sub(8));
            if len >= 8 {
                bytes[at..at + 8].copy_from_slice(&HOSTILE_U64[v].to_le_bytes());
            }
        }
        Mutation::U32(i, v) => {
            let at = i
                .index(len.saturating_sub(4).max(1))
                .min(len.saturating_sub(4));
            if len >= 4 {
                bytes[at..at + 4].copy_from_slice(&(HOSTILE_U64[v] as u32).to_le_bytes());
            }
        }
        Mutation::Cut(i) => bytes.truncate(i.index(len)),
        Mutation::Delete(i, n) => {
            let at = i.index(len);
            bytes.drain(at..(at + n).min(len));
        }
        Mutation::Repeat(i, n) => {
            let at = i.index(len);
            let piece: Vec<u8> = bytes[at..(at + n).min(len)].to_vec();
            bytes.splice(at..at, piece);
        }
        Mutation::Number(i, v) => {
            let found = numbers(bytes);
            if !found.is_empty() {
                let (start, end) = found[i.index(found.len())];
                bytes.splice(start..end, HOSTILE_NUMBERS[v].bytes());
            }
        }
    }
}

/// What every read of any input must satisfy; returns the peak bytes it held.
fn read_is_sound(
    name: &Path,
    bytes: &[u8],
    mode: ReadMode,
) -> (Result<DemoFile, RecordError>, usize) {
    let (result, peak) =
        peak_alloc::peak_during(|| read_demo_bytes(name, bytes, &Expect::default(), mode));
    match &result {
        Ok(file) => {
            assert_eq!(file.episodes.len(), file.episode_indices.len());
            assert_eq!(file.episodes.len(), file.seeds.len());
            assert_eq!(file.episodes.len(), file.scenes.len());
            if mode == ReadMode::Strict {
                assert!(file.skipped.is_empty());
            }
            for episode in &file.episodes {
                episode
                    .validate()
                    .expect("returned episodes are consistent");
                for v in episode
                    .observations
                    .iter()
                    .chain(&episode.achieved_goals)
                    .chain(&episode.desired_goals)
                    .chain(&episode.actions)
                    .chain(&episode.rewards)
                {
                    assert!(v.is_finite(), "non-finite value returned");
                }
            }
        }
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.contains(&name.display().to_string()),
                "error without the file: {text}"
            );
        }
    }
    (result, peak)
}

struct Stats {
    cases: u32,
    worst_ratio: f64,
    seconds: f64,
}

fn fuzz(label: &str, original: Vec<u8>, same_content_if_ok: bool, seed: u8) -> Stats {
    let name = PathBuf::from(format!("fuzz/{label}.mcap"));
    let reference = episodes();
    let mut worst = 0.0f64;
    let cases = cases();
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 2_000,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    );
    let start = Instant::now();
    let worst_cell = std::cell::Cell::new(0.0f64);
    runner
        .run(&prop::collection::vec(mutation(), 1..4), |mutations| {
            let mut bytes = original.clone();
            for m in &mutations {
                apply(&mut bytes, m);
            }
            for mode in [ReadMode::Strict, ReadMode::Salvage] {
                let (result, peak) = read_is_sound(&name, &bytes, mode);
                let ratio = peak as f64 / bytes.len().max(1) as f64;
                if ratio > worst_cell.get() {
                    worst_cell.set(ratio);
                }
                prop_assert!(
                    peak <= PEAK_LIMIT * bytes.len().max(64),
                    "read held {peak} bytes for a {}-byte file",
                    bytes.len()
                );
                if same_content_if_ok
                    && mode == ReadMode::Strict
                    && let Ok(file) = &result
                {
                    prop_assert_eq!(
                        &file.episodes,
                        &reference,
                        "a CRC-protected file changed silently"
                    );
                }
                if let Ok(file) = &result {
                    for (episode, index) in file.episodes.iter().zip(&file.episode_indices) {
                        if same_content_if_ok {
                            prop_assert_eq!(episode, &reference[*index as usize]);
                        }
                    }
                }
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{label}: {e}"));
    worst = worst.max(worst_cell.get());
    let stats = Stats {
        cases,
        worst_ratio: worst,
        seconds: start.elapsed().as_secs_f64(),
    };
    eprintln!(
        "fuzz {label}: {} cases x 2 modes in {:.1} s, file {} bytes, peak held by one read {:.1} x the input size",
        stats.cases,
        stats.seconds,
        original.len(),
        stats.worst_ratio
    );
    stats
}

#[test]
fn fuzz_compressed_demo_files() {
    let stats = fuzz("compressed", compressed(), true, 1);
    assert!(stats.worst_ratio > 0.0);
}

#[test]
fn fuzz_uncompressed_files_without_checksums() {
    // No CRC stands between the mutations and the records and JSON: every decoder is reached.
    let stats = fuzz("plain", plain(), false, 2);
    assert!(stats.worst_ratio > 0.0);
}

#[test]
fn valid_files_read_back_within_the_memory_bound() {
    for (label, bytes) in [("compressed", compressed()), ("plain", plain())] {
        let name = PathBuf::from(format!("{label}.mcap"));
        let (result, peak) = read_is_sound(&name, &bytes, ReadMode::Strict);
        assert_eq!(result.unwrap().episodes, episodes(), "{label}");
        assert!(
            peak <= PEAK_LIMIT * bytes.len(),
            "{label}: {peak} bytes for {}",
            bytes.len()
        );
    }
}

// ---- Hostile claims, each a named regression test. ----

/// A well-formed file written with the mcap crate directly (no CRCs, no compression): the
/// `herd.demo` record of [`meta`], one episode of one step per entry of `episodes` (its index
/// and length as given), and an end record claiming `end_episodes`.
fn craft(episodes: &[(u64, u64)], end_episodes: &str) -> Vec<u8> {
    use std::collections::BTreeMap;
    let mut out = std::io::Cursor::new(Vec::new());
    {
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
            .calculate_summary_section_crc(false)
            .create(&mut out)
            .unwrap();
        let m = meta();
        let map: BTreeMap<String, String> = [
            ("format_version", "1".to_string()),
            ("kind", "demo".into()),
            ("task", m.task.clone()),
            ("robot", m.robot.clone()),
            ("robot_sha256", m.robot_sha256.clone()),
            ("action_mode", m.action_mode.clone()),
            ("seed", "9".into()),
            ("observation_dim", "6".into()),
            ("goal_dim", "3".into()),
            ("action_dim", "4".into()),
            ("step_duration_ns", "40000000".into()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "herd.demo".into(),
                metadata: map,
            })
            .unwrap();
        let schema = writer.add_schema("s", "jsonschema", b"{}").unwrap();
        let none = BTreeMap::new();
        let step = writer
            .add_channel_with_id(1, schema, "/herd/step", "json", &none)
            .unwrap();
        let summary = writer
            .add_channel_with_id(2, schema, "/herd/episode", "json", &none)
            .unwrap();
        let mut time = 0u64;
        let mut put = |writer: &mut mcap::Writer<_>, channel: u16, value: serde_json::Value| {
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 0,
                log_time: time,
                publish_time: time,
            };
            time += 40_000_000;
            writer
                .write_to_known_channel(&header, value.to_string().as_bytes())
                .unwrap();
        };
        let state = serde_json::json!([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
        let goal = serde_json::json!([0.1, 0.2, 0.3]);
        for &(episode, length) in episodes {
            put(
                &mut writer,
                step,
                serde_json::json!({
                    "episode": episode, "step": 0, "final_state": false,
                    "observation": state, "achieved_goal": goal, "desired_goal": goal,
                    "action": [0.0, 0.0, 0.0, 0.0], "reward": -1.0, "is_success": false,
                    "terminated": false, "truncated": true,
                }),
            );
            put(
                &mut writer,
                step,
                serde_json::json!({
                    "episode": episode, "step": 1, "final_state": true,
                    "observation": state, "achieved_goal": goal, "desired_goal": goal,
                }),
            );
            put(
                &mut writer,
                summary,
                serde_json::json!({
                    "episode": episode, "length": length, "return": -1.0, "success": false,
                    "seed": null, "truncated": true,
                }),
            );
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "herd.demo.end".into(),
                metadata: [("episodes".to_string(), end_episodes.to_string())].into(),
            })
            .unwrap();
        writer.finish().unwrap();
    }
    out.into_inner()
}

#[test]
fn crafted_files_read_as_written() {
    let bytes = craft(&[(0, 1), (1, 1)], "2");
    let (result, _) = read_is_sound(Path::new("crafted.mcap"), &bytes, ReadMode::Strict);
    assert_eq!(result.unwrap().episodes.len(), 2);
}

#[test]
fn end_record_claiming_a_huge_episode_count_is_refused_without_allocating_by_it() {
    let bytes = craft(&[(0, 1), (1, 1)], "1000000000000000");
    let name = Path::new("claims.mcap");
    let (result, peak) = read_is_sound(name, &bytes, ReadMode::Strict);
    let err = result.expect_err("the claim is refused");
    assert!(
        matches!(&err, RecordError::BadMetadata { key, .. } if key == "herd.demo.end.episodes"),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("1000000000000000 episodes claimed"),
        "{err}"
    );
    assert!(peak <= PEAK_LIMIT * bytes.len(), "{peak}");
    // Salvage keeps the real episodes and says the claim was ignored.
    let (result, peak) = read_is_sound(name, &bytes, ReadMode::Salvage);
    let file = result.unwrap();
    assert_eq!(file.episodes.len(), 2);
    assert!(
        file.skipped
            .iter()
            .any(|s| s.to_string().contains("ignored")),
        "{:?}",
        file.skipped
    );
    assert!(peak <= PEAK_LIMIT * bytes.len(), "{peak}");

    // A plausible claim above the real count lists the missing episodes as one run.
    let bytes = craft(&[(0, 1), (1, 1)], "9");
    let (result, _) = read_is_sound(name, &bytes, ReadMode::Salvage);
    let file = result.unwrap();
    assert_eq!(file.episodes.len(), 2);
    assert_eq!(
        file.skipped,
        vec![SkipReason::MissingEpisodes { first: 2, count: 7 }]
    );
    assert_eq!(
        file.skipped[0].to_string(),
        "episodes 2..=8 dropped: no message of them is in the file"
    );
    let (result, _) = read_is_sound(name, &bytes, ReadMode::Strict);
    assert!(
        matches!(
            result,
            Err(RecordError::IncompleteEpisode { episode: 2, .. })
        ),
        "{result:?}"
    );
}

#[test]
fn an_episode_index_or_length_beyond_the_file_is_refused_without_allocating_by_it() {
    let name = Path::new("index.mcap");
    // Without an end record total, the last index decides how many episodes are expected.
    let bytes = craft(&[(0, 1), (1_000_000_000_000_000, 1)], "2");
    let (result, peak) = read_is_sound(name, &bytes, ReadMode::Strict);
    let err = result.expect_err("refused");
    assert!(
        matches!(
            &err,
            RecordError::BadMessage {
                episode: Some(1_000_000_000_000_000),
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("beyond"), "{err}");
    assert!(peak <= PEAK_LIMIT * bytes.len(), "{peak}");
    let (result, peak) = read_is_sound(name, &bytes, ReadMode::Salvage);
    let file = result.unwrap();
    assert_eq!(file.episode_indices, vec![0]);
    assert!(peak <= PEAK_LIMIT * bytes.len(), "{peak}");

    // A summary claiming 10^15 steps.
    let bytes = craft(&[(0, 1_000_000_000_000_000)], "1");
    let (result, peak) = read_is_sound(name, &bytes, ReadMode::Strict);
    let err = result.expect_err("refused");
    assert!(err.to_string().contains("step index or length"), "{err}");
    assert!(peak <= PEAK_LIMIT * bytes.len(), "{peak}");
}

#[test]
fn a_chunk_claiming_a_huge_uncompressed_size_is_refused_before_decompressing() {
    let bytes = compressed();
    let name = Path::new("bomb.mcap");
    // The first chunk record: opcode 0x06, u64 length, start, end, uncompressed size.
    let mut at = 8;
    while bytes[at] != 0x06 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
    }
    let mut patched = bytes.clone();
    patched[at + 25..at + 33].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let (result, peak) = read_is_sound(name, &patched, ReadMode::Strict);
    let err = result.expect_err("refused");
    assert!(
        matches!(err, RecordError::CorruptChunk { chunk: 0, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("1099511627776 bytes uncompressed"),
        "{err}"
    );
    assert!(peak <= PEAK_LIMIT * patched.len(), "{peak}");
    let (result, _) = read_is_sound(name, &patched, ReadMode::Salvage);
    let file = result.unwrap();
    assert!(
        file.skipped
            .iter()
            .any(|s| matches!(s, SkipReason::DamagedChunk { chunk: 0, .. }))
    );
    for (episode, index) in file.episodes.iter().zip(&file.episode_indices) {
        assert_eq!(episode, &episodes()[*index as usize]);
    }
}

#[test]
fn a_number_beyond_f32_in_an_observation_is_refused() {
    let name = Path::new("inf.mcap");
    let bytes = plain();
    let from = b"\"observation\":[";
    let at = bytes.windows(from.len()).position(|w| w == from).unwrap() + from.len();
    let end = at + bytes[at..].iter().position(|&b| b == b',').unwrap();
    // Replace the first value by 1e39 (f32 overflows to infinity), adjusting lengths is not
    // possible here, so pad or cut the number to the same length.
    let width = end - at;
    assert!(width >= 4, "first observation value too short: {width}");
    let mut text = "1e39".to_string();
    while text.len() < width {
        text.insert(0, '0');
    }
    let mut patched = bytes.clone();
    patched[at..end].copy_from_slice(text.as_bytes());
    let (result, _) = read_is_sound(name, &patched, ReadMode::Strict);
    let err = result.expect_err("an infinite observation is refused");
    assert!(
        matches!(
            &err,
            RecordError::BadMessage {
                channel: "/herd/step",
                ..
            }
        ),
        "{err}"
    );
    let (result, _) = read_is_sound(name, &patched, ReadMode::Salvage);
    let file = result.unwrap();
    assert_eq!(file.episodes.len(), 2);
    assert!(
        file.skipped
            .iter()
            .any(|s| matches!(s, SkipReason::Episode { episode: 0, .. }))
    );
}

#[test]
fn a_corrupt_string_length_in_a_record_is_refused_without_allocating_by_it() {
    // Found by the fuzzer (13 bytes deleted near the start): the mcap parser reserved a
    // string's claimed length (1.8 GB) before noticing the record was 100 bytes long.
    let bytes = compressed();
    let mut at = 8;
    while bytes[at] != 0x0C {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
    }
    let mut patched = bytes.clone();
    // The metadata record's name length.
    patched[at + 9..at + 13].copy_from_slice(&(1u32 << 30).to_le_bytes());
    let name = Path::new("prefix.mcap");
    for mode in [ReadMode::Strict, ReadMode::Salvage] {
        let (result, peak) = read_is_sound(name, &patched, mode);
        let err = result.expect_err("refused");
        assert!(peak <= PEAK_LIMIT * patched.len(), "{mode:?}: {peak} bytes");
        if mode == ReadMode::Strict {
            assert!(
                err.to_string()
                    .contains("metadata name claims 1073741824 bytes"),
                "{err}"
            );
        }
    }
}

#[test]
fn a_record_overrunning_an_uncompressed_chunk_is_refused_without_a_panic() {
    // Found by the long fuzz run: a u64 overwritten with 2^40 inside an uncompressed chunk
    // made mcap's reader subtract past zero (a panic in a debug build).
    let bytes = plain();
    let mut at = 8;
    while bytes[at] != 0x06 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
    }
    // Chunk body: three u64 and a u32, the compression string (empty: u32 0), the records'
    // u64 length; then the first record's opcode and u64 length.
    let records = at + 9 + 28 + 4 + 8;
    let mut patched = bytes.clone();
    patched[records + 1..records + 9].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let name = Path::new("overrun.mcap");
    let (result, _) = read_is_sound(name, &patched, ReadMode::Strict);
    let err = result.expect_err("refused");
    assert!(
        err.to_string().contains("claims 1099511627776 bytes"),
        "{err}"
    );
    let (result, _) = read_is_sound(name, &patched, ReadMode::Salvage);
    let file = result.unwrap();
    assert!(
        file.skipped
            .iter()
            .any(|s| matches!(s, SkipReason::DamagedChunk { chunk: 0, .. }))
    );
}
