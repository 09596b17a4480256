//! The errors of herd-kinematics (`KinematicsError`), naming the file and URDF element.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong when building a chain or solving IK.
///
/// `file` is the file name (or the label passed to [`crate::Chain::from_urdf_str`]) the chain
/// was read from; element names are the URDF `name` attributes.
#[derive(Debug, Error)]
pub enum KinematicsError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {path}: {message}")]
    FileUnreadable { path: PathBuf, message: String },
    /// The text is not a URDF the parser accepts.
    #[error("{file}: malformed URDF: {message}")]
    MalformedUrdf { file: String, message: String },
    /// A link named by the caller or by a joint does not exist.
    #[error("{file}: link `{link}` not found ({context})")]
    MissingLink {
        file: String,
        link: String,
        context: String,
    },
    /// Two links or two joints of the file share a name.
    #[error("{file}: {element} `{name}` is defined twice")]
    DuplicateName {
        file: String,
        /// `link` or `joint`.
        element: &'static str,
        name: String,
    },
    /// A joint named by the caller or by a `<mimic>` does not exist.
    #[error("{file}: joint `{joint}` not found ({context})")]
    MissingJoint {
        file: String,
        joint: String,
        context: String,
    },
    /// The links do not form a serial chain from base to tip.
    #[error("{file}: not a serial chain at link `{link}`: {reason}")]
    NotSerialChain {
        file: String,
        link: String,
        reason: String,
    },
    /// A joint on the chain has a type this crate does not model (floating, planar, spherical).
    #[error(
        "{file}: joint `{joint}` has unsupported type {joint_type} (expected revolute, continuous, prismatic or fixed)"
    )]
    UnsupportedJoint {
        file: String,
        joint: String,
        joint_type: String,
    },
    /// A movable joint with an unusable axis or limit.
    #[error("{file}: joint `{joint}`: {reason}")]
    InvalidJoint {
        file: String,
        joint: String,
        reason: String,
    },
    /// A slice handed to the chain or the solver has the wrong length.
    #[error("{what}: expected length {expected}, found {found}")]
    DimensionMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what} is not finite at index {index} (value {value})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// An [`crate::IkSettings`] field is out of range.
    #[error("IkSettings.{field}: {reason}, found {value}")]
    InvalidSetting {
        field: &'static str,
        reason: &'static str,
        value: f64,
    },
    /// The QP solver did not return a usable solution.
    #[error("IK QP solver failed: {status}")]
    QpSolver { status: String },
}

/// Checks a slice's length.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), KinematicsError> {
    if expected == found {
        Ok(())
    } else {
        Err(KinematicsError::DimensionMismatch {
            what,
            expected,
            found,
        })
    }
}

/// Checks that every value is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), KinematicsError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(KinematicsError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}
