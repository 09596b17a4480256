//! What the IK solver is asked for (`IkTarget`) and what it returns (`IkSolution`).

/// What the tip should reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkTarget {
    /// Tip origin in the base frame (m).
    pub position: [f64; 3],
    /// Keep the tip z axis pointing to the base frame's -z (a gripper pointing down). When
    /// `false`, orientation is free and `yaw` is ignored.
    pub tool_down: bool,
    /// With `tool_down`, also fix the rotation about the vertical: the tip x axis is
    /// `(cos yaw, sin yaw, 0)` in the base frame (rad). `None` leaves it free.
    pub yaw: Option<f64>,
}

impl IkTarget {
    /// A position target with the tool pointing down, yaw free.
    pub fn tool_down(position: [f64; 3]) -> IkTarget {
        IkTarget {
            position,
            tool_down: true,
            yaw: None,
        }
    }
}

/// The result of [`crate::IkSolver::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values, within the joint limits (minus the margin). Always finite.
    pub q: Vec<f64>,
    /// Distance between the tip and the target position (m).
    pub position_error: f64,
    /// Angle between the tip orientation and the target orientation (rad): the tilt of the tip
    /// z axis from -z, or the full rotation angle when a yaw is given; 0 when orientation is free.
    pub orientation_error: f64,
    /// QP steps taken.
    pub iterations: usize,
    /// Whether both tolerances were met.
    pub converged: bool,
}
