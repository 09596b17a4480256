//! herd-buffers' hindsight relabelling on herd-envs' bit flipping (docs/light-envs.md): random
//! episodes of n bits almost never reach their goal, so without HER every sampled reward is
//! -1; with the `future` strategy most relabelled rows get a goal the episode did reach.
//! Prints the share of rows with reward 0 for each strategy. The example lives here because
//! herd-buffers may not depend on an environment crate.
//! `cargo run -p herd-envs --example her_bit_flip -- [bits]`

use herd_buffers::{GoalStrategy, HerConfig, ReplayBuffer};
use herd_core::{Env, Episode};
use herd_envs::{BitFlip, BitFlipReward};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(20), |s| s.parse())?;
    let mut env = BitFlip::new(n, 0)?;
    let reward = BitFlipReward { n }; // what `env.goal_reward()` returns
    let mut buffer = ReplayBuffer::for_spec(env.spec(), 100_000)?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut solved = 0;
    for seed in 0..200 {
        let mut obs = env.reset(Some(seed));
        let mut episode = Episode::start(env.spec(), &obs)?;
        loop {
            let action = [rng.random_range(0..n) as f32];
            let step = env.step(&action);
            episode.push(&obs.desired_goal, &action, &step)?;
            obs = step.obs.clone();
            if step.done() {
                break;
            }
        }
        solved += usize::from(episode.success());
        buffer.store_episode(episode)?;
    }
    println!("{n} bits: {solved} of 200 random episodes reached their goal");
    for strategy in [
        GoalStrategy::None,
        GoalStrategy::Final,
        GoalStrategy::Future,
    ] {
        let her = HerConfig {
            strategy,
            ..HerConfig::default()
        };
        let mut batch = buffer.new_batch(4096);
        buffer.sample(&mut rng, 4096, &her, Some(&reward), false, &mut batch)?;
        let hits = batch.rewards.iter().filter(|&&r| r == 0.0).count();
        println!(
            "{:<7} rows with reward 0: {:>5.1} %",
            strategy.name(),
            100.0 * hits as f64 / batch.rewards.len() as f64
        );
    }
    Ok(())
}
