//! The state of a light environment between steps, exported and imported so that a training
//! run can stop and continue bit for bit.

use rand_chacha::ChaCha8Rng;

use crate::EnvError;

/// Everything that decides what a light environment does next: its generator (which draws
/// the next episode's start), its numbers (per environment, in the order its
/// `export_state` documents) and the steps taken in the current episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvState {
    /// The environment's random generator, at its current position.
    pub rng: ChaCha8Rng,
    /// The environment's numeric state (its layout is each environment's own).
    pub values: Vec<f64>,
    /// Steps taken in the current episode.
    pub steps: usize,
}

/// Checks that `values` has `expected` finite entries.
pub(crate) fn check_values(
    env: &'static str,
    state: &EnvState,
    expected: usize,
) -> Result<(), EnvError> {
    if state.values.len() != expected {
        return Err(EnvError::InvalidState {
            env,
            reason: format!("{} values, expected {expected}", state.values.len()),
        });
    }
    if let Some(i) = state.values.iter().position(|v| !v.is_finite()) {
        return Err(EnvError::InvalidState {
            env,
            reason: format!("value {i} is not finite"),
        });
    }
    Ok(())
}
