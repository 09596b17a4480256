//! The errors of the simulator (`SimError`), naming the file and element at fault.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of the simulator: every message names the file and the element at fault.
#[derive(Debug, Error)]
pub enum SimError {
    /// The robot file could not be read.
    #[error("{path}: cannot read the robot file: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The robot file is not a valid URDF document.
    #[error("{path}: malformed URDF: {message}")]
    Urdf { path: PathBuf, message: String },
    /// A joint names a link that the file does not define.
    #[error("{path}: joint `{joint}` names {role} link `{link}`, which is not defined")]
    MissingLink {
        path: PathBuf,
        joint: String,
        role: &'static str,
        link: String,
    },
    /// The config names a link or joint that the file does not define.
    #[error("{path}: the config names {what} `{name}`, which the file does not define")]
    MissingElement {
        path: PathBuf,
        what: &'static str,
        name: String,
    },
    /// A link has several parent joints, or the links form a loop.
    #[error("{path}: not a tree of serial chains: {detail}")]
    NonSerial { path: PathBuf, detail: String },
    /// An element of the file holds a value the physics cannot use (a non-finite number, a
    /// mass or inertia that is not positive, a limit whose lower bound exceeds its upper, a
    /// duplicated name).
    #[error("{path}: {element}: {detail}")]
    BadElement {
        path: PathBuf,
        /// The element at fault, e.g. ``link `panda_link3` <inertial> <mass>``.
        element: String,
        detail: String,
    },
    /// A joint of the file cannot be used in the role the config gives it.
    #[error("{path}: joint `{joint}`: expected {expected}, found {found}")]
    BadJoint {
        path: PathBuf,
        joint: String,
        expected: String,
        found: String,
    },
    /// The kinematic chain could not be built (from herd-kinematics).
    #[error(transparent)]
    Kinematics(#[from] herd_kinematics::KinematicsError),
    /// A config value is out of its domain.
    #[error("config field `{field}`: expected {expected}, found {found}")]
    Config {
        field: &'static str,
        expected: String,
        found: String,
    },
    /// An action slice of the wrong length.
    #[error("action: expected length {expected}, found {found}")]
    ActionLength { expected: usize, found: usize },
    /// A snapshot that does not fit this environment or cannot be decoded.
    #[error("snapshot: {0}")]
    Snapshot(String),
    /// Rendering a picture failed.
    #[error("{path}: cannot render: {message}")]
    Render { path: PathBuf, message: String },
    /// No config value for this task name.
    #[error("unknown task `{0}`: expected one of reach, push, slide, pick_place, stack")]
    UnknownTask(String),
}
