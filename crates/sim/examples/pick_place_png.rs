//! herd-sim on its own: one PickAndPlace episode under seeded random actions, then a PNG of
//! the final state (front and top views). The robot is the bundled one, so this runs from any
//! directory:
//! `cargo run -p herd-sim --example pick_place_png -- [out.png] [seed]`.

use herd_core::Env;
use herd_sim::{ArmEnv, ArmEnvConfig, Task};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "pick_place.png".into()));
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    if out.exists() {
        return Err(format!("{} exists; name another file", out.display()).into());
    }

    let mut env = ArmEnv::new(ArmEnvConfig::for_task(Task::PickPlace))?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    env.reset(Some(seed));
    let dim = env.spec().action.slice_len();
    let mut steps = 0;
    loop {
        let action: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect();
        let step = env.step(&action);
        steps += 1;
        if step.done() {
            println!(
                "{steps} steps, success {}, block at {:?}, goal {:?}",
                step.info.is_success, step.obs.achieved_goal, step.obs.desired_goal
            );
            break;
        }
    }
    env.render_png(&out)?;
    println!("wrote {}", out.display());
    Ok(())
}
