//! IK timing for `cargo xtask bench`.

use std::time::Instant;

use crate::error::KinematicsError;
use crate::ik::{IkSolver, IkTarget};

/// Timing of [`IkSolver::solve`] over a set of targets, each solved from the same start
/// posture on the calling thread.
#[derive(Debug, Clone, PartialEq)]
pub struct IkBenchReport {
    /// Number of targets solved.
    pub targets: usize,
    /// Median wall time of one `solve` (µs).
    pub median_solve_us: f64,
    /// 90th percentile of the solve time (µs).
    pub p90_solve_us: f64,
    /// Median wall time of one QP step (µs): solve time divided by its iterations.
    pub median_step_us: f64,
    /// Median number of QP steps per solve.
    pub median_iterations: f64,
    /// Targets whose solve converged.
    pub converged: usize,
    /// Largest final position error over all targets (m).
    pub max_position_error: f64,
}

/// Tool-down targets on a regular `per_axis`³ grid spanning the box `[min, max]` (base frame, m).
pub fn grid_targets(min: [f64; 3], max: [f64; 3], per_axis: usize) -> Vec<IkTarget> {
    let per_axis = per_axis.max(1);
    let coordinate = |axis: usize, index: usize| {
        if per_axis == 1 {
            0.5 * (min[axis] + max[axis])
        } else {
            min[axis] + (max[axis] - min[axis]) * index as f64 / (per_axis - 1) as f64
        }
    };
    let mut targets = Vec::with_capacity(per_axis.pow(3));
    for i in 0..per_axis {
        for j in 0..per_axis {
            for k in 0..per_axis {
                targets.push(IkTarget::tool_down([
                    coordinate(0, i),
                    coordinate(1, j),
                    coordinate(2, k),
                ]));
            }
        }
    }
    targets
}

/// Median (and more) IK solve time in µs for `targets`, each solved from `q0`, single thread.
pub fn ik_solve_time(
    solver: &mut IkSolver,
    q0: &[f64],
    targets: &[IkTarget],
) -> Result<IkBenchReport, KinematicsError> {
    let mut solve_us = Vec::with_capacity(targets.len());
    let mut step_us = Vec::with_capacity(targets.len());
    let mut iterations = Vec::with_capacity(targets.len());
    let mut converged = 0;
    let mut max_position_error = 0.0_f64;
    for target in targets {
        let start = Instant::now();
        let solution = solver.solve(q0, target)?;
        let elapsed = start.elapsed().as_secs_f64() * 1e6;
        solve_us.push(elapsed);
        step_us.push(elapsed / solution.iterations.max(1) as f64);
        iterations.push(solution.iterations as f64);
        converged += usize::from(solution.converged);
        max_position_error = max_position_error.max(solution.position_error);
    }
    Ok(IkBenchReport {
        targets: targets.len(),
        median_solve_us: quantile(&mut solve_us, 0.5),
        p90_solve_us: quantile(&mut solve_us, 0.9),
        median_step_us: quantile(&mut step_us, 0.5),
        median_iterations: quantile(&mut iterations, 0.5),
        converged,
        max_position_error,
    })
}

fn quantile(values: &mut [f64], fraction: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let index = ((values.len() - 1) as f64 * fraction).round() as usize;
    values[index]
}
