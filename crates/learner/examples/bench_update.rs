//! Quick look at the DDPG update speed:
//! `cargo run --release -p herd-learner --features bench --example bench_update -- [runs] [seconds] [batches…]`.
//! Every run measures, interleaved, each batch size on one thread and on two threads with the
//! batch split between them whatever its size; it prints the medians.
use std::time::Duration;

use herd_learner::bench::ddpg_updates_split;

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
        batches = vec![64, 128, 256, 1024];
    }
    let time = Duration::from_secs_f64(secs);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let (one, two) = (pool(1), pool(2));
    // (label, pool, threads, smallest shard)
    let modes = [
        ("1 thread", &one, 1, usize::MAX),
        ("2 threads, split", &two, 2, 1),
    ];
    let mut rates = vec![vec![Vec::new(); modes.len()]; batches.len()];
    for run in 0..runs {
        for (b, &batch) in batches.iter().enumerate() {
            for (m, (label, pool, threads, min)) in modes.iter().enumerate() {
                let r = pool.install(|| ddpg_updates_split(batch, *threads, *min, time));
                println!(
                    "run {run} batch {batch:5} {label:17}: {:7.1} updates/s, {:5.1} GFLOP/s",
                    r.updates_per_s, r.gflops
                );
                rates[b][m].push(r.updates_per_s);
            }
        }
    }
    for (b, batch) in batches.iter().enumerate() {
        let med: Vec<f64> = rates[b].iter().map(|r| median(r.clone())).collect();
        println!(
            "batch {batch:5}: 1 thread {:7.1}, 2 threads split {:7.1} updates/s ({:.2}x)",
            med[0],
            med[1],
            med[1] / med[0]
        );
    }
}
