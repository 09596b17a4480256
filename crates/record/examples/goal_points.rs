//! Per goal point, how many episodes of a demo or recording file end with that point within
//! `threshold` of its goal (Stack: point `i` is block `i`), and how many have it there at any
//! step: `cargo run --release -p herd-record --example goal_points -- <file.mcap> [threshold]`
//! (threshold in metres, default 0.05 as the arm tasks).

mod common;
use common::file_from_args;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, file) = file_from_args("goal_points <file.mcap> [threshold]");
    let threshold: f32 = match args.get(1).map(|s| s.parse()) {
        None => 0.05,
        Some(Ok(t)) => t,
        Some(Err(e)) => {
            eprintln!("threshold `{}`: {e}", args[1]);
            std::process::exit(2);
        }
    };
    let goal_dim = file.meta.goal_dim;
    if goal_dim == 0 || goal_dim % 3 != 0 {
        eprintln!("{path}: goal_dim {goal_dim} is not a list of 3-d points");
        std::process::exit(1);
    }
    let points = goal_dim / 3;
    let within = |achieved: &[f32], desired: &[f32], i: usize| {
        let d2: f32 = (0..3)
            .map(|k| (achieved[3 * i + k] - desired[3 * i + k]).powi(2))
            .sum();
        d2.sqrt() < threshold
    };
    let (mut at_end, mut ever, mut all_at_end) = (vec![0usize; points], vec![0usize; points], 0);
    for episode in &file.episodes {
        let t = episode.len();
        let desired = episode.desired_goal(t - 1);
        let end = episode.achieved_goal(t);
        let mut all = true;
        for i in 0..points {
            let here = within(end, desired, i);
            at_end[i] += here as usize;
            all &= here;
            ever[i] += (0..=t).any(|s| within(episode.achieved_goal(s), desired, i)) as usize;
        }
        all_at_end += all as usize;
    }
    let n = file.episodes.len();
    println!("{path}: {n} episodes, {points} goal point(s), threshold {threshold} m");
    for i in 0..points {
        println!(
            "point {i}: at its goal at the end in {} ({:.2}), at some step in {} ({:.2})",
            at_end[i],
            at_end[i] as f64 / n.max(1) as f64,
            ever[i],
            ever[i] as f64 / n.max(1) as f64
        );
    }
    println!(
        "all points at the end: {all_at_end} ({:.2})",
        all_at_end as f64 / n.max(1) as f64
    );
}
