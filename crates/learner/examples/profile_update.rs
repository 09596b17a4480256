//! Runs DDPG updates for a fixed time (for profilers):
//! `cargo run --release -p herd-learner --features bench --example profile_update -- <batch> <seconds> [threads]`.
//! With `threads > 1` (and the `rayon` feature) the updates run inside a rayon pool of that
//! many threads, as in training.
use std::time::Duration;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let batch = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(256);
    let secs = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let threads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let time = Duration::from_secs_f64(secs);
    let r = run(batch, threads, time);
    println!("{r:?}");
}

#[cfg(feature = "rayon")]
fn run(batch: usize, threads: usize, time: Duration) -> herd_learner::bench::UpdateBench {
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(|| herd_learner::bench::ddpg_updates(batch, threads, time)),
        Err(e) => {
            eprintln!("profile_update: cannot start {threads} threads: {e}");
            std::process::exit(1);
        }
    }
}

#[cfg(not(feature = "rayon"))]
fn run(batch: usize, threads: usize, time: Duration) -> herd_learner::bench::UpdateBench {
    herd_learner::bench::ddpg_updates(batch, threads, time)
}
