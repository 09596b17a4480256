//! Runs DDPG updates for a fixed time (for profilers):
//! `cargo run --release -p herd-learner --example profile_update -- <batch> <seconds>`.
use std::time::Duration;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let batch = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(256);
    let secs = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let r = herd_learner::bench::ddpg_updates(batch, 1, Duration::from_secs_f64(secs));
    println!("{r:?}");
}
