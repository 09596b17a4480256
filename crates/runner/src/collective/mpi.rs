//! [`MpiCollective`]: the workers of a run are the ranks of `MPI_COMM_WORLD` (feature `mpi`,
//! over the system's Open MPI or MPICH through the `mpi` crate).
//!
//! **Determinism.** MPI leaves the order in which a reduction adds the ranks' values to the
//! implementation (it depends on the algorithm it picks for the message size and the number
//! of ranks), and floating-point addition is not associative, so an `MPI_Allreduce` of sums
//! need not give the same bits from one layout to the next, nor, for some algorithms, on
//! every rank. This module therefore does not reduce inside MPI. A sum over ranks is a
//! reduce-scatter done by hand followed by an allgather: the buffer is cut into one slice
//! per rank, an `MPI_Alltoall` hands every rank its slice of every rank's buffer, each rank
//! adds its slice's values in rank order (0, 1, …, N − 1) in `f64`, and an `MPI_Allgather`
//! gives every rank every summed slice. Each value is added by one rank in one fixed order,
//! so the result is the same on every rank and from run to run for a given number of ranks,
//! whatever the MPI implementation, the network or the placement of the ranks. Every rank
//! sends and receives about twice the buffer, as a ring allreduce does, so the cost per rank
//! stays flat as ranks are added (latency aside).
//!
//! **Threads.** MPI is initialised with `MPI_THREAD_SERIALIZED`: the training loop calls the
//! collective from inside its rayon pool (not necessarily the main thread), never from two
//! threads at once. [`MpiSession`] stays on the initialising thread and finalises MPI there;
//! the [`MpiCollective`] it hands out is `Send`.
//!
//! **Faults.** A rank that returns an error reaches [`Collective::agree`] with it, and every
//! rank learns the failing rank and its message. A rank that dies (a signal, an abort, an
//! exit without `MPI_Finalize`) is not seen here: the launcher ends the job (Open MPI's
//! `mpirun` kills the remaining ranks as soon as one exits with a non-zero status or without
//! finalising, and says which rank it was).

use ::mpi::Threading;
use ::mpi::environment::Universe;
use ::mpi::topology::SimpleCommunicator;
use ::mpi::traits::{Communicator, CommunicatorCollectives, Root};
use herd_learner::GradientSync;

use super::{Collective, RankFailure};

/// The longest failure message [`Collective::agree`] sends to the other ranks, in bytes; a
/// longer one is cut at a character boundary.
pub const MAX_MESSAGE_BYTES: usize = 4096;

/// Why MPI could not be set up.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MpiError {
    /// `MPI_Init` was already called in this process (only one world per process).
    #[error("MPI is already initialised in this process")]
    AlreadyInitialised,
    /// The MPI library cannot be called from the training loop's threads.
    #[error(
        "the MPI library provides thread support {provided:?}, but herd needs Serialized \
         (the training loop calls MPI from its rayon pool); use an MPI built with thread support"
    )]
    ThreadSupport {
        /// What the library granted.
        provided: Threading,
    },
}

/// MPI itself, for the life of the process's MPI use: dropping it calls `MPI_Finalize`.
///
/// It stays on the thread that created it (it is not `Send`): MPI wants `MPI_Finalize` on
/// the thread that initialised MPI. The [`MpiCollective`] it hands out may travel to the
/// training loop's threads; it must be dropped before the session (a call after
/// `MPI_Finalize` makes the MPI library abort the process with an error).
pub struct MpiSession {
    _universe: Universe,
    /// Not `Send`: finalised on the initialising thread.
    _here: std::marker::PhantomData<*const ()>,
}

impl std::fmt::Debug for MpiSession {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpiSession").finish_non_exhaustive()
    }
}

