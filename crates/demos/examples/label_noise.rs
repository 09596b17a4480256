//! How far a demo file's recorded actions lie from the clean scripted demonstrator's actions at
//! the same states: `cargo run --release -p herd-demos --example label_noise -- FILE.mcap`
//! (Stack-2 files; `HERD_MEASURE_BLOCKS=3` for Stack-3). The demonstrator reads only the
//! observations, so replaying it over each recorded episode gives the action it meant at
//! every step; for a file made with `--action-noise` the difference is the noise that was
//! added. Prints the mean of `||a_recorded − a_clean||²` per step, and that mean times 128:
//! the behaviour-cloning sum over 128 demo rows of a policy that acts exactly as the clean
//! demonstrator (the floor below which a cloned policy fits the noise itself).

use std::path::Path;

use herd_core::{GoalObs, Policy};
use herd_demos::{DemoOptions, ScriptedDemonstrator};
use herd_record::{Expect, ReadMode, read_demo_file};
use herd_sim::{ArmEnv, Task};

mod common;

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: label_noise FILE.mcap");
    let mut config = common::config(Task::Stack);
    if let Ok(n) = std::env::var("HERD_MEASURE_BLOCKS") {
        config.n_blocks = n.parse().expect("HERD_MEASURE_BLOCKS: a number of blocks");
    }
    let env = ArmEnv::new(config.clone()).expect("env");
    let expect = Expect::from_spec(herd_core::Env::spec(&env), "cartesian");
    let file = read_demo_file(Path::new(&path), &expect, ReadMode::Strict).expect("demo file");
    let (mut sum, mut steps, mut per_dim) = (0.0f64, 0usize, [0.0f64; 4]);
    for episode in &file.episodes {
        let mut demo =
            ScriptedDemonstrator::new(common::params(&config), DemoOptions::default(), 0);
        demo.reset();
        let mut action = [0.0f32; 4];
        for t in 0..episode.len() {
            let obs = GoalObs {
                observation: episode.observation(t).to_vec(),
                achieved_goal: episode.achieved_goal(t).to_vec(),
                desired_goal: episode.desired_goal(t).to_vec(),
            };
            demo.act(&obs, &mut action);
            for (k, (a, b)) in episode.action(t).iter().zip(&action).enumerate() {
                let d = (*a as f64 - *b as f64).powi(2);
                sum += d;
                per_dim[k] += d;
            }
            steps += 1;
        }
    }
    let mean = sum / steps as f64;
    println!(
        "{path}: {} episodes, {steps} steps; mean ||a_recorded - a_clean||^2 per step {mean:.5} \
         (x, y, z, gripper: {}); times 128 demo rows: {:.3}",
        file.episodes.len(),
        per_dim
            .iter()
            .map(|d| format!("{:.5}", d / steps as f64))
            .collect::<Vec<_>>()
            .join(", "),
        128.0 * mean
    );
}
