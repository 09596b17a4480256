//! Differential inverse kinematics as a box-constrained QP.

mod qp;
mod settings;
mod solver;
mod target;

pub use settings::IkSettings;
pub use solver::IkSolver;
pub use target::{IkSolution, IkTarget};
