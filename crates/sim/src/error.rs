//! The errors of the simulator (`SimError`), naming the file and element at fault.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of the simulator: every message names the file and the element at fault.
#[derive(Debug, Error)]
pub enum SimError {
    /// The robot file could not be read.
    #[error("{path}: cannot read the robot file: {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The robot file is not a valid URDF document.
    #[error("{path}: malformed URDF: {message}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// The URDF parser's message.
        message: String,
    },
    /// A joint names a link that the file does not define.
    #[error("{path}: joint `{joint}` names {role} link `{link}`, which is not defined")]
    MissingLink {
        /// The URDF file.
        path: PathBuf,
        /// The joint whose link is missing.
        joint: String,
        /// The role the config gives the link (e.g. `tool`, `finger`).
        role: &'static str,
        /// The link name that was looked for.
        link: String,
    },
    /// The config names a link or joint that the file does not define.
    #[error("{path}: the config names {what} `{name}`, which the file does not define")]
    MissingElement {
        /// The URDF file.
        path: PathBuf,
        /// The kind of element (`link`, `joint`).
        what: &'static str,
        /// The name that was looked for.
        name: String,
    },
    /// A link has several parent joints, or the links form a loop.
    #[error("{path}: not a tree of serial chains: {detail}")]
    NonSerial {
        /// The URDF file.
        path: PathBuf,
        /// Where the chain branches or breaks.
        detail: String,
    },
    /// An element of the file holds a value the physics cannot use (a non-finite number, a
    /// mass or inertia that is not positive, a limit whose lower bound exceeds its upper, a
    /// duplicated name).
    #[error("{path}: {element}: {detail}")]
    BadElement {
        /// The URDF file.
        path: PathBuf,
        /// The element at fault, e.g. ``link `panda_link3` <inertial> <mass>``.
        element: String,
        /// What is wrong with the element's value.
        detail: String,
    },
    /// A joint of the file cannot be used in the role the config gives it.
    #[error("{path}: joint `{joint}`: expected {expected}, found {found}")]
    BadJoint {
        /// The URDF file.
        path: PathBuf,
        /// The joint's name.
        joint: String,
        /// The joint type or axis the role needs.
        expected: String,
        /// The joint's type or axis in the file.
        found: String,
    },
    /// The kinematic chain could not be built (from herd-kinematics).
    #[error(transparent)]
    Kinematics(#[from] herd_kinematics::KinematicsError),
    /// A config value is out of its domain.
    #[error("config field `{field}`: expected {expected}, found {found}")]
    Config {
        /// The config field, dotted (e.g. `physics.dt`).
        field: &'static str,
        /// The domain it must lie in.
        expected: String,
        /// The value given.
        found: String,
    },
    /// An action slice of the wrong length.
    #[error("action: expected length {expected}, found {found}")]
    ActionLength {
        /// The action length of the environment's action mode.
        expected: usize,
        /// The length of the action given.
        found: usize,
    },
    /// An arm posture of the wrong length or with a non-finite value.
    #[error("posture: expected {expected} finite joint values, found {found}")]
    Posture {
        /// The chain's number of joints.
        expected: usize,
        /// The values given.
        found: String,
    },
    /// A snapshot that does not fit this environment or cannot be decoded.
    #[error("snapshot: {0}")]
    Snapshot(String),
    /// Rendering a picture failed.
    #[error("{path}: cannot render: {message}")]
    Render {
        /// The PNG file that was to be written.
        path: PathBuf,
        /// The renderer's message.
        message: String,
    },
    /// No config value for this task name.
    #[error("unknown task `{0}`: expected one of reach, push, slide, pick_place, stack")]
    UnknownTask(String),
    /// The thread pool of a `VecEnv` could not be built (feature `parallel`).
    #[cfg(feature = "parallel")]
    #[error("vec_env: a pool of {threads} threads: {source}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// rayon's error.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
}
