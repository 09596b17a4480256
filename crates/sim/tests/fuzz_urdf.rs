//! Fuzzing the robot file readers on stable Rust: proptest mutates the Panda URDF (numbers
//! replaced by hostile ones, lines deleted or repeated, bytes flipped) and both readers —
//! herd-kinematics' chain and the simulator's world building, followed by a few physics steps
//! — must load it or refuse it with an error naming the file: never panic. A counting
//! allocator measures the peak memory of the chain reader against the file's size.
//!
//! `HERD_FUZZ_CASES` cases (1,500 unless set; 20,000 with `HERD_LONG=1`), seeded.

mod common;
#[path = "../../record/tests/common/peak_alloc.rs"]
mod peak_alloc;

#[global_allocator]
static ALLOC: peak_alloc::Counting = peak_alloc::Counting;

use std::time::Instant;

use herd_core::Env;
use herd_kinematics::Chain;
use herd_sim::{ArmEnv, Task};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

fn cases() -> u32 {
    if let Ok(text) = std::env::var("HERD_FUZZ_CASES") {
        return text.parse().expect("HERD_FUZZ_CASES is a number");
    }
    if std::env::var("HERD_LONG").is_ok_and(|v| v == "1") {
        20_000
    } else {
        1_500
    }
}

const HOSTILE: [&str; 12] = [
    "NaN", "inf", "-inf", "0", "-1", "1e300", "-1e300", "1e-300", "1e30", "", "x", "0.04 0",
];

#[derive(Debug, Clone)]
enum Mutation {
    Number(Index, usize),
    DeleteLine(Index),
    RepeatLine(Index),
    Flip(Index, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<Index>(), 0..HOSTILE.len()).prop_map(|(i, v)| Mutation::Number(i, v)),
        1 => any::<Index>().prop_map(Mutation::DeleteLine),
        1 => any::<Index>().prop_map(Mutation::RepeatLine),
        1 => (any::<Index>(), 1..=255u8).prop_map(|(i, m)| Mutation::Flip(i, m)),
    ]
}

/// Byte ranges of the numbers inside attribute values (`"0 0 0.333"` holds three).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut inside = false;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'"' => inside = !inside,
            b if inside && (b.is_ascii_digit() || b == b'-' || b == b'.') => {
                let start = i;
                while i < bytes.len() && !matches!(bytes[i], b' ' | b'"') {
                    i += 1;
                }
                out.push((start, i));
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

fn apply(text: &mut String, m: &Mutation) {
    match *m {
        Mutation::Number(i, v) => {
            let found = numbers(text);
            let (start, end) = found[i.index(found.len())];
            text.replace_range(start..end, HOSTILE[v]);
        }
        Mutation::DeleteLine(i) | Mutation::RepeatLine(i) => {
            let mut lines: Vec<&str> = text.lines().collect();
            let k = i.index(lines.len());
            if matches!(m, Mutation::DeleteLine(_)) {
                lines.remove(k);
            } else {
                lines.insert(k, lines[k]);
            }
            *text = lines.join("\n");
        }
        Mutation::Flip(i, mask) => {
            let mut bytes = std::mem::take(text).into_bytes();
            let k = i.index(bytes.len());
            bytes[k] ^= mask;
            *text = String::from_utf8_lossy(&bytes).into_owned();
        }
    }
}

#[test]
fn fuzz_robot_files() {
    let original = herd_sim::PANDA_URDF.to_string();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fuzzed.urdf");
    let name = path.display().to_string();
    let cases = cases();
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 500,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]));
    let worst = std::cell::Cell::new(0.0f64);
    let loaded = std::cell::Cell::new(0u32);
    let start = Instant::now();
    runner
        .run(&prop::collection::vec(mutation(), 1..3), |mutations| {
            let mut text = original.clone();
            for m in &mutations {
                apply(&mut text, m);
            }
            // The chain reader, with its peak memory.
            let (chain, peak) = peak_alloc::peak_during(|| {
                Chain::from_urdf_str(&text, &name, "panda_link0", "panda_tcp")
            });
            worst.set(worst.get().max(peak as f64 / text.len() as f64));
            match chain {
                Ok(chain) => {
                    let mid: Vec<f64> = chain
                        .limits()
                        .iter()
                        .map(|l| 0.5 * (l.lower + l.upper))
                        .collect();
                    let pose = chain.forward(&mid);
                    prop_assert!(pose.translation.iter().all(|v| v.is_finite()));
                }
                Err(e) => prop_assert!(e.to_string().contains(&name), "{}", e),
            }
            // The simulator: build the world and step it.
            std::fs::write(&path, &text).unwrap();
            let mut config = common::config(Task::PickPlace);
            config.robot.urdf = Some(path.clone());
            match ArmEnv::new(config) {
                Ok(mut env) => {
                    loaded.set(loaded.get() + 1);
                    env.reset(Some(1));
                    for _ in 0..3 {
                        env.step(&[0.5, -0.5, -0.5, -1.0]);
                    }
                }
                // A config value that no longer fits the file (e.g. `robot.rest_posture` when
                // a mutated link name shortens the chain) names the config field instead.
                Err(e @ herd_sim::SimError::Config { .. }) => {
                    prop_assert!(e.to_string().contains("robot."), "{}", e)
                }
                Err(e) => prop_assert!(e.to_string().contains(&name), "{}", e),
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "fuzz urdf: {cases} cases in {:.1} s ({} loaded and stepped), file {} bytes, peak held by the chain reader {:.1} x the file size",
        start.elapsed().as_secs_f64(),
        loaded.get(),
        original.len(),
        worst.get()
    );
    assert!(
        loaded.get() > 0,
        "no mutated file loaded: the mutations are too blunt"
    );
    assert!(
        worst.get() < 64.0,
        "the chain reader held {:.1} x the file",
        worst.get()
    );
}
