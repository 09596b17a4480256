//! DDPG (herd-learner, herd-buffers) on Pendulum-v1 (docs/light-envs.md): `cargo run --release
//! -p herd-envs --example ddpg_pendulum -- [episodes]` (here: herd-learner may not use herd-envs).
use herd_buffers::{GoalStrategy, HerConfig, ReplayBuffer};
use herd_core::{Env, Episode};
use herd_envs::Pendulum;
use herd_learner::{Ddpg, DdpgConfig};
use rand::{Rng, SeedableRng};
use rand_distr::Normal;
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let episodes: u64 = std::env::args().nth(1).map_or(Ok(100), |s| s.parse())?;
    let mut c = DdpgConfig::reference(3, 0, 1, 200);
    (c.hidden, c.gamma, c.polyak) = (vec![256, 256], 0.98, 0.995);
    (c.action_l2, c.target_clip, c.max_u, c.norm.enabled) = (0.0, None, 2.0, false);
    let (mut env, mut ddpg) = (Pendulum::new(0), Ddpg::new(c)?);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut buffer = ReplayBuffer::for_spec(env.spec(), 200_000)?;
    let her = HerConfig {
        strategy: GoalStrategy::None,
        ..HerConfig::default()
    };
    let mut batch = buffer.new_batch(256);
    // 5 random episodes, then actor + N(0, 0.2) and 1 update/step; every 10th: noise-free test
    for k in 0..episodes {
        let test = k % 10 == 9;
        let mut obs = env.reset(Some(k));
        let mut episode = Episode::start(env.spec(), &obs)?;
        loop {
            let mut a = [rng.random_range(-2.0..=2.0)];
            if k >= 5 {
                ddpg.act(&obs.observation, &[], 1, &mut a, None);
                let sd = if test { 0.0 } else { 0.2 };
                a[0] = (a[0] + rng.sample(Normal::new(0.0, sd)?)).clamp(-2.0, 2.0);
            }
            let step = env.step(&a);
            episode.push(&obs.desired_goal, &a, &step)?;
            obs = step.obs.clone();
            if step.done() {
                break;
            }
        }
        let kind = if test { "test" } else { "train" };
        println!(
            "episode {:>3} {kind:<5} return {:>7.1}",
            k + 1,
            episode.episode_return()
        );
        if !test {
            let updates = episode.len() * usize::from(k >= 5);
            buffer.store_episode(episode)?;
            for _ in 0..updates {
                batch.clear();
                buffer.sample(&mut rng, 256, &her, None, false, &mut batch)?;
                ddpg.update(&batch, false)?;
                ddpg.update_target();
            }
        }
    }
    Ok(())
}
