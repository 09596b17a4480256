//! Adam (Kingma & Ba), in the form PyTorch's `torch.optim.Adam` computes it.

/// Adam state for one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Learning rate (the reference uses 1e-3 for actor and critic).
    pub lr: f32,
    /// First-moment decay, default 0.9.
    pub beta1: f32,
    /// Second-moment decay, default 0.999.
    pub beta2: f32,
    /// Denominator floor, default 1e-8.
    pub eps: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: u64,
}

impl Adam {
    /// Adam with the usual defaults for `n` parameters.
    pub fn new(n: usize, lr: f32) -> Self {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// One step: `m ← β1 m + (1−β1) g`, `v ← β2 v + (1−β2) g²`,
    /// `p ← p − lr · (m / (1−β1ᵗ)) / (sqrt(v / (1−β2ᵗ)) + eps)`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(
            params.len(),
            self.m.len(),
            "Adam built for another parameter count"
        );
        assert_eq!(
            grads.len(),
            self.m.len(),
            "gradient length differs from the parameters"
        );
        self.t += 1;
        let bias1 = 1.0 - (self.beta1 as f64).powi(self.t as i32);
        let bias2 = 1.0 - (self.beta2 as f64).powi(self.t as i32);
        let step_size = (self.lr as f64 / bias1) as f32;
        let inv_sqrt_bias2 = (1.0 / bias2.sqrt()) as f32;
        crate::kernels::adam_step(
            params,
            grads,
            &mut self.m,
            &mut self.v,
            self.beta1,
            self.beta2,
            step_size,
            inv_sqrt_bias2,
            self.eps,
        );
    }

    /// Moments and step count, for checkpoints.
    pub fn state(&self) -> (&[f32], &[f32], u64) {
        (&self.m, &self.v, self.t)
    }

    /// Restores moments and step count; lengths must match.
    pub fn set_state(&mut self, m: &[f32], v: &[f32], t: u64) -> Result<(), (usize, usize)> {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return Err((self.m.len(), m.len().max(v.len())));
        }
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = t;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden numbers computed in double precision with this script, which follows the
    /// algorithm of PyTorch's `torch.optim.Adam` documentation (no weight decay, no amsgrad):
    /// ```python
    /// import math
    /// p = [0.5, -1.0, 2.0]; m = [0.0] * 3; v = [0.0] * 3
    /// lr, b1, b2, eps = 0.1, 0.9, 0.999, 1e-8
    /// for t, g in enumerate(([0.1, -0.2, 0.3], [-0.5, 0.4, 0.0], [1.0, 1.0, -1.0]), 1):
    ///     for i in range(3):
    ///         m[i] = b1 * m[i] + (1 - b1) * g[i]; v[i] = b2 * v[i] + (1 - b2) * g[i] ** 2
    ///         p[i] -= lr * (m[i] / (1 - b1 ** t)) / (math.sqrt(v[i] / (1 - b2 ** t)) + eps)
    ///     print(p)
    /// ```
    #[test]
    fn matches_golden_numbers() {
        let mut p = vec![0.5f32, -1.0, 2.0];
        let mut adam = Adam::new(3, 0.1);
        let grads = [[0.1f32, -0.2, 0.3], [-0.5, 0.4, 0.0], [1.0, 1.0, -1.0]];
        let expected = [
            [0.4, -0.9, 1.9],
            [0.4598354, -0.9366104, 1.8329942],
            [0.4239213, -1.0064792, 1.8793167],
        ];
        for (g, want) in grads.iter().zip(expected) {
            adam.step(&mut p, g);
            for (got, want) in p.iter().zip(want) {
                assert!((got - want).abs() < 2e-6, "{p:?} vs {want:?}");
            }
        }
        assert_eq!(adam.steps(), 3);
    }
}
