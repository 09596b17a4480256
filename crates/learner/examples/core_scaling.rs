//! What two cores give the update's product kernel on this machine, before any learner code:
//! `cargo run --release -p herd-learner --example core_scaling -- [runs] [seconds]`.
//! Each run times faer's sequential `256 × 256 · 256 × 256` f32 product (the hidden layers'
//! forward product on a 256-row shard, operands in the core's cache) on one thread, then on
//! two threads at once, each with its own operands and no synchronisation between them; it
//! prints the medians and the two-thread aggregate over the one-thread rate. A ratio well
//! under 2 means the cores themselves do not scale (shared physical cores, a lower clock with
//! both busy, other work on the machine), which bounds what the update's split can reach.
use std::time::{Duration, Instant};

use faer::{Accum, Mat, Par};

/// GFLOP/s of repeated products on the calling thread for at least `time`.
fn products(time: Duration) -> f64 {
    let n = 256;
    let a = Mat::<f32>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 17) as f32 / 17.0 - 0.5);
    let b = Mat::<f32>::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 13) as f32 / 13.0 - 0.5);
    let mut c = Mat::<f32>::zeros(n, n);
    let mut run = || {
        faer::linalg::matmul::matmul(
            c.as_mut(),
            Accum::Replace,
            a.as_ref(),
            b.as_ref(),
            1.0,
            Par::Seq,
        )
    };
    for _ in 0..10 {
        run();
    }
    let start = Instant::now();
    let mut count = 0u64;
    while start.elapsed() < time {
        for _ in 0..16 {
            run();
        }
        count += 16;
    }
    2.0 * (n * n * n) as f64 * count as f64 / start.elapsed().as_secs_f64() / 1e9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(5);
    let secs: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let time = Duration::from_secs_f64(secs);
    let (mut one, mut two) = (Vec::new(), Vec::new());
    for run in 0..runs {
        let single = products(time);
        let pair: f64 = std::thread::scope(|s| {
            let h = [s.spawn(|| products(time)), s.spawn(|| products(time))];
            h.into_iter()
                .map(|h| h.join().expect("product thread"))
                .sum()
        });
        println!(
            "run {run}: 1 thread {single:6.1} GFLOP/s, 2 threads {pair:6.1} GFLOP/s together ({:.2}×)",
            pair / single
        );
        one.push(single);
        two.push(pair);
    }
    let (one, two) = (median(one), median(two));
    println!(
        "median of {runs}: 1 thread {one:.1} GFLOP/s, 2 threads {two:.1} GFLOP/s together: {:.2}× one thread",
        two / one
    );
}
