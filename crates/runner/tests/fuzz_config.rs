//! Fuzzing the config reader on stable Rust: proptest mutates every shipped config under
//! `configs/` (values replaced by hostile ones, lines deleted or repeated, bytes flipped) and
//! `TrainConfig::from_toml` must accept it with every size within its documented bound or
//! refuse it with an error naming the file: never panic. A counting allocator measures the
//! peak memory of a parse against the text's size.
//!
//! `HERD_FUZZ_CASES` cases (3,000 unless set; 100,000 with `HERD_LONG=1`), seeded.

mod common;
#[path = "../../record/tests/common/peak_alloc.rs"]
mod peak_alloc;

#[global_allocator]
static ALLOC: peak_alloc::Counting = peak_alloc::Counting;

use std::path::{Path, PathBuf};
use std::time::Instant;

use herd_runner::config::{self, AlgoConfig, EnvConfig, TrainConfig};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

fn cases() -> u32 {
    common::fuzz_cases(3_000, 100_000)
}

const HOSTILE: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "0.0",
    "-0.5",
    "1e300",
    "100000000",
    "18446744073709551615",
    "9223372036854775807",
    "1.5",
    "\"x\"",
    "[100000000]",
    "[]",
    "true",
];

#[derive(Debug, Clone)]
enum Mutation {
    Value(Index, usize),
    DeleteLine(Index),
    RepeatLine(Index),
    Flip(Index, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<Index>(), 0..HOSTILE.len()).prop_map(|(i, v)| Mutation::Value(i, v)),
        1 => any::<Index>().prop_map(Mutation::DeleteLine),
        1 => any::<Index>().prop_map(Mutation::RepeatLine),
        1 => (any::<Index>(), 1..=127u8).prop_map(|(i, m)| Mutation::Flip(i, m)),
    ]
}

fn apply(text: &mut String, m: &Mutation) {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return;
    }
    match *m {
        Mutation::Value(i, v) => {
            let assignments: Vec<usize> = (0..lines.len())
                .filter(|&k| !lines[k].trim_start().starts_with('#') && lines[k].contains(" = "))
                .collect();
            if let Some(&k) = assignments.get(i.index(assignments.len().max(1))) {
                let key = lines[k].split(" = ").next().unwrap_or("").to_string();
                lines[k] = format!("{key} = {}", HOSTILE[v]);
            }
        }
        Mutation::DeleteLine(i) => {
            lines.remove(i.index(lines.len()));
        }
        Mutation::RepeatLine(i) => {
            let k = i.index(lines.len());
            let line = lines[k].clone();
            lines.insert(k, line);
        }
        Mutation::Flip(i, mask) => {
            let mut bytes = lines.join("\n").into_bytes();
            let k = i.index(bytes.len());
            bytes[k] ^= mask;
            *text = String::from_utf8_lossy(&bytes).into_owned();
            return;
        }
    }
    *text = lines.join("\n");
}

/// What an accepted config guarantees: every size within its documented bound.
fn bounded(c: &TrainConfig) -> bool {
    let t = &c.training;
    let hidden = match &c.algo {
        AlgoConfig::Ddpg { hidden, .. } | AlgoConfig::Dqn { hidden, .. } => hidden,
    };
    let env_ok = match &c.env {
        EnvConfig::BitFlip { n } => *n <= config::MAX_BITS,
        EnvConfig::Driving { max_steps } => *max_steps <= config::MAX_EPISODE_STEPS,
        EnvConfig::Arm(arm) => arm.episode_steps() <= config::MAX_EPISODE_STEPS,
        EnvConfig::Pendulum => true,
    };
    env_ok
        && hidden.len() <= config::MAX_DEPTH
        && hidden.iter().all(|w| (1..=config::MAX_WIDTH).contains(w))
        && (1..=config::MAX_BATCH_SIZE).contains(&t.batch_size)
        && (1..=config::MAX_BUFFER_SIZE).contains(&t.buffer_size)
        && (1..=config::MAX_ENVS).contains(&t.n_envs)
        && (1..=config::MAX_TEST_ROLLOUTS).contains(&t.n_test_rollouts)
        && (1..=config::MAX_EPOCHS).contains(&t.n_epochs)
        && (1..=config::MAX_CYCLES).contains(&t.n_cycles)
        && (1..=config::MAX_BATCHES).contains(&t.n_batches)
        && c.exploration.noise_eps.is_finite()
        && c.her.replay_k.is_finite()
}

fn shipped() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "toml") {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    walk(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs"),
        &mut files,
    );
    files.sort();
    files
        .into_iter()
        .map(|f| {
            let text = std::fs::read_to_string(&f).unwrap();
            (f, text)
        })
        .collect()
}

#[test]
fn fuzz_configs() {
    let corpus = shipped();
    assert!(corpus.len() >= 20);
    let name = Path::new("configs/fuzzed.toml");
    let cases = cases();
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 1_000,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[3; 32]));
    let worst = std::cell::Cell::new(0.0f64);
    let accepted = std::cell::Cell::new(0u32);
    let start = Instant::now();
    runner
        .run(
            &(any::<Index>(), prop::collection::vec(mutation(), 1..4)),
            |(file, mutations)| {
                let (_, original) = &corpus[file.index(corpus.len())];
                let mut text = original.clone();
                for m in &mutations {
                    apply(&mut text, m);
                }
                let (result, peak) =
                    peak_alloc::peak_during(|| TrainConfig::from_toml(&text, name));
                worst.set(worst.get().max(peak as f64 / text.len().max(1) as f64));
                match result {
                    Ok(c) => {
                        accepted.set(accepted.get() + 1);
                        prop_assert!(bounded(&c), "accepted out of bounds: {:?}", c.training);
                    }
                    Err(e) => {
                        let message = e.to_string();
                        prop_assert!(message.starts_with("configs/fuzzed.toml: "), "{}", message);
                        prop_assert_eq!(
                            message.matches("configs/fuzzed.toml").count(),
                            1,
                            "{}",
                            message
                        );
                    }
                }
                Ok(())
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "fuzz configs: {cases} cases in {:.1} s over {} files ({} accepted), peak held by one parse {:.1} x the text size",
        start.elapsed().as_secs_f64(),
        corpus.len(),
        accepted.get(),
        worst.get()
    );
    assert!(accepted.get() > 0);
}
