//! Quick look at how the DDPG update's batch is best cut into shards:
//! `cargo run --release -p herd-learner --features bench --example bench_update -- [runs] [seconds] [batches…]`.
//! Every run measures, interleaved, each batch size on one thread and on two threads (split
//! between the threads whatever its size), each with shards of at most 128, 256 or 512 rows
//! and uncapped (one shard per thread); it prints the medians.
use std::time::Duration;

use herd_learner::bench::ddpg_updates_shards;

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
    let caps = [usize::MAX, 512, 256, 128];
    // (threads, pool, smallest shard, largest shard)
    let modes: Vec<_> = [(1, &one, usize::MAX), (2, &two, 1)]
        .into_iter()
        .flat_map(|(t, p, min)| caps.iter().map(move |&max| (t, p, min, max)))
        .collect();
    let label = |t: usize, max: usize| {
        let cap = if max == usize::MAX {
            "uncapped".to_string()
        } else {
            format!("≤ {max} rows")
        };
        format!("{t} thread(s), shards {cap}")
    };
    let mut rates = vec![vec![Vec::new(); modes.len()]; batches.len()];
    for run in 0..runs {
        for (b, &batch) in batches.iter().enumerate() {
            for (m, (threads, pool, min, max)) in modes.iter().enumerate() {
                let r = pool.install(|| ddpg_updates_shards(batch, *threads, *min, *max, time));
                println!(
                    "run {run} batch {batch:5} {:32}: {:7.1} updates/s, {:5.1} GFLOP/s",
                    label(*threads, *max),
                    r.updates_per_s,
                    r.gflops
                );
                rates[b][m].push(r.updates_per_s);
            }
        }
    }
    for (b, batch) in batches.iter().enumerate() {
        for (m, (threads, _, _, max)) in modes.iter().enumerate() {
            println!(
                "batch {batch:5} {:32}: {:7.1} updates/s (median of {runs})",
                label(*threads, *max),
                median(rates[b][m].clone())
            );
        }
    }
}
