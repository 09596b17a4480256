//! The workers of one training run and what they exchange: the seam for data-parallel
//! training over several processes (as the HER reference trains with MPI workers). A run in
//! one process uses [`SingleProcess`], for which every operation is the identity.
//!
//! Every worker calls the same operations in the same order with buffers of the same
//! length; an implementation may rely on that (MPI collectives do).
//!
//! With the `mpi` feature, `mpi::MpiCollective` (from `mpi::MpiSession`) makes the ranks of an MPI job the workers.

use herd_learner::{GradientSync, TensorData, TensorMap};

#[cfg(feature = "mpi")]
pub mod mpi;

/// The group of workers a run trains with.
///
/// `Send`, since the training loop runs on its thread pool.
pub trait Collective: GradientSync + Send {
    /// This worker's index, 0 for the one that writes logs, checkpoints and state.
    fn rank(&self) -> usize;
    /// Number of workers.
    fn size(&self) -> usize;
    /// Replaces `values` by their sum over all workers (normaliser sums, test statistics).
    fn sum_f64(&mut self, values: &mut [f64]);
    /// Replaces `values` on every worker by rank 0's (initial parameters).
    fn broadcast_f32(&mut self, values: &mut [f32]);
    /// Replaces `values` on every worker by rank 0's (normaliser sums, counters).
    fn broadcast_f64(&mut self, values: &mut [f64]);
    /// Every worker reports whether it can go on; returns the first failure of any rank (by
    /// rank order) with that rank's message, so that all workers stop together.
    fn agree(&mut self, outcome: Result<(), String>) -> Result<(), RankFailure>;
}

/// A worker that failed, as every worker learns it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("worker {rank} failed: {message}")]
pub struct RankFailure {
    /// The failing worker's rank.
    pub rank: usize,
    /// What it reported.
    pub message: String,
}

/// A run of one process.
#[derive(Debug, Clone, Copy, Default)]
pub struct SingleProcess;

impl GradientSync for SingleProcess {
    fn average(&mut self, _gradients: &mut [f32]) {}
}

impl Collective for SingleProcess {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_f64(&mut self, _values: &mut [f64]) {}
    fn broadcast_f32(&mut self, _values: &mut [f32]) {}
    fn broadcast_f64(&mut self, _values: &mut [f64]) {}
    fn agree(&mut self, outcome: Result<(), String>) -> Result<(), RankFailure> {
        outcome.map_err(|message| RankFailure { rank: 0, message })
    }
}

/// Replaces every tensor of `map` by rank 0's, in name order: a learner's whole state
/// (weights, targets, optimiser moments, normaliser sums) made the same on every worker.
/// Every worker must hold the same names and shapes (the same config), as
/// [`Collective`] requires of all its calls.
pub fn broadcast_tensors(collective: &mut dyn Collective, map: &mut TensorMap) {
    for tensor in map.values_mut() {
        match &mut tensor.data {
            TensorData::F32(values) => collective.broadcast_f32(values),
            TensorData::F64(values) => collective.broadcast_f64(values),
        }
    }
}
