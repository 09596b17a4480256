//! A reusable clarabel solver for the box-constrained QP
//! `min ½ xᵀ H x - gᵀ x  s.t.  lower ≤ x ≤ upper`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
};

use crate::error::KinematicsError;

/// Problem data and the clarabel solver kept across steps (presolve is off so the data can be
/// overwritten in place: the sparsity pattern — dense upper-triangular `H`, `A = [I; -I]` —
/// never changes).
pub(crate) struct BoxQp {
    n: usize,
    solver: DefaultSolver<f64>,
    /// Dense symmetric Hessian, row-major n×n.
    pub(crate) hessian: Vec<f64>,
    /// The `g` of `-gᵀ x`.
    pub(crate) gradient: Vec<f64>,
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
    /// Work buffers in clarabel's layout.
    p_values: Vec<f64>,
    linear: Vec<f64>,
    bounds: Vec<f64>,
    pub(crate) solution: Vec<f64>,
}

impl BoxQp {
    pub(crate) fn new(n: usize) -> Result<BoxQp, KinematicsError> {
        let mut hessian = vec![0.0; n * n];
        for i in 0..n {
            hessian[i * n + i] = 1.0;
        }
        let mut qp = BoxQp {
            n,
            solver: build_solver(
                n,
                &upper_triangle(n, &hessian),
                &vec![0.0; n],
                &vec![1.0; 2 * n],
            )?,
            hessian,
            gradient: vec![0.0; n],
            lower: vec![-1.0; n],
            upper: vec![1.0; n],
            p_values: Vec::with_capacity(n * (n + 1) / 2),
            linear: vec![0.0; n],
            bounds: vec![0.0; 2 * n],
            solution: vec![0.0; n],
        };
        qp.fill_buffers();
        Ok(qp)
    }

    /// Copies `hessian`, `gradient`, `lower`, `upper` into clarabel's layout.
    fn fill_buffers(&mut self) {
        let n = self.n;
        self.p_values.clear();
        for column in 0..n {
            for row in 0..=column {
                self.p_values.push(self.hessian[row * n + column]);
            }
        }
        for i in 0..n {
            self.linear[i] = -self.gradient[i];
            self.bounds[i] = self.upper[i];
            self.bounds[n + i] = -self.lower[i];
        }
    }

    /// Solves the current problem; the minimiser is left in `solution`, clamped into the box.
    pub(crate) fn solve(&mut self) -> Result<(), KinematicsError> {
        self.fill_buffers();
        let updated = self
            .solver
            .update_P(&self.p_values)
            .and_then(|()| self.solver.update_q(&self.linear))
            .and_then(|()| self.solver.update_b(&self.bounds));
        let mut status = if updated.is_ok() {
            self.solver.solve();
            self.solver.solution.status
        } else {
            SolverStatus::Unsolved
        };
        if !usable(status) {
            // Rebuild from scratch (fresh equilibration for this data) and try once more.
            self.solver = build_solver(
                self.n,
                &csc_from_upper(self.n, self.p_values.clone()),
                &self.linear,
                &self.bounds,
            )?;
            self.solver.solve();
            status = self.solver.solution.status;
        }
        let x = &self.solver.solution.x;
        if !usable(status) || x.iter().any(|v| !v.is_finite()) {
            return Err(KinematicsError::QpSolver {
                status: format!("{status:?}"),
            });
        }
        for i in 0..self.n {
            self.solution[i] = x[i].clamp(self.lower[i], self.upper[i]);
        }
        Ok(())
    }
}

fn usable(status: SolverStatus) -> bool {
    matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

fn upper_triangle(n: usize, dense: &[f64]) -> CscMatrix<f64> {
    let mut values = Vec::with_capacity(n * (n + 1) / 2);
    for column in 0..n {
        for row in 0..=column {
            values.push(dense[row * n + column]);
        }
    }
    csc_from_upper(n, values)
}

/// The dense upper triangle of an n×n matrix in CSC form, from its column-major values.
fn csc_from_upper(n: usize, values: Vec<f64>) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::with_capacity(values.len());
    colptr.push(0);
    for column in 0..n {
        rowval.extend(0..=column);
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, values)
}

fn build_solver(
    n: usize,
    hessian: &CscMatrix<f64>,
    linear: &[f64],
    bounds: &[f64],
) -> Result<DefaultSolver<f64>, KinematicsError> {
    // A = [I; -I]: column j has +1 in row j and -1 in row n + j.
    let colptr: Vec<usize> = (0..=n).map(|j| 2 * j).collect();
    let rowval: Vec<usize> = (0..n).flat_map(|j| [j, n + j]).collect();
    let nzval: Vec<f64> = (0..n).flat_map(|_| [1.0, -1.0]).collect();
    let constraints = CscMatrix::new(2 * n, n, colptr, rowval, nzval);
    let cones: [SupportedConeT<f64>; 1] = [NonnegativeConeT(2 * n)];
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        max_iter: 50,
        ..DefaultSettings::default()
    };
    DefaultSolver::new(hessian, linear, &constraints, bounds, &cones, settings).map_err(|error| {
        KinematicsError::QpSolver {
            status: format!("setup failed: {error}"),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_qp_matches_clamped_unconstrained_minimum_for_diagonal_hessian() {
        let mut qp = BoxQp::new(3).unwrap();
        // H = diag(2, 1, 4), g = (2, -3, 1): unconstrained minimiser (1, -3, 0.25).
        qp.hessian = vec![2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 4.0];
        qp.gradient = vec![2.0, -3.0, 1.0];
        qp.lower = vec![-0.5, -1.0, -1.0];
        qp.upper = vec![0.5, 1.0, 1.0];
        qp.solve().unwrap();
        let expected = [0.5, -1.0, 0.25];
        for k in 0..3 {
            assert!(
                (qp.solution[k] - expected[k]).abs() < 1e-6,
                "{:?}",
                qp.solution
            );
        }
        // Reuse with new data.
        qp.gradient = vec![-0.2, 0.3, 0.0];
        qp.solve().unwrap();
        let expected = [-0.1, 0.3, 0.0];
        for k in 0..3 {
            assert!(
                (qp.solution[k] - expected[k]).abs() < 1e-6,
                "{:?}",
                qp.solution
            );
        }
    }
}
