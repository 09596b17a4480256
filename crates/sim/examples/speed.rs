//! Prints the environment throughput of every task (release build recommended):
//! `cargo run --release -p herd-sim --example speed [steps]`. `HERD_SIM_ITERATIONS`,
//! `HERD_SIM_PGS` and `HERD_SIM_AVOID_COLLISIONS` (`true` / `false`) override the solver
//! iterations and the controller's collision rows.

use herd_sim::{ArmEnvConfig, bench};

fn main() {
    let steps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("steps"))
        .unwrap_or(2000);
    let mut config = ArmEnvConfig::default();
    if let Ok(i) = std::env::var("HERD_SIM_ITERATIONS") {
        config.physics.solver_iterations = i.parse().expect("iterations");
    }
    if let Ok(i) = std::env::var("HERD_SIM_PGS") {
        config.physics.pgs_iterations = i.parse().expect("pgs iterations");
    }
    if let Ok(v) = std::env::var("HERD_SIM_AVOID_COLLISIONS") {
        config.control.avoid_collisions = v.parse().expect("true or false");
    }
    for b in bench::bench_all(&config, steps).expect("bench") {
        println!(
            "{:<11} one env, one thread: {:>6.0} steps/s ({:>6.0} per CPU-second)   VecEnv {} envs on {} threads: {:>6.0} steps/s",
            b.task,
            b.steps_per_s,
            b.steps_per_cpu_s.unwrap_or(f64::NAN),
            b.vec_envs,
            b.vec_threads,
            b.vec_steps_per_s
        );
    }
}
