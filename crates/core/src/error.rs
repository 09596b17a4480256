//! The errors of herd-core (`CoreError`): mismatched lengths and non-finite values.

use thiserror::Error;

/// Errors raised when data handed to the vocabulary types does not fit their dimensions.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A vector had the wrong length.
    #[error("{what}: expected length {expected}, found {found}")]
    Length {
        /// What has the wrong length.
        what: &'static str,
        /// The length its dimensions demand.
        expected: usize,
        /// The length it has.
        found: usize,
    },
    /// An episode was closed or used before it held any step.
    #[error("episode has no steps")]
    EmptyEpisode,
    /// A value that must be finite was not (NaN or infinite).
    #[error("{what} is not finite at index {index}")]
    NotFinite {
        /// The array holding the value.
        what: &'static str,
        /// Its index in the array.
        index: usize,
    },
}

pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), CoreError> {
    if expected == found {
        Ok(())
    } else {
        Err(CoreError::Length {
            what,
            expected,
            found,
        })
    }
}
