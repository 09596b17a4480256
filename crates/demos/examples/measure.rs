//! Scripted success rates and generation time:
//! `cargo run --release -p herd-demos --example measure -- [episodes] [threads] [tasks...]`
//! (defaults: 1000 episodes, 2 threads, reach push slide pick_place stack). Prints, per task,
//! the success rate, the failures split by where the object ended (short of the goal, beyond
//! it, beside it) and the success by the object's start → goal distance.
//!
//! Tuning knobs for this example only (environment variables): `HERD_MEASURE_SEED` (default
//! 0), `HERD_MEASURE_BLOCKS` (Stack's number of blocks, default 2), and Slide's `HERD_SLIDE_CHASE_FAR`, `HERD_SLIDE_CHASE_NEAR`, `HERD_SLIDE_CHASE_SWITCH`,
//! `HERD_SLIDE_RAMP`, `HERD_SLIDE_APPROACH` overriding the `ScriptParams` fields of those
//! names.

use std::time::Instant;

mod common;

use herd_demos::{DemoOptions, generate_with, parse_task};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let episodes: usize = args
        .first()
        .map(|s| s.parse().expect("episodes"))
        .unwrap_or(1000);
    let threads: usize = args
        .get(1)
        .map(|s| s.parse().expect("threads"))
        .unwrap_or(2);
    let tasks: Vec<&str> = if args.len() > 2 {
        args[2..].iter().map(|s| s.as_str()).collect()
    } else {
        vec!["reach", "push", "slide", "pick_place", "stack"]
    };
    let options = DemoOptions {
        record_scene: false,
        ..Default::default()
    };
    for task in tasks {
        let mut config = common::config(parse_task(task).expect("task"));
        if let Ok(text) = std::env::var("HERD_MEASURE_BLOCKS") {
            config.n_blocks = text.parse().expect("HERD_MEASURE_BLOCKS");
        }
        let start = Instant::now();
        let params = common::params(&config);
        let seed: u64 =
            std::env::var("HERD_MEASURE_SEED").map_or(0, |s| s.parse().expect("HERD_MEASURE_SEED"));
        let generated = generate_with(&config, &params, episodes, seed, &options, threads, None)
            .expect("generate");
        let wall = start.elapsed().as_secs_f64();
        let r = &generated.report;
        let failed: Vec<u64> = generated
            .episodes
            .iter()
            .zip(&generated.seeds)
            .enumerate()
            .filter(|(_, (e, _))| !e.success())
            .map(|(i, _)| i as u64)
            .take(10)
            .collect();
        // Failures split by where the object ended along the start → goal line.
        let (mut short, mut long, mut wide) = (0, 0, 0);
        for e in generated.episodes.iter().filter(|e| !e.success()) {
            let start = e.achieved_goal(0);
            let end = e.achieved_goal(e.len());
            let goal = e.desired_goal(e.len() - 1);
            let u = [goal[0] - start[0], goal[1] - start[1]];
            let length = (u[0] * u[0] + u[1] * u[1]).sqrt().max(1e-6);
            let d = [end[0] - goal[0], end[1] - goal[1]];
            let along = (d[0] * u[0] + d[1] * u[1]) / length;
            let across = (d[0] * u[1] - d[1] * u[0]).abs() / length;
            if across > along.abs() {
                wide += 1;
            } else if along < 0.0 {
                short += 1;
            } else {
                long += 1;
            }
        }
        // Success by the start → goal distance of the object, in 0.1 m bins.
        let mut bins = [(0usize, 0usize); 10];
        for e in &generated.episodes {
            let start = e.achieved_goal(0);
            let goal = e.desired_goal(e.len() - 1);
            let d = ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt();
            let bin = ((d / 0.1) as usize).min(9);
            bins[bin].0 += 1;
            bins[bin].1 += e.success() as usize;
        }
        let by_distance: Vec<String> = bins
            .iter()
            .enumerate()
            .filter(|(_, (n, _))| *n > 0)
            .map(|(i, (n, ok))| {
                format!(
                    "{:.1}-{:.1} m {:.0}% ({ok}/{n})",
                    i as f64 * 0.1,
                    (i + 1) as f64 * 0.1,
                    100.0 * *ok as f64 / *n as f64
                )
            })
            .collect();
        println!("{task:<11} by distance: {}", by_distance.join(", "));
        println!(
            "{task:<11} failures: {short} short of the goal, {long} beyond it, {wide} beside it"
        );
        println!(
            "{task:<11} success {:.3} ({}/{}), mean length {:.1}, diverged {}, {:.2} s ({} threads); first failed episodes {:?}",
            r.success_rate,
            r.successes,
            r.attempted,
            r.mean_length,
            r.diverged,
            wall,
            threads,
            failed
        );
    }
}
