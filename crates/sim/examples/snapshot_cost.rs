//! Size and time of a full-state snapshot and restore (release build recommended):
//! `cargo run --release -p herd-sim --example snapshot_cost`.

use std::time::Instant;

use herd_core::Env;
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

fn main() {
    let config = ArmEnvConfig::for_task(Task::PickPlace);
    let mut env = ArmEnv::new(config).expect("env");
    env.reset(Some(0));
    for _ in 0..10 {
        env.step(&[0.3, -0.2, -0.5, 1.0]);
    }
    let n = 200;
    let start = Instant::now();
    let mut bytes = Vec::new();
    for _ in 0..n {
        bytes = env.snapshot().to_bytes();
    }
    let save = start.elapsed().as_secs_f64() / n as f64;
    let snapshot = env.snapshot();
    let start = Instant::now();
    for _ in 0..n {
        env.restore(&snapshot).expect("restore");
    }
    let restore = start.elapsed().as_secs_f64() / n as f64;
    let start = Instant::now();
    for _ in 0..n {
        env.reset(None);
    }
    let reset = start.elapsed().as_secs_f64() / n as f64;
    println!(
        "snapshot {} bytes, snapshot+encode {:.0} us, restore {:.0} us, reset {:.0} us",
        bytes.len(),
        save * 1e6,
        restore * 1e6,
        reset * 1e6
    );
}
