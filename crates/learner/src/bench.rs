//! Speed measurements of the learner for `cargo xtask bench` (not tests: nothing here
//! asserts a time).

use std::time::{Duration, Instant};

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use herd_core::Batch;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{Ddpg, DdpgConfig};

/// Result of one DDPG update benchmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateBench {
    /// Rows per update.
    pub batch: usize,
    /// Threads of the update.
    pub threads: usize,
    /// Updates per second of wall time.
    pub updates_per_s: f64,
    /// Estimated floating-point operations of the update per second, 10^9 (`Ddpg::flops_per_update`).
    pub gflops: f64,
}

fn fetch_batch(rows: usize, seed: u64) -> Batch {
    let (obs, goal, act) = (25, 3, 4);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut b = Batch::with_capacity(obs, goal, act, rows);
    for _ in 0..rows {
        b.observations
            .extend((0..obs).map(|_| rng.random_range(-1.0f32..1.0)));
        b.next_observations
            .extend((0..obs).map(|_| rng.random_range(-1.0f32..1.0)));
        b.desired_goals
            .extend((0..goal).map(|_| rng.random_range(-1.0f32..1.0)));
        b.actions
            .extend((0..act).map(|_| rng.random_range(-1.0f32..1.0)));
        b.rewards.push(-1.0);
        b.terminated.push(0.0);
        b.is_demo.push(false);
    }
    b
}

/// DDPG updates per second for the reference networks (3 × 256, 28-d input, 4-d action) on
/// `batch` rows with `threads` threads, measured over at least `min_time`. Must run inside a
/// rayon pool of at least `threads` threads when `threads > 1`.
pub fn ddpg_updates(batch: usize, threads: usize, min_time: Duration) -> UpdateBench {
    ddpg_updates_split(batch, threads, crate::ddpg::MIN_SHARD_ROWS, min_time)
}

/// [`ddpg_updates`] with the batch split between the threads only when every shard keeps at
/// least `min_shard_rows` rows (see [`Ddpg::set_min_shard_rows`]).
pub fn ddpg_updates_split(
    batch: usize,
    threads: usize,
    min_shard_rows: usize,
    min_time: Duration,
) -> UpdateBench {
    ddpg_updates_shards(
        batch,
        threads,
        min_shard_rows,
        crate::ddpg::MAX_SHARD_ROWS,
        min_time,
    )
}

/// [`ddpg_updates_split`] with shards also capped at `max_shard_rows` rows (see
/// [`Ddpg::set_max_shard_rows`]; `usize::MAX` cuts the batch only between the threads).
pub fn ddpg_updates_shards(
    batch: usize,
    threads: usize,
    min_shard_rows: usize,
    max_shard_rows: usize,
    min_time: Duration,
) -> UpdateBench {
    let mut config = DdpgConfig::reference(25, 3, 4, 50);
    config.batch_capacity = batch;
    config.threads = threads;
    let mut ddpg = Ddpg::new(config).expect("reference config is valid");
    ddpg.set_min_shard_rows(min_shard_rows);
    ddpg.set_max_shard_rows(max_shard_rows);
    let b = fetch_batch(batch, 1);
    for _ in 0..3 {
        ddpg.update(&b, false).expect("finite");
    }
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed() < min_time || n < 5 {
        ddpg.update(&b, false).expect("finite");
        n += 1;
    }
    let secs = start.elapsed().as_secs_f64();
    let updates_per_s = n as f64 / secs;
    UpdateBench {
        batch,
        threads,
        updates_per_s,
        gflops: updates_per_s * ddpg.flops_per_update(batch) / 1e9,
    }
}

/// GFLOP/s of a large square f32 matrix product with faer on `threads` threads: the
/// practical peak the update is compared with.
pub fn sgemm_gflops(size: usize, threads: usize, min_time: Duration) -> f64 {
    let a = Mat::<f32>::from_fn(size, size, |i, j| ((i * 7 + j * 3) % 11) as f32 * 0.1);
    let b = Mat::<f32>::from_fn(size, size, |i, j| ((i * 5 + j) % 13) as f32 * 0.1);
    let mut c = Mat::<f32>::zeros(size, size);
    let par = if threads > 1 {
        Par::rayon(threads)
    } else {
        Par::Seq
    };
    matmul(c.as_mut(), Accum::Replace, a.as_ref(), b.as_ref(), 1.0, par);
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed() < min_time || n < 3 {
        matmul(c.as_mut(), Accum::Replace, a.as_ref(), b.as_ref(), 1.0, par);
        n += 1;
    }
    2.0 * (size as f64).powi(3) * n as f64 / start.elapsed().as_secs_f64() / 1e9
}

/// Mean wall time of the parts of one DDPG update (see [`ddpg_update_phases`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdatePhases {
    /// Rows per update.
    pub batch: usize,
    /// Threads of the update.
    pub threads: usize,
    /// Seconds of `Ddpg::compute_gradients`: the shards' forward and backward passes and the
    /// sum of their gradients.
    pub gradients_s: f64,
    /// Seconds of `Ddpg::update`: the same gradients, their finiteness checks and the Adam
    /// steps.
    pub update_s: f64,
    /// Seconds of `Ddpg::update_target` (the Polyak averaging, on the calling thread).
    pub target_s: f64,
}

/// Times the parts of a DDPG update of the reference networks on `batch` rows with `threads`
/// threads, interleaved call by call for at least `min_time`: the gradients alone, the whole
/// update and the target update. `update_s − gradients_s` is the cost of the checks and the
/// Adam steps. Must run inside a rayon pool of at least `threads` threads when `threads > 1`.
pub fn ddpg_update_phases(batch: usize, threads: usize, min_time: Duration) -> UpdatePhases {
    let mut config = DdpgConfig::reference(25, 3, 4, 50);
    config.batch_capacity = batch;
    config.threads = threads;
    let mut ddpg = Ddpg::new(config).expect("reference config is valid");
    let b = fetch_batch(batch, 1);
    for _ in 0..3 {
        ddpg.update(&b, false).expect("finite");
    }
    let (mut grads, mut update, mut target) = (0.0, 0.0, 0.0);
    let start = Instant::now();
    let mut n = 0u32;
    while start.elapsed() < min_time || n < 5 {
        let t = Instant::now();
        ddpg.compute_gradients(&b, false).expect("finite");
        grads += t.elapsed().as_secs_f64();
        let t = Instant::now();
        ddpg.update(&b, false).expect("finite");
        update += t.elapsed().as_secs_f64();
        let t = Instant::now();
        ddpg.update_target();
        target += t.elapsed().as_secs_f64();
        n += 1;
    }
    let n = f64::from(n);
    UpdatePhases {
        batch,
        threads,
        gradients_s: grads / n,
        update_s: update / n,
        target_s: target / n,
    }
}
