//! Multilayer perceptron with hand-written forward and backward passes.
//!
//! Layout: a batch is a column-major `rows × features` matrix held in a flat slice, so each
//! feature column is contiguous and narrow outputs (4 actions, 1 value) stay fast. Layer `l`
//! maps `sizes[l]` inputs to `sizes[l + 1]` outputs as `Y = X · W + 1 · bᵀ` with `W` stored
//! column-major as `in × out`.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Activation of the last layer (hidden layers are always ReLU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputActivation {
    /// Identity (critics, Q-networks).
    Linear,
    /// `scale * tanh(z)` (actors, with `scale = max_u`).
    Tanh {
        /// The output bound `max_u`.
        scale: f32,
    },
}

/// A fully connected network: ReLU hidden layers, a chosen output activation.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    output: OutputActivation,
    /// Per layer: `W` (`in × out`, column-major) followed by `b` (`out`).
    params: Vec<f32>,
    offsets: Vec<usize>,
}

/// Preallocated activations and gradient scratch of one network for up to `capacity` rows.
#[derive(Debug, Clone)]
pub struct MlpCache {
    capacity: usize,
    rows: usize,
    /// Post-activation output of every layer.
    outs: Vec<Vec<f32>>,
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
}

/// What a backward pass should produce besides propagating through the layers.
pub struct InputGrad<'a> {
    /// First input column whose gradient is wanted.
    pub first_col: usize,
    /// `rows × n` column-major gradient of the loss w.r.t. input columns
    /// `first_col .. first_col + n`.
    pub out: &'a mut [f32],
}

/// Which rows of a cached forward pass a [`Mlp::backward_rows`] call uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowSplit {
    /// Distance between the starts of two input columns (the input's row count when it is a
    /// plain column-major matrix).
    pub col_stride: usize,
    /// Rows to propagate: the first `rows` rows of the forward pass.
    pub rows: usize,
    /// Parameter gradients are taken over rows `0 .. param_rows`.
    pub param_rows: usize,
    /// The input gradient is taken over rows `input_grad_first_row .. rows`.
    pub input_grad_first_row: usize,
}

/// A column-major `rows × cols` view whose columns start `col_stride` elements apart.
fn input_view(input: &[f32], rows: usize, cols: usize, col_stride: usize) -> MatRef<'_, f32> {
    assert!(
        col_stride >= rows && input.len() >= (cols - 1) * col_stride + rows,
        "input must be rows × input_dim with column stride {col_stride}"
    );
    MatRef::from_column_major_slice_with_stride(
        &input[..(cols - 1) * col_stride + rows],
        rows,
        cols,
        col_stride,
    )
}

impl MlpCache {
    /// Rows the cache can hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

impl Mlp {
    /// A network with layer widths `sizes` (`[inputs, hidden…, outputs]`), Xavier-uniform
    /// weights (`U(±sqrt(6 / (fan_in + fan_out)))`, the initialiser of the reference) and zero
    /// biases.
    pub fn new(sizes: &[usize], output: OutputActivation, rng: &mut ChaCha8Rng) -> Self {
        assert!(
            sizes.len() >= 2,
            "an MLP needs at least an input and an output size"
        );
        assert!(sizes.iter().all(|s| *s > 0), "layer sizes must be positive");
        let mut offsets = Vec::with_capacity(sizes.len() - 1);
        let mut total = 0;
        for w in sizes.windows(2) {
            offsets.push(total);
            total += w[0] * w[1] + w[1];
        }
        let mut params = vec![0.0f32; total];
        for (l, w) in sizes.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let limit = (6.0 / (fan_in + fan_out) as f64).sqrt() as f32;
            for p in &mut params[offsets[l]..offsets[l] + fan_in * fan_out] {
                *p = rng.random_range(-limit..limit);
            }
        }
        Mlp {
            sizes: sizes.to_vec(),
            output,
            params,
            offsets,
        }
    }

