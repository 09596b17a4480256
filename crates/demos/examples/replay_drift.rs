//! How far a demo file's states lie from those its own actions reach when replayed from each
//! episode's seed: `cargo run --release -p herd-demos --example replay_drift -- FILE.mcap`
//! (Stack-2 files; `HERD_MEASURE_BLOCKS=3` for Stack-3; the first 200 episodes). A file of
//! executed actions replays exactly (0 everywhere); one that records the intended actions
//! (`--record-intended`) drifts, since each replayed step misses the noise that was executed.
//! Prints, at steps 25, 50, 100 and the last, the median and the 90th percentile over the
//! episodes of the gripper's distance and of the largest block distance to the recorded
//! state.

use std::path::Path;

use herd_core::Env;
use herd_record::{Expect, ReadMode, read_demo_file};
use herd_sim::{ArmEnv, Task};

#[allow(dead_code)]
mod common;

fn dist(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: replay_drift FILE.mcap");
    let mut config = common::config(Task::Stack);
    if let Ok(n) = std::env::var("HERD_MEASURE_BLOCKS") {
        config.n_blocks = n.parse().expect("HERD_MEASURE_BLOCKS: a number of blocks");
    }
    let mut env = ArmEnv::new(config.clone()).expect("env");
    let expect = Expect::from_spec(env.spec(), "cartesian");
    let file = read_demo_file(Path::new(&path), &expect, ReadMode::Strict).expect("demo file");
    let blocks = file.episodes.first().map_or(0, |e| e.goal_dim / 3);
    let checkpoints = [25usize, 50, 100, usize::MAX];
    let mut gripper = vec![Vec::new(); checkpoints.len()];
    let mut block = vec![Vec::new(); checkpoints.len()];
    for (episode, seed) in file.episodes.iter().zip(&file.seeds).take(200) {
        let seed = seed.expect("the episodes' seeds");
        let mut obs = env.reset(Some(seed));
        let steps = episode.len();
        for t in 0..=steps {
            if let Some(k) = checkpoints.iter().position(|&c| c.min(steps) == t) {
                gripper[k].push(dist(&obs.observation[..3], &episode.observation(t)[..3]));
                let worst = (0..blocks)
                    .map(|b| {
                        let r = b * 3..b * 3 + 3;
                        dist(&obs.achieved_goal[r.clone()], &episode.achieved_goal(t)[r])
                    })
                    .fold(0.0, f64::max);
                block[k].push(worst);
            }
            if t < steps {
                obs = env.step(episode.action(t)).obs;
            }
        }
    }
    println!(
        "{path}: {} episodes replayed from their seeds",
        gripper[0].len()
    );
    for (k, c) in checkpoints.iter().enumerate() {
        let at = if *c == usize::MAX {
            "the last step".to_string()
        } else {
            format!("step {c}")
        };
        println!(
            "at {at}: gripper off the recorded state by a median {:.1} cm (90th percentile {:.1}), the farthest block {:.1} cm ({:.1})",
            100.0 * quantile(&mut gripper[k], 0.5),
            100.0 * quantile(&mut gripper[k], 0.9),
            100.0 * quantile(&mut block[k], 0.5),
            100.0 * quantile(&mut block[k], 0.9),
        );
    }
}