impl MpiSession {
    /// Initialises MPI (`MPI_Init_thread` with `MPI_THREAD_SERIALIZED`) and returns the
    /// session with the workers of `MPI_COMM_WORLD`. Run outside a launcher, this is a world
    /// of one rank.
    pub fn init() -> Result<(MpiSession, MpiCollective), MpiError> {
        let (universe, provided) = ::mpi::initialize_with_threading(Threading::Serialized)
            .ok_or(MpiError::AlreadyInitialised)?;
        if matches!(provided, Threading::Single | Threading::Funneled) {
            return Err(MpiError::ThreadSupport { provided });
        }
        let world = universe.world();
        let rank = usize::try_from(world.rank()).expect("MPI ranks are non-negative");
        let size = usize::try_from(world.size()).expect("MPI world sizes are positive");
        let collective = MpiCollective {
            world,
            rank,
            size,
            scratch_f32: Scratch::default(),
            scratch_f64: Scratch::default(),
        };
        let session = MpiSession {
            _universe: universe,
            _here: std::marker::PhantomData,
        };
        Ok((session, collective))
    }
}

/// The ranks of `MPI_COMM_WORLD` as the workers of one run (from [`MpiSession::init`]).
pub struct MpiCollective {
    world: SimpleCommunicator,
    rank: usize,
    size: usize,
    /// Scratch of the `f32` sums (gradients).
    scratch_f32: Scratch<f32>,
    /// Scratch of the `f64` sums (normaliser sums, test figures).
    scratch_f64: Scratch<f64>,
}

// SAFETY: the communicator is a handle that MPI lets any thread use once MPI runs with
// `MPI_THREAD_SERIALIZED` (checked in `MpiSession::init`), as long as no two threads call MPI
// at once; every MPI call here takes `&mut self` or happens in a `&self` method that is not
// shared across threads (`MpiCollective` is not `Sync`), and there is one `MpiCollective`
// per process.
unsafe impl Send for MpiCollective {}

impl std::fmt::Debug for MpiCollective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpiCollective")
            .field("rank", &self.rank)
            .field("size", &self.size)
            .finish_non_exhaustive()
    }
}

impl MpiCollective {
    /// The name of the machine this rank runs on (`MPI_Get_processor_name`).
    pub fn processor_name(&self) -> String {
        ::mpi::environment::processor_name().unwrap_or_else(|_| "unknown".to_string())
    }

    /// Waits until every rank got here.
    pub fn barrier(&self) {
        self.world.barrier();
    }

    /// Ends the whole job at once (`MPI_Abort`): for a rank that cannot reach the next
    /// collective call, so that the others do not wait for it.
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }
}

/// A value type the rank-order sums handle (accumulated in `f64`).
trait Summable: ::mpi::datatype::Equivalence + Copy + Default {
    fn to_f64(self) -> f64;
    fn from_f64(x: f64) -> Self;
}

impl Summable for f32 {
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn from_f64(x: f64) -> Self {
        x as f32
    }
}

impl Summable for f64 {
    fn to_f64(self) -> f64 {
        self
    }
    fn from_f64(x: f64) -> Self {
        x
    }
}

/// Scratch buffers of the rank-order sums (grown once to the largest buffer).
#[derive(Default)]
struct Scratch<T> {
    send: Vec<T>,
    recv: Vec<T>,
    mine: Vec<T>,
    all: Vec<T>,
}

/// Replaces `values` by `scale ×` their sum over ranks, each value added in rank order by
/// the rank that owns its slice (see the module header).
fn sum_in_rank_order<T: Summable>(
    world: &SimpleCommunicator,
    size: usize,
    values: &mut [T],
    scale: f64,
    scratch: &mut Scratch<T>,
) {
    let n = values.len();
    let chunk = n.div_ceil(size).max(1);
    let padded = chunk * size;
    for buffer in [&mut scratch.send, &mut scratch.recv, &mut scratch.all] {
        if buffer.len() < padded {
            buffer.resize(padded, T::default());
        }
    }
    if scratch.mine.len() < chunk {
        scratch.mine.resize(chunk, T::default());
    }
    let send = &mut scratch.send[..padded];
    send[..n].copy_from_slice(values);
    send[n..].fill(T::default());
    // recv[r · chunk + i] = element `rank · chunk + i` of rank r's buffer.
    world.all_to_all_into(&send[..], &mut scratch.recv[..padded]);
    let recv = &scratch.recv[..padded];
    let mine = &mut scratch.mine[..chunk];
    for (i, m) in mine.iter_mut().enumerate() {
        let mut sum = 0.0f64;
        for r in 0..size {
            sum += recv[r * chunk + i].to_f64();
        }
        *m = T::from_f64(sum * scale);
    }
    world.all_gather_into(&mine[..], &mut scratch.all[..padded]);
    values.copy_from_slice(&scratch.all[..n]);
}