    /// Layer widths, input first, output last.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }
    /// Length of an input row.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }
    /// Length of an output row.
    pub fn output_dim(&self) -> usize {
        *self.sizes.last().unwrap()
    }
    /// Number of dense layers (weight matrices).
    pub fn n_layers(&self) -> usize {
        self.sizes.len() - 1
    }
    /// The activation of the last layer.
    pub fn output_activation(&self) -> OutputActivation {
        self.output
    }
    /// All weights and biases, flat, layer by layer.
    pub fn params(&self) -> &[f32] {
        &self.params
    }
    /// All weights and biases, mutably (the optimiser's view).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }
    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// `(weights, bias)` ranges of layer `l` in [`Mlp::params`].
    pub fn layer_ranges(&self, l: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
        let w0 = self.offsets[l];
        (
            w0..w0 + fan_in * fan_out,
            w0 + fan_in * fan_out..w0 + fan_in * fan_out + fan_out,
        )
    }

    /// Multiply-accumulate count of one forward pass per row.
    pub fn macs_per_row(&self) -> usize {
        self.sizes.windows(2).map(|w| w[0] * w[1]).sum()
    }

    /// A cache able to hold `capacity` rows.
    pub fn cache(&self, capacity: usize) -> MlpCache {
        let widest = *self.sizes.iter().max().unwrap();
        MlpCache {
            capacity,
            rows: 0,
            outs: self.sizes[1..]
                .iter()
                .map(|s| vec![0.0; s * capacity])
                .collect(),
            grad_a: vec![0.0; widest * capacity],
            grad_b: vec![0.0; widest * capacity],
        }
    }

