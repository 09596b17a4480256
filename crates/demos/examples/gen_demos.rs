//! What `cargo xtask gen-demos` does, for timing without the command line:
//! `cargo run --release -p herd-demos --example gen_demos -- <task> <n> <out.mcap> [threads]`
//! (the robot is herd-sim's bundled one, so it runs from any directory).

use herd_demos::{DemoOptions, gen_demos_command};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = args.first().map(|s| s.as_str()).unwrap_or("pick_place");
    let n: usize = args.get(1).map(|s| s.parse().expect("n")).unwrap_or(100);
    let out = std::path::PathBuf::from(args.get(2).map(|s| s.as_str()).unwrap_or("demos.mcap"));
    let threads: usize = args
        .get(3)
        .map(|s| s.parse().expect("threads"))
        .unwrap_or(2);
    let summary = gen_demos_command(task, n, &out, 0, threads, DemoOptions::default(), true)
        .unwrap_or_else(|e| panic!("{e}"));
    println!("{summary:?}");
}
