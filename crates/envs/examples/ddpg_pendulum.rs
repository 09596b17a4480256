//! DDPG (herd-learner, herd-buffers) on Pendulum-v1 (docs/light-envs.md); herd-learner may not
//! depend on herd-envs. `cargo run --release -p herd-envs --example ddpg_pendulum -- [episodes]`
use herd_buffers::{GoalStrategy, HerConfig, ReplayBuffer};
use herd_core::{CoreError, Env, Episode};
use herd_envs::Pendulum;
use herd_learner::{Ddpg, DdpgConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
type Agent = (Pendulum, Ddpg, ChaCha8Rng); // noise None: random actions, Some(sd): actor + N(0, sd)
fn run(s: &mut Agent, seed: u64, noise: Option<f32>) -> Result<Episode, CoreError> {
    let (env, ddpg, rng) = (&mut s.0, &mut s.1, &mut s.2);
    let mut obs = env.reset(Some(seed));
    let mut episode = Episode::start(env.spec(), &obs)?;
    loop {
        let mut a = [rng.random_range(-2.0..=2.0)];
        if let Some(sd) = noise {
            ddpg.act(&obs.observation, &[], 1, &mut a, None);
            a[0] = (a[0] + Normal::new(0.0, sd).unwrap().sample(rng)).clamp(-2.0, 2.0);
        }
        let step = env.step(&a);
        episode.push(&obs.desired_goal, &a, &step)?;
        obs = step.obs.clone();
        if step.done() {
            return Ok(episode);
        }
    }
}
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let episodes: u64 = std::env::args().nth(1).map_or(Ok(100), |s| s.parse())?;
    let mut c = DdpgConfig::reference(3, 0, 1, 200);
    (c.hidden, c.gamma, c.polyak, c.action_l2, c.target_clip) =
        (vec![256, 256], 0.98, 0.995, 0.0, None);
    (c.max_u, c.norm.enabled) = (2.0, false);
    let mut s = (
        Pendulum::new(0),
        Ddpg::new(c)?,
        ChaCha8Rng::seed_from_u64(0),
    );
    let mut buffer = ReplayBuffer::for_spec(s.0.spec(), 200_000)?;
    let mut her = HerConfig::default();
    her.strategy = GoalStrategy::None;
    let mut batch = buffer.new_batch(256);
    for k in 0..episodes {
        let warm_up = k < 5; // 1,000 random steps
        let episode = run(&mut s, k, (!warm_up).then_some(0.2))?; // noise: 10 % of max torque
        let (len, train_return) = (episode.len(), episode.episode_return());
        buffer.store_episode(episode)?;
        for _ in 0..if warm_up { 0 } else { len } {
            batch.clear();
            buffer.sample(&mut s.2, 256, &her, None, false, &mut batch)?;
            s.1.update(&batch, false)?;
            s.1.update_target();
        }
        let test = run(&mut s, 10_000 + k, Some(0.0))?.episode_return();
        println!(
            "episode {:>3}: train {train_return:>7.1}, test {test:>7.1}",
            k + 1
        );
    }
    Ok(())
}
