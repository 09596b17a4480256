//! IK timing for `cargo xtask bench`.

use std::time::Instant;

use crate::error::KinematicsError;
use crate::ik::{IkSolution, IkSolver, IkTarget};

/// Timing of [`IkSolver::solve`] over a set of targets, on the calling thread.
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

/// `count` tool-down targets along a closed Lissajous curve inside the box `[min, max]`,
/// consecutive targets about `spacing` metres apart or less, like the targets a Cartesian
/// controller sends (the task contract moves the gripper at most 0.05 m per step per axis).
pub fn tracking_targets(min: [f64; 3], max: [f64; 3], count: usize, spacing: f64) -> Vec<IkTarget> {
    let centre: [f64; 3] = std::array::from_fn(|a| 0.5 * (min[a] + max[a]));
    let half: [f64; 3] = std::array::from_fn(|a| 0.5 * (max[a] - min[a]));
    let frequency = [1.0, 2.0, 3.0];
    // Largest speed along the curve per unit parameter, to set the parameter step.
    let speed: f64 = (0..3)
        .map(|a| (half[a] * frequency[a]).powi(2))
        .sum::<f64>()
        .sqrt();
    let step = spacing / speed.max(1e-12);
    (0..count)
        .map(|k| {
            let t = k as f64 * step;
            IkTarget::tool_down(std::array::from_fn(|a| {
                centre[a] + half[a] * (frequency[a] * t + 0.5 * a as f64).sin()
            }))
        })
        .collect()
}

/// IK solve time when each target is solved from the previous solution (warm start), as a
/// controller does; the first from `q0`.
pub fn ik_tracking_time(
    solver: &mut IkSolver,
    q0: &[f64],
    targets: &[IkTarget],
) -> Result<IkBenchReport, KinematicsError> {
    let mut q = q0.to_vec();
    measure(solver, targets, |solver, target| {
        let solution = solver.solve(&q, target)?;
        q.clone_from(&solution.q);
        Ok(solution)
    })
}

/// Median (and more) IK solve time in µs for `targets`, each solved from `q0`, single thread.
pub fn ik_solve_time(
    solver: &mut IkSolver,
    q0: &[f64],
    targets: &[IkTarget],
) -> Result<IkBenchReport, KinematicsError> {
    measure(solver, targets, |solver, target| solver.solve(q0, target))
}

fn measure(
    solver: &mut IkSolver,
    targets: &[IkTarget],
    mut solve: impl FnMut(&mut IkSolver, &IkTarget) -> Result<IkSolution, KinematicsError>,
) -> Result<IkBenchReport, KinematicsError> {
    let mut solve_us = Vec::with_capacity(targets.len());
    let mut step_us = Vec::with_capacity(targets.len());
    let mut iterations = Vec::with_capacity(targets.len());
    let mut converged = 0;
    let mut max_position_error = 0.0_f64;
    for target in targets {
        let start = Instant::now();
        let solution = solve(solver, target)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_generators_stay_in_the_box_and_keep_their_spacing() {
        let (min, max) = ([0.3, -0.2, 0.0], [0.6, 0.2, 0.4]);
        let grid = grid_targets(min, max, 3);
        assert_eq!(grid.len(), 27);
        assert_eq!(grid[0].position, min);
        assert_eq!(grid[26].position, max);
        let path = tracking_targets(min, max, 200, 0.03);
        for pair in path.windows(2) {
            let gap: f64 = (0..3)
                .map(|a| (pair[1].position[a] - pair[0].position[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(gap <= 0.03 + 1e-9, "{gap}");
        }
        for target in &path {
            for a in 0..3 {
                assert!(
                    target.position[a] >= min[a] - 1e-12 && target.position[a] <= max[a] + 1e-12
                );
            }
        }
    }

    #[test]
    fn quantile_of_sorted_values() {
        let mut values = [5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(quantile(&mut values, 0.5), 3.0);
        assert_eq!(quantile(&mut values, 0.9), 5.0);
    }
}
