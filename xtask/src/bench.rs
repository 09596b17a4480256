//! `cargo xtask bench`: speed figures of every crate that has them.

use std::time::Duration;

use anyhow::Result;
use serde_json::{json, Value};

/// Runs the benchmarks and prints them (one JSON line with `--json`).
pub fn run(as_json: bool, seconds: f64) -> Result<()> {
    let time = Duration::from_secs_f64(seconds);
    let mut learner = Vec::new();
    let mut sgemm = serde_json::Map::new();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        pool.install(|| {
            let peak = herd_learner::bench::sgemm_gflops(1024, threads, time);
            sgemm.insert(format!("threads_{threads}"), json!(peak));
            for batch in [256usize, 1024] {
                let r = herd_learner::bench::ddpg_updates(batch, threads, time);
                learner.push(json!({
                    "batch": batch,
                    "threads": threads,
                    "updates_per_s": r.updates_per_s,
                    "gflops": r.gflops,
                    "sgemm_peak_gflops": peak,
                }));
                if !as_json {
                    eprintln!(
                        "ddpg update 3x256, batch {batch}, {threads} thread(s): {:.1} updates/s, {:.1} GFLOP/s (sgemm peak {:.1})",
                        r.updates_per_s, r.gflops, peak
                    );
                }
            }
        });
    }
    let report: Value = json!({
        "ddpg_update": learner,
        "sgemm_1024_gflops": sgemm,
    });
    if as_json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}