impl GradientSync for MpiCollective {
    /// The mean over ranks, summed in rank order in `f64` (the same bits on every rank).
    fn average(&mut self, gradients: &mut [f32]) {
        if self.size == 1 {
            return;
        }
        let scale = 1.0 / self.size as f64;
        sum_in_rank_order(
            &self.world,
            self.size,
            gradients,
            scale,
            &mut self.scratch_f32,
        );
    }
}

impl Collective for MpiCollective {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    /// The sum over ranks in rank order.
    fn sum_f64(&mut self, values: &mut [f64]) {
        if self.size == 1 {
            return;
        }
        sum_in_rank_order(&self.world, self.size, values, 1.0, &mut self.scratch_f64);
    }

    fn broadcast_f32(&mut self, values: &mut [f32]) {
        if self.size == 1 {
            return;
        }
        self.world.process_at_rank(0).broadcast_into(values);
    }

    fn broadcast_f64(&mut self, values: &mut [f64]) {
        if self.size == 1 {
            return;
        }
        self.world.process_at_rank(0).broadcast_into(values);
    }

    /// One allgather of a status word per rank (−1: fine, else the length of its message),
    /// then a broadcast of the first failing rank's message from that rank.
    fn agree(&mut self, outcome: Result<(), String>) -> Result<(), RankFailure> {
        let mut message = outcome.err();
        if let Some(m) = &mut message {
            truncate_at_char(m, MAX_MESSAGE_BYTES);
        }
        if self.size == 1 {
            return match message {
                None => Ok(()),
                Some(message) => Err(RankFailure { rank: 0, message }),
            };
        }
        let status: i64 = message.as_ref().map_or(-1, |m| m.len() as i64);
        let mut all = vec![0i64; self.size];
        self.world.all_gather_into(&status, &mut all[..]);
        let Some(failed) = all.iter().position(|&s| s >= 0) else {
            return Ok(());
        };
        // Every rank received the same lengths; a length beyond the cap is a peer that does
        // not follow this protocol, and nothing is allocated for it.
        let len = usize::try_from(all[failed])
            .unwrap_or(0)
            .min(MAX_MESSAGE_BYTES);
        let mut bytes = vec![0u8; len];
        if failed == self.rank {
            let m = message.as_deref().unwrap_or_default().as_bytes();
            bytes.copy_from_slice(&m[..len]);
        }
        let root = i32::try_from(failed).expect("ranks fit an MPI int");
        self.world
            .process_at_rank(root)
            .broadcast_into(&mut bytes[..]);
        Err(RankFailure {
            rank: failed,
            message: String::from_utf8_lossy(&bytes).into_owned(),
        })
    }
}

/// Cuts `s` to at most `max` bytes, at a character boundary.
fn truncate_at_char(s: &mut String, max: usize) {
    if s.len() <= max {
        return;
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    s.truncate(end);
}

#[cfg(test)]
mod tests {
    use super::truncate_at_char;

    #[test]
    fn long_messages_are_cut_at_a_character_boundary() {
        let mut s = "aé".repeat(3); // "aéaéaé": é is two bytes
        truncate_at_char(&mut s, 5);
        assert_eq!(s, "aéa");
        truncate_at_char(&mut s, 2);
        assert_eq!(s, "a");
        let mut short = "ok".to_string();
        truncate_at_char(&mut short, 10);
        assert_eq!(short, "ok");
    }
}
