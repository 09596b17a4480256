//! Benchmark (not a test): the size and write time of a run's resume state with a full
//! 1,000,000-transition replay buffer, against the wall time of one epoch at the config's
//! settings (default `configs/pick_place_bc.toml`, the default job's config: 50 cycles of 2
//! episodes and 40 updates of 256 rows). Run from the repository root on an idle machine:
//!
//! `cargo run --release -p herd-runner --example state_bench [-- CONFIG]`

use std::path::PathBuf;
use std::time::Instant;

use herd_runner::config::TrainConfig;
use herd_runner::train::RunOptions;
use herd_runner::trainer::{Trainer, state_path};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let config = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("configs/pick_place_bc.toml"));
    let mut cfg = TrainConfig::load(&config)?;
    cfg.training.n_epochs = 1;
    cfg.training.state_every = 0;
    let dir = std::env::temp_dir().join(format!("herd-state-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.training.threads)
        .build()?;
    let result = pool.install(|| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let mut trainer = Trainer::single(&cfg, &dir, &RunOptions::default())?;
        let start = Instant::now();
        trainer.run()?;
        let epoch_s = start.elapsed().as_secs_f64();
        // Fill the replay buffer to its capacity with copies of the epoch's episodes.
        let episodes: Vec<_> = trainer.own_replay().episodes().cloned().collect();
        let capacity = trainer.own_replay().capacity_transitions();
        let mut i = 0;
        while trainer.own_replay().len_transitions() + episodes[i % episodes.len()].len()
            <= capacity
        {
            trainer.store_episode(episodes[i % episodes.len()].clone())?;
            i += 1;
        }
        let transitions = trainer.own_replay().len_transitions();
        let mut times = Vec::new();
        for _ in 0..5 {
            let start = Instant::now();
            trainer.write_state()?;
            times.push(start.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let mut encode = Vec::new();
        for _ in 0..3 {
            let start = Instant::now();
            let bytes = trainer.state_bytes();
            encode.push(start.elapsed().as_secs_f64());
            drop(bytes);
        }
        encode.sort_by(f64::total_cmp);
        let size = std::fs::metadata(state_path(&dir, 0))?.len();
        let write_s = times[2];
        println!(
            "{}: epoch {epoch_s:.1} s; state with {transitions} transitions: {:.1} MB, written in {write_s:.3} s (median of 5, range {:.3}..{:.3} s; encoding and checksum {:.3} s, median of 3) = {:.2} % of the epoch",
            config.display(),
            size as f64 / 1e6,
            times[0],
            times[4],
            encode[1],
            100.0 * write_s / epoch_s
        );
        Ok(())
    });
    let _ = std::fs::remove_dir_all(&dir);
    result.map_err(|e| e as Box<dyn std::error::Error>)
}
