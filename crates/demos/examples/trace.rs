//! Prints one scripted episode step by step (phase, gripper, objects, action):
//! `cargo run --release -p herd-demos --example trace -- <task> <episode index> [seed]`.
//! Each line also shows the hand's and the first object's horizontal speed over the step
//! (m/s). The Slide knobs of the measure example apply here too.

use herd_core::{Env, Policy};
use herd_demos::{DemoOptions, ScriptedDemonstrator, episode_seed, parse_task};
use herd_sim::ArmEnv;

mod common;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = parse_task(args.first().map(|s| s.as_str()).unwrap_or("pick_place")).expect("task");
    let index: u64 = args.get(1).map(|s| s.parse().expect("index")).unwrap_or(0);
    let seed: u64 = args.get(2).map(|s| s.parse().expect("seed")).unwrap_or(0);
    let config = common::config(task);
    let mut env = ArmEnv::new(config.clone()).expect("env");
    let params = common::params(&config);
    let episode = episode_seed(seed, index);
    let mut demo = ScriptedDemonstrator::new(params, DemoOptions::default(), 0);
    let mut obs = env.reset(Some(episode));
    println!("goal {:?}", obs.desired_goal);
    let mut action = [0.0f32; 4];
    let f = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let dt = config.physics.control_period;
    let speed =
        |a: [f64; 3], b: [f64; 3]| ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() / dt;
    for t in 0..env.max_episode_steps() {
        demo.act(&obs, &mut action);
        let phase = demo.phase();
        let (grip_before, objects_before) = (env.gripper_position(), env.object_positions());
        let step = env.step(&action);
        let objects: Vec<String> = env.object_positions().iter().map(|p| f(p)).collect();
        // Horizontal speeds over the step, m/s: the hand's and the first object's.
        let hand_speed = speed(grip_before, env.gripper_position());
        let object_speed = objects_before
            .first()
            .map_or(0.0, |&o| speed(o, env.object_positions()[0]));
        println!(
            "{t:3} {phase:<60} grip [{}] v {hand_speed:.2} open {:.3} obj {:?} v {object_speed:.2} act [{:.2},{:.2},{:.2},{:.1}] ok {}",
            f(&env.gripper_position()),
            env.finger_opening(),
            objects,
            action[0],
            action[1],
            action[2],
            action[3],
            step.info.is_success
        );
        obs = step.obs;
        if step.truncated {
            break;
        }
    }
}
