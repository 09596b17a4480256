//! `cargo xtask bench`: speed figures of every crate that has them.

use std::time::Duration;

use anyhow::Result;
use clap::Args;
use serde_json::{Value, json};

/// Arguments of `cargo xtask bench`.
#[derive(Args)]
pub struct BenchArgs {
    #[arg(long)]
    pub json: bool,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
}

/// Runs the benchmarks and prints them (one JSON line with `--json`).
pub fn run(as_json: bool, seconds: f64) -> Result<()> {
    let time = Duration::from_secs_f64(seconds);
    let mut learner = Vec::new();
    let mut sgemm = serde_json::Map::new();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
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
    // Environment steps per second per task (one env on one thread; a VecEnv on 2 threads).
    let mut env = serde_json::Map::new();
    for b in herd_sim::bench::bench_all(&herd_sim::ArmEnvConfig::default(), 2000)? {
        if !as_json {
            eprintln!(
                "{}: {:.0} steps/s (1 env, 1 thread), {:.0} steps/s ({} envs, {} threads)",
                b.task, b.steps_per_s, b.vec_steps_per_s, b.vec_envs, b.vec_threads
            );
        }
        env.insert(b.task.clone(), serde_json::to_value(&b)?);
    }
    // IK: median solve time from the ready pose over a grid of tool-down targets, and the
    // warm-started tracking step the controller uses.
    let chain = herd_kinematics::Chain::from_urdf_str(
        herd_sim::PANDA_URDF,
        herd_sim::PANDA_URDF_LABEL,
        "panda_link0",
        "panda_tcp",
    )?;
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let mut solver = herd_kinematics::IkSolver::new(
        chain,
        herd_kinematics::IkSettings {
            rest_posture: Some(ready.to_vec()),
            ..Default::default()
        },
    );
    let (lo, hi) = ([0.35, -0.2, 0.02], [0.65, 0.2, 0.45]);
    let solve = herd_kinematics::bench::ik_solve_time(
        &mut solver,
        &ready,
        &herd_kinematics::bench::grid_targets(lo, hi, 6),
    )?;
    let track = herd_kinematics::bench::ik_tracking_time(
        &mut solver,
        &ready,
        &herd_kinematics::bench::tracking_targets(lo, hi, 1000, 0.02),
    )?;
    if !as_json {
        eprintln!(
            "ik: median solve {:.0} µs from the ready pose, {:.0} µs warm-started tracking",
            solve.median_solve_us, track.median_solve_us
        );
    }
    // HER sampling and the demo file format.
    let sampling: Vec<Value> = herd_buffers::bench::run_default()?
        .iter()
        .map(|b| json!({ "rows": b.rows, "samples_per_s": b.samples_per_s, "batches_per_s": b.batches_per_s }))
        .collect();
    let dir = std::env::temp_dir().join(format!("herd-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let record = herd_record::bench::run(&dir, 100, 50)?;
    std::fs::remove_dir_all(&dir).ok();
    let report: Value = json!({
        "ddpg_update": learner,
        "sgemm_1024_gflops": sgemm,
        "env": env,
        "ik": { "median_solve_us": solve.median_solve_us, "p90_solve_us": solve.p90_solve_us, "tracking_median_us": track.median_solve_us },
        "her_sampling": sampling,
        "demo_file": serde_json::to_value(&record)?,
    });
    if as_json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}
