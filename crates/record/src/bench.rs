//! Write and read throughput of the demo format, for `cargo xtask bench`.

use std::path::Path;
use std::time::Instant;

use herd_core::Episode;

use crate::{DemoMeta, DemoWriter, Expect, ReadMode, RecordError, read_demo_file};

/// Figures of one [`run`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchReport {
    /// Episodes written and read.
    pub episodes: usize,
    /// Steps per episode.
    pub steps_per_episode: usize,
    /// Length of each observation.
    pub observation_dim: usize,
    /// Size of the file written, bytes.
    pub bytes: u64,
    /// Wall time of the write, seconds.
    pub write_s: f64,
    /// Wall time of the read, seconds.
    pub read_s: f64,
    /// File megabytes (10^6 bytes) per second.
    pub write_mb_per_s: f64,
    /// Read throughput, megabytes (10^6 bytes) of file per second.
    pub read_mb_per_s: f64,
    /// Episodes written per second.
    pub write_episodes_per_s: f64,
    /// Episodes read per second.
    pub read_episodes_per_s: f64,
}

/// A deterministic synthetic episode with smoothly varying values (compresses like real
/// trajectories, not like constants).
pub fn synthetic_episode(
    index: usize,
    length: usize,
    observation_dim: usize,
    goal_dim: usize,
    action_dim: usize,
) -> Episode {
    let value = |t: usize, i: usize, salt: usize| -> f32 {
        let x = (index * 131 + t * 17 + i * 7 + salt * 1009) as f32;
        (x * 0.013).sin() * 0.5 + (x * 0.0007).cos() * 0.1
    };
    let mut episode = Episode {
        observation_dim,
        goal_dim,
        action_dim,
        is_demo: true,
        truncated: true,
        ..Default::default()
    };
    for t in 0..=length {
        episode
            .observations
            .extend((0..observation_dim).map(|i| value(t, i, 1)));
        episode
            .achieved_goals
            .extend((0..goal_dim).map(|i| value(t, i, 2)));
    }
    for t in 0..length {
        episode
            .desired_goals
            .extend((0..goal_dim).map(|i| value(0, i, 3)));
        episode
            .actions
            .extend((0..action_dim).map(|i| value(t, i, 4).clamp(-1.0, 1.0)));
        let success = t + 10 >= length && !index.is_multiple_of(4);
        episode.is_success.push(success);
        episode.rewards.push(if success { 0.0 } else { -1.0 });
        episode.terminated.push(false);
    }
    episode
}

/// Writes `episodes` synthetic episodes of `length` steps (25-d observations, 3-d goals,
/// 4-d actions) into `dir`, reads them back strictly, checks they are equal and times both.
pub fn run(dir: &Path, episodes: usize, length: usize) -> Result<BenchReport, RecordError> {
    let (observation_dim, goal_dim, action_dim) = (25, 3, 4);
    let data: Vec<Episode> = (0..episodes)
        .map(|e| synthetic_episode(e, length, observation_dim, goal_dim, action_dim))
        .collect();
    let meta = DemoMeta::new("bench", observation_dim, goal_dim, action_dim);
    let path = dir.join(format!("herd-record-bench-{}.mcap", std::process::id()));

    let start = Instant::now();
    let mut writer = DemoWriter::create(&path, &meta)?;
    for (e, episode) in data.iter().enumerate() {
        writer.write_episode(episode, Some(e as u64), None)?;
    }
    let report = writer.finish()?;
    let write_s = start.elapsed().as_secs_f64();

    let start = Instant::now();
    let file = read_demo_file(&path, &Expect::default(), ReadMode::Strict)?;
    let read_s = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_file(&path);
    if file.episodes != data {
        return Err(RecordError::Corrupt {
            path,
            detail: "bench: episodes read back differ from those written".into(),
        });
    }
    let mb = report.bytes as f64 / 1e6;
    Ok(BenchReport {
        episodes,
        steps_per_episode: length,
        observation_dim,
        bytes: report.bytes,
        write_s,
        read_s,
        write_mb_per_s: mb / write_s,
        read_mb_per_s: mb / read_s,
        write_episodes_per_s: episodes as f64 / write_s,
        read_episodes_per_s: episodes as f64 / read_s,
    })
}