    /// Forward pass over `rows` rows of `input` (column-major `rows × input_dim`). Returns the
    /// output (column-major `rows × output_dim`), which stays in `cache` for the backward pass.
    pub fn forward<'c>(
        &self,
        input: &[f32],
        rows: usize,
        cache: &'c mut MlpCache,
        par: Par,
    ) -> &'c [f32] {
        assert_eq!(
            input.len(),
            rows * self.sizes[0],
            "input must be rows × input_dim"
        );
        self.forward_strided(input, rows, rows, cache, par)
    }

    /// [`Mlp::forward`] on `rows` rows of a column-major matrix whose columns start
    /// `col_stride` elements apart (column `j` is `input[j · col_stride ..][..rows]`), so that
    /// a block of rows of a taller matrix is read in place.
    pub fn forward_strided<'c>(
        &self,
        input: &[f32],
        rows: usize,
        col_stride: usize,
        cache: &'c mut MlpCache,
        par: Par,
    ) -> &'c [f32] {
        assert!(
            rows <= cache.capacity,
            "batch of {rows} rows exceeds cache capacity {}",
            cache.capacity
        );
        let input = input_view(input, rows, self.sizes[0], col_stride);
        cache.rows = rows;
        let n = self.n_layers();
        for l in 0..n {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let (done, rest) = cache.outs.split_at_mut(l);
            let x = if l == 0 {
                input
            } else {
                MatRef::from_column_major_slice(&done[l - 1][..rows * fan_in], rows, fan_in)
            };
            let y = &mut rest[0][..rows * fan_out];
            let (w, b) = self.layer_ranges(l);
            matmul(
                MatMut::from_column_major_slice_mut(y, rows, fan_out),
                Accum::Replace,
                x,
                MatRef::from_column_major_slice(&self.params[w], fan_in, fan_out),
                1.0f32,
                par,
            );
            let bias = &self.params[b];
            let last = l + 1 == n;
            for (j, col) in y.chunks_exact_mut(rows).enumerate() {
                let bj = bias[j];
                match (last, self.output) {
                    (false, _) => crate::kernels::bias_relu(col, bj),
                    (true, OutputActivation::Linear) => col.iter_mut().for_each(|v| *v += bj),
                    (true, OutputActivation::Tanh { scale }) => {
                        col.iter_mut().for_each(|v| *v = scale * (*v + bj).tanh())
                    }
                }
            }
        }
        &cache.outs[n - 1][..rows * self.output_dim()]
    }

    /// Output of the last forward pass held in `cache`.
    pub fn output<'c>(&self, cache: &'c MlpCache) -> &'c [f32] {
        &cache.outs[self.n_layers() - 1][..cache.rows * self.output_dim()]
    }

    /// Backward pass for the forward pass held in `cache` (which must have been run on the
    /// same `input`). `d_output` is the gradient of the loss w.r.t. the network output.
    ///
    /// If `param_grads` is given it is overwritten with the gradient w.r.t. every parameter
    /// (same layout as [`Mlp::params`]). If `input_grad` is given, the gradient w.r.t. the
    /// requested input columns is written there.
    pub fn backward(
        &self,
        input: &[f32],
        cache: &mut MlpCache,
        d_output: &[f32],
        param_grads: Option<&mut [f32]>,
        input_grad: Option<InputGrad<'_>>,
        par: Par,
    ) {
        let rows = cache.rows;
        assert_eq!(
            input.len(),
            rows * self.sizes[0],
            "input must be rows × input_dim"
        );
        self.backward_rows(
            input,
            cache,
            d_output,
            RowSplit {
                col_stride: rows,
                rows,
                param_rows: rows,
                input_grad_first_row: 0,
            },
            param_grads,
            input_grad,
            par,
        );
    }

    /// The general backward pass: propagates the first `split.rows` rows of the forward pass
    /// held in `cache` (`d_output` is `split.rows × output_dim`), accumulates the parameter
    /// gradients over rows `0 .. split.param_rows` only, and writes the input gradient of rows
    /// `split.input_grad_first_row .. split.rows` (`input_grad.out` is that many rows × n).
    ///
    /// This is how one forward pass over two stacked batches (the critic on `[s, a]` and on
    /// `[s, π(s)]`) serves two losses: the critic's parameter gradient from the first block,
    /// the actor's action gradient from the second.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_rows(
        &self,
        input: &[f32],
        cache: &mut MlpCache,
        d_output: &[f32],
        split: RowSplit,
        mut param_grads: Option<&mut [f32]>,
        input_grad: Option<InputGrad<'_>>,
        par: Par,
    ) {
        let RowSplit {
            col_stride,
            rows,
            param_rows,
            input_grad_first_row,
        } = split;
        let cached = cache.rows;
        assert!(
            rows <= cached,
            "backward over {rows} rows of a {cached}-row forward pass"
        );
        assert!(
            param_rows <= rows && input_grad_first_row <= rows,
            "row split out of range"
        );
        let n = self.n_layers();
        assert_eq!(
            d_output.len(),
            rows * self.output_dim(),
            "d_output must be rows × output_dim"
        );
        let input = input_view(input, rows, self.sizes[0], col_stride);
        if let Some(g) = param_grads.as_deref() {
            assert_eq!(
                g.len(),
                self.params.len(),
                "param_grads must match the parameter count"
            );
        }
        let MlpCache {
            outs,
            grad_a,
            grad_b,
            ..
        } = cache;
        // Rows `0..rows` of the cached output of layer `l` (column stride `cached`).
        fn layer_out(outs: &[f32], rows: usize, width: usize, cached: usize) -> MatRef<'_, f32> {
            MatRef::from_column_major_slice_with_stride(
                &outs[..cached * width],
                rows,
                width,
                cached,
            )
        }
        // `dz` holds the gradient w.r.t. the pre-activation of the current layer.
        let out_dim = self.output_dim();
        {
            let y = &outs[n - 1];
            let dz = &mut grad_a[..rows * out_dim];
            match self.output {
                OutputActivation::Linear => dz.copy_from_slice(d_output),
                OutputActivation::Tanh { scale } => {
                    for j in 0..out_dim {
                        let (dz, g) = (&mut dz[j * rows..][..rows], &d_output[j * rows..][..rows]);
                        let y = &y[j * cached..][..rows];
                        for ((d, g), y) in dz.iter_mut().zip(g).zip(y) {
                            // y = s·tanh(z)  ⇒  dy/dz = s·(1 − (y/s)²)
                            let t = y / scale;
                            *d = g * scale * (1.0 - t * t);
                        }
                    }
                }
            }
        }
        let mut input_grad = input_grad;
        let (mut dz_buf, mut dx_buf) = (grad_a, grad_b);
        for l in (0..n).rev() {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let x = if l == 0 {
                input
            } else {
                layer_out(&outs[l - 1], rows, fan_in, cached)
            };
            let dz = &dz_buf[..rows * fan_out];
            let (w, b) = self.layer_ranges(l);
            let dz_mat = MatRef::from_column_major_slice(dz, rows, fan_out);
            if let Some(g) = param_grads.as_deref_mut() {
                // dW = Xᵀ · dZ, db = column sums of dZ (over the parameter rows).
                matmul(
                    MatMut::from_column_major_slice_mut(&mut g[w.clone()], fan_in, fan_out),
                    Accum::Replace,
                    x.subrows(0, param_rows).transpose(),
                    dz_mat.subrows(0, param_rows),
                    1.0f32,
                    par,
                );
                crate::kernels::column_sums(dz, rows, param_rows, &mut g[b]);
            }
            let w_mat = MatRef::from_column_major_slice(&self.params[w], fan_in, fan_out);
            if l > 0 {
                // dX = dZ · Wᵀ, then through the ReLU of the layer below: mask where its output was 0.
                let dx = &mut dx_buf[..rows * fan_in];
                matmul(
                    MatMut::from_column_major_slice_mut(dx, rows, fan_in),
                    Accum::Replace,
                    dz_mat,
                    w_mat.transpose(),
                    1.0f32,
                    par,
                );
                let below = &outs[l - 1];
                for (j, d) in dx.chunks_exact_mut(rows).enumerate() {
                    crate::kernels::relu_mask(d, &below[j * cached..][..rows]);
                }
                std::mem::swap(&mut dz_buf, &mut dx_buf);
            } else if let Some(ig) = input_grad.take() {
                let ig_rows = rows - input_grad_first_row;
                let cols = ig.out.len().checked_div(ig_rows).unwrap_or(0);
                assert_eq!(
                    ig.out.len(),
                    ig_rows * cols,
                    "input_grad.out must be rows × n"
                );
                assert!(
                    ig.first_col + cols <= fan_in,
                    "input_grad columns out of range"
                );
                matmul(
                    MatMut::from_column_major_slice_mut(ig.out, ig_rows, cols),
                    Accum::Replace,
                    dz_mat.subrows(input_grad_first_row, ig_rows),
                    w_mat.subrows(ig.first_col, cols).transpose(),
                    1.0f32,
                    par,
                );
            }
        }
    }

    /// `self = polyak · self + (1 − polyak) · source` (target-network update).
    pub fn polyak_from(&mut self, source: &Mlp, polyak: f32) {
        assert_eq!(
            self.sizes, source.sizes,
            "polyak update between different shapes"
        );
        for (t, s) in self.params.iter_mut().zip(&source.params) {
            *t = polyak * *t + (1.0 - polyak) * s;
        }
    }

    /// Replaces every parameter (checkpoint loading); the length must match.
    pub fn set_params(&mut self, params: &[f32]) -> Result<(), (usize, usize)> {
        if params.len() != self.params.len() {
            return Err((self.params.len(), params.len()));
        }
        self.params.copy_from_slice(params);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Loss `sum(c ⊙ f(x))` for fixed random `c`, so that `dL/dy = c`.
    fn loss(net: &Mlp, x: &[f32], rows: usize, c: &[f32]) -> f64 {
        let mut cache = net.cache(rows);
        let y = net.forward(x, rows, &mut cache, Par::Seq);
        y.iter()
            .zip(c)
            .map(|(y, c)| (*y as f64) * (*c as f64))
            .sum()
    }

    fn check_gradients(output: OutputActivation) {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let sizes = [5, 7, 6, 3];
        let rows = 4;
        let net = Mlp::new(&sizes, output, &mut rng);
        let mut net = net;
        // Non-zero biases so that the bias gradient matters.
        for l in 0..net.n_layers() {
            let (_, b) = net.layer_ranges(l);
            for p in &mut net.params_mut()[b] {
                *p = rng.random_range(-0.3..0.3);
            }
        }
        let x: Vec<f32> = (0..rows * sizes[0])
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let c: Vec<f32> = (0..rows * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
        // A cache larger than the batch, as in the learners.
        let mut cache = net.cache(rows + 5);
        net.forward(&x, rows, &mut cache, Par::Seq);
        let mut grads = vec![0.0; net.n_params()];
        let mut dx = vec![0.0; rows * 2];
        net.backward(
            &x,
            &mut cache,
            &c,
            Some(&mut grads),
            Some(InputGrad {
                first_col: 3,
                out: &mut dx,
            }),
            Par::Seq,
        );
        let eps = 1e-3f32;
        let mut worst = 0.0f64;
        for (i, &grad) in grads.iter().enumerate() {
            let mut plus = net.clone();
            plus.params_mut()[i] += eps;
            let mut minus = net.clone();
            minus.params_mut()[i] -= eps;
            let fd = (loss(&plus, &x, rows, &c) - loss(&minus, &x, rows, &c)) / (2.0 * eps as f64);
            let err = (fd - grad as f64).abs() / (1e-2 + fd.abs().max(grad.abs() as f64));
            worst = worst.max(err);
        }
        for col in 0..2 {
            for r in 0..rows {
                let idx = (3 + col) * rows + r;
                let mut xp = x.clone();
                xp[idx] += eps;
                let mut xm = x.clone();
                xm[idx] -= eps;
                let fd =
                    (loss(&net, &xp, rows, &c) - loss(&net, &xm, rows, &c)) / (2.0 * eps as f64);
                let g = dx[col * rows + r] as f64;
                worst = worst.max((fd - g).abs() / (1e-2 + fd.abs().max(g.abs())));
            }
        }
        assert!(worst < 2e-2, "finite-difference mismatch {worst}");
    }

    #[test]
    fn gradients_match_finite_differences_linear_output() {
        check_gradients(OutputActivation::Linear);
    }

    #[test]
    fn gradients_match_finite_differences_tanh_output() {
        check_gradients(OutputActivation::Tanh { scale: 1.7 });
    }

    #[test]
    fn xavier_bounds_and_zero_bias() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let net = Mlp::new(&[28, 256, 4], OutputActivation::Linear, &mut rng);
        let (w, b) = net.layer_ranges(0);
        let limit = (6.0f32 / (28.0 + 256.0)).sqrt();
        let ws = &net.params()[w];
        assert!(ws.iter().all(|v| v.abs() <= limit));
        // Uniform on ±limit has std limit/√3.
        let var = ws.iter().map(|v| v * v).sum::<f32>() / ws.len() as f32;
        assert!((var.sqrt() - limit / 3f32.sqrt()).abs() < 0.05 * limit);
        assert!(net.params()[b].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn tanh_output_is_bounded_by_scale() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let net = Mlp::new(&[3, 8, 2], OutputActivation::Tanh { scale: 2.0 }, &mut rng);
        let x: Vec<f32> = (0..30).map(|i| (i as f32 - 15.0) * 10.0).collect();
        let mut cache = net.cache(10);
        let y = net.forward(&x, 10, &mut cache, Par::Seq);
        assert!(y.iter().all(|v| v.abs() <= 2.0));
    }
}
