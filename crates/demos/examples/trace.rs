//! Prints one scripted episode step by step (phase, gripper, objects, action):
//! `cargo run --release -p herd-demos --example trace -- <task> <episode index> [seed]`.

use herd_core::{Env, Policy};
use herd_demos::{DemoOptions, ScriptParams, ScriptedDemonstrator, episode_seed, parse_task};
use herd_sim::{ArmEnv, ArmEnvConfig};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = parse_task(args.first().map(|s| s.as_str()).unwrap_or("pick_place")).expect("task");
    let index: u64 = args.get(1).map(|s| s.parse().expect("index")).unwrap_or(0);
    let seed: u64 = args.get(2).map(|s| s.parse().expect("seed")).unwrap_or(0);
    let mut config = ArmEnvConfig::for_task(task);
    config.robot.urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/robots/panda.urdf"
    )
    .into();
    let mut env = ArmEnv::new(config.clone()).expect("env");
    let params = ScriptParams::from_config(&config);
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
    for t in 0..env.max_episode_steps() {
        demo.act(&obs, &mut action);
        let phase = demo.phase();
        let step = env.step(&action);
        let objects: Vec<String> = env.object_positions().iter().map(|p| f(p)).collect();
        println!(
            "{t:3} {phase:<60} grip [{}] open {:.3} obj {:?} act [{:.2},{:.2},{:.2},{:.1}] ok {}",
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
