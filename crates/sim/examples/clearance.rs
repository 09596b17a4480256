//! How close the arm's links come to the table and to each other, per task:
//! `cargo run --release -p herd-sim --example clearance [episodes]` (default 20).
//!
//! For every task, `episodes` seeded episodes of uniformly random actions (seed = episode
//! index; the action stream from a fixed ChaCha seed), stepped with the collision rows on
//! (`control.avoid_collisions`, the default) and off. Prints, per task and setting, the
//! smallest clearance met at any step (the closest pair of watched shapes at the commanded
//! posture, `ArmEnv::collision_clearance`) and whether the two settings stepped to the same
//! observations: they do as long as no row binds. Also prints the first step at which the
//! episodes differ from the same ones without self-collision in the physics
//! (`physics.self_collision = false`).
//! `docs/arm.md` records the figures.

use herd_core::Env;
use herd_sim::{ArmEnv, ArmEnvConfig, Clearance, Task};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Steps `episodes` random-action episodes; returns the closest clearance seen and every
/// observation, in order.
fn run(task: Task, avoid: bool, self_collision: bool, episodes: u64) -> (Clearance, Vec<Vec<f32>>) {
    let mut config = ArmEnvConfig {
        task,
        ..ArmEnvConfig::default()
    };
    config.control.avoid_collisions = avoid;
    config.physics.self_collision = self_collision;
    let mut env = ArmEnv::new(config).expect("task config");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut closest: Option<Clearance> = None;
    let mut observations = Vec::new();
    for episode in 0..episodes {
        env.reset(Some(episode));
        for _ in 0..env.max_episode_steps() {
            let action: Vec<f32> = (0..4).map(|_| rng.random_range(-1.0..=1.0)).collect();
            let step = env.step(&action);
            observations.push(step.obs.observation);
            if let Some(c) = env.collision_clearance()
                && closest.as_ref().is_none_or(|b| c.distance < b.distance)
            {
                closest = Some(c);
            }
        }
    }
    (closest.expect("the arm has collision shapes"), observations)
}

fn main() {
    let episodes: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("episodes"))
        .unwrap_or(20);
    println!("{episodes} random-action episodes per task (seeds 0..{episodes})");
    let steps_of = |task: Task| {
        ArmEnv::new(ArmEnvConfig {
            task,
            ..ArmEnvConfig::default()
        })
        .expect("task config")
        .max_episode_steps()
    };
    for task in Task::ALL {
        let steps = steps_of(task);
        let (on, on_obs) = run(task, true, true, episodes);
        let (off, off_obs) = run(task, false, true, episodes);
        let (_, apart_obs) = run(task, true, false, episodes);
        let first_difference = on_obs
            .iter()
            .zip(&apart_obs)
            .position(|(a, b)| a != b)
            .map_or_else(
                || "none".to_string(),
                |i| format!("step {} of episode {}", i % steps, i / steps),
            );
        println!(
            "{:<14} closest with rows {:>6.1} mm ({} / {}), without {:>6.1} mm ({} / {}); same steps: {}",
            task.name(),
            on.distance * 1e3,
            on.link,
            on.other,
            off.distance * 1e3,
            off.link,
            off.other,
            on_obs == off_obs
        );
        println!(
            "{:<14} without self-collision: first different step: {first_difference}",
            ""
        );
    }
}
