//! Where the second thread of a DDPG update loses time:
//! `cargo run --release -p herd-learner --features bench --example update_phases -- [runs] [seconds] [batches…]`.
//! Every run times, interleaved, each batch size on one and on two threads, call by call:
//! the gradients (the shards' passes and the gradient sum), the whole update (the same plus
//! the finiteness checks and Adam) and the target networks' Polyak step. It prints the
//! medians over the runs in milliseconds and the two-thread speed-up of each part.
use std::time::Duration;

use herd_learner::bench::{UpdatePhases, ddpg_update_phases};

/// A part of the update, read from one measurement.
type Part = fn(&UpdatePhases) -> f64;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(3);
    let secs: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let mut batches: Vec<usize> = args.iter().skip(2).filter_map(|s| s.parse().ok()).collect();
    if batches.is_empty() {
        batches = vec![256, 1024];
    }
    let time = Duration::from_secs_f64(secs);
    let pools: Vec<_> = [1, 2]
        .into_iter()
        .map(
            |n| match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
                Ok(p) => (n, p),
                Err(e) => {
                    eprintln!("update_phases: cannot start {n} threads: {e}");
                    std::process::exit(1);
                }
            },
        )
        .collect();
    // [batch][threads] → the runs' measurements
    let mut all: Vec<Vec<Vec<UpdatePhases>>> = vec![vec![Vec::new(); pools.len()]; batches.len()];
    for run in 0..runs {
        for (b, &batch) in batches.iter().enumerate() {
            for (t, (threads, pool)) in pools.iter().enumerate() {
                let p = pool.install(|| ddpg_update_phases(batch, *threads, time));
                println!(
                    "run {run} batch {batch:5} {threads} thread(s): gradients {:7.3} ms, update {:7.3} ms, target {:6.3} ms",
                    p.gradients_s * 1e3,
                    p.update_s * 1e3,
                    p.target_s * 1e3
                );
                all[b][t].push(p);
            }
        }
    }
    for (b, batch) in batches.iter().enumerate() {
        let med = |t: usize, f: Part| median(all[b][t].iter().map(f).collect());
        let parts: [(&str, Part); 4] = [
            ("gradients (shards + sum)", |p| p.gradients_s),
            ("checks + Adam (update − gradients)", |p| {
                p.update_s - p.gradients_s
            }),
            ("target Polyak step", |p| p.target_s),
            ("update + target step", |p| p.update_s + p.target_s),
        ];
        for (name, f) in parts {
            let (one, two) = (med(0, f), med(1, f));
            println!(
                "batch {batch:5} {name:36}: 1 thread {:8.3} ms, 2 threads {:8.3} ms, speed-up {:5.2}× (medians of {runs})",
                one * 1e3,
                two * 1e3,
                one / two
            );
        }
    }
}
