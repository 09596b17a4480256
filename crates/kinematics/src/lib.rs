//! # herd-kinematics — forward kinematics and QP differential IK of a serial URDF chain
//!
//! This crate owns the arm's geometry as the controller sees it:
//!
//! * [`Chain`] — the serial chain from a base link to a tip link of a URDF (read with
//!   `urdf-rs`): movable joints (revolute, continuous, prismatic) with their [`JointLimit`]s,
//!   fixed joints folded into the link transforms. [`Chain::forward`] gives the tip [`Pose`],
//!   [`Chain::link_poses`] every link frame, [`Chain::jacobian`] the geometric Jacobian.
//! * [`IkSolver`] — differential inverse kinematics posed as a small QP and solved with
//!   clarabel: track a tip position ([`IkTarget`]) while keeping the tool pointing down
//!   (optionally at a given yaw), regularised toward a rest posture, with joint position limits
//!   (minus a margin) and velocity limits (times a step time) as hard box constraints.
//!   [`IkSolver::step`] returns one joint increment, [`IkSolver::solve`] iterates to an
//!   [`IkSolution`]. Options live in [`IkSettings`].
//! * [`bench`] — the IK timing used by `cargo xtask bench`.
//!
//! It depends on no other herd crate (not even `herd-core`), and on no linear-algebra crate:
//! the maths are small fixed-size f64 loops. Errors are [`KinematicsError`]s naming the file
//! and the URDF element.
//!
//! Conventions: lengths in metres, angles in radians, every pose in the chain's base frame.
//! A [`Pose`] rotation is row-major with the frame's axes as columns. Jacobian columns are
//! `[v_x, v_y, v_z, w_x, w_y, w_z]`, the tip origin's linear and the tip frame's angular
//! velocity per unit joint speed. "Tool down" means the tip z axis along the base's −z; a yaw
//! fixes the tip x axis at `(cos yaw, sin yaw, 0)`. For `configs/robots/panda.urdf` use base
//! `panda_link0` and tip `panda_tcp` (0.1034 m along the hand z, between the finger pads).
//!
//! Limitations: serial chains only (every link has at most one parent joint; mimic joints are
//! not modelled, only checked to name an existing joint); no collision avoidance (self- or
//! environment) in the IK; the solution is local (differential IK from the start posture), so
//! a target reachable only through another posture branch may be reported as not converged.

// Small dense matrix code reads best with explicit row/column indices.
#![allow(clippy::needless_range_loop)]

mod chain;
mod error;
mod ik;
mod pose;

pub mod bench;

pub use chain::{Chain, JointLimit};
pub use error::KinematicsError;
pub use ik::{IkSettings, IkSolution, IkSolver, IkTarget};
pub use pose::Pose;
