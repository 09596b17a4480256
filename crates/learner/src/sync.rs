//! How the gradients one process computed are combined with those of other workers before
//! each optimiser step: the seam for data-parallel training (the reference's `MpiAdam`
//! averages gradients over MPI workers before its Adam step).

/// Combines a flat gradient buffer with the other workers' in place, so that every worker
/// applies the same step. Called once per network per update, in a fixed order (critics
/// first, then the actor when it is due), with the buffer that goes to Adam.
pub trait GradientSync {
    /// Replaces `gradients` by their mean over all workers.
    fn average(&mut self, gradients: &mut [f32]);
}

/// One worker: gradients are used as computed.
#[derive(Debug, Clone, Copy, Default)]
pub struct LocalSync;

impl GradientSync for LocalSync {
    fn average(&mut self, _gradients: &mut [f32]) {}
}
