//! Quick look at the DDPG update speed: `cargo run --release -p herd-learner --example bench_update`.
use std::time::Duration;

fn main() {
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            println!(
                "sgemm 1024 on {threads} thread(s): {:.1} GFLOP/s",
                herd_learner::bench::sgemm_gflops(1024, threads, Duration::from_secs(1))
            );
            for batch in [256, 1024] {
                let r = herd_learner::bench::ddpg_updates(batch, threads, Duration::from_secs(2));
                println!("{r:?}");
            }
        });
    }
}
