//! Writes a PNG of a task's state after a reset (front and top views):
//! `cargo run -p herd-sim --example render -- <task> <out.png> [seed]`.

use herd_core::Env;
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

fn main() {
    let mut args = std::env::args().skip(1);
    let task: Task = args
        .next()
        .unwrap_or_else(|| "pick_place".into())
        .parse()
        .expect("task");
    let out = args.next().unwrap_or_else(|| format!("{task}.png"));
    let seed: u64 = args.next().map(|s| s.parse().expect("seed")).unwrap_or(0);
    let config = ArmEnvConfig::for_task(task);
    let mut env = ArmEnv::new(config).expect("env");
    env.reset(Some(seed));
    env.render_png(std::path::Path::new(&out)).expect("render");
    println!("wrote {out}");
}
