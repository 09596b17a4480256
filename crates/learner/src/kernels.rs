//! Element-wise kernels of the update (Adam, bias sums, activation masks, the gradients'
//! finiteness check), written so that
//! the compiler vectorises them, and compiled three times on x86-64: for the baseline target,
//! with AVX2 and with AVX-512F, picked at run time. Every version does the same IEEE
//! operations in the same order (Rust never contracts `a * b + c` into a fused multiply-add),
//! so results are bit-identical whichever runs.

/// Dispatches `$body` to an AVX-512F or AVX2 copy of itself when the CPU has it.
macro_rules! multiversion {
    ($(#[$meta:meta])* pub fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        pub fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn generic($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                    generic($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    generic($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU supports AVX-512F (checked just above).
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            generic($($arg),*)
        }
    };
}

multiversion! {
    /// One Adam step over all parameters (see [`crate::Adam::step`] for the formula).
    #[allow(clippy::too_many_arguments)]
    pub fn adam_step(
        params: &mut [f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        beta1: f32,
        beta2: f32,
        step_size: f32,
        inv_sqrt_bias2: f32,
        eps: f32,
    ) {
        let n = params.len();
        let (grads, m, v) = (&grads[..n], &mut m[..n], &mut v[..n]);
        for i in 0..n {
            let g = grads[i];
            let mi = beta1 * m[i] + (1.0 - beta1) * g;
            let vi = beta2 * v[i] + (1.0 - beta2) * g * g;
            m[i] = mi;
            v[i] = vi;
            params[i] -= step_size * mi / (vi.sqrt() * inv_sqrt_bias2 + eps);
        }
    }
}

multiversion! {
    /// `out[j] = Σ_{r < rows} dz[j · stride + r]` for every column `j` (bias gradients),
    /// summed in 16 interleaved lanes so that the loop vectorises; the order is fixed, so it
    /// is deterministic.
    pub fn column_sums(dz: &[f32], stride: usize, rows: usize, out: &mut [f32]) {
        for (j, o) in out.iter_mut().enumerate() {
            let col = &dz[j * stride..j * stride + rows];
            let mut lanes = [0.0f32; 16];
            let mut chunks = col.chunks_exact(16);
            for c in &mut chunks {
                for k in 0..16 {
                    lanes[k] += c[k];
                }
            }
            for (k, x) in chunks.remainder().iter().enumerate() {
                lanes[k] += x;
            }
            // Pairwise reduction of the lanes.
            let mut width = 8;
            while width > 0 {
                for k in 0..width {
                    lanes[k] += lanes[k + width];
                }
                width /= 2;
            }
            *o = lanes[0];
        }
    }
}

multiversion! {
    /// `acc += other`, element by element (summing the shards' gradients).
    pub fn add_assign(acc: &mut [f32], other: &[f32]) {
        let n = acc.len();
        let other = &other[..n];
        for i in 0..n {
            acc[i] += other[i];
        }
    }
}

multiversion! {
    /// `d = 0` where the ReLU output `y` was not positive.
    pub fn relu_mask(d: &mut [f32], y: &[f32]) {
        let n = d.len();
        let y = &y[..n];
        for i in 0..n {
            d[i] = if y[i] > 0.0 { d[i] } else { 0.0 };
        }
    }
}

multiversion! {
    /// `y = max(y + b, 0)` over one column.
    pub fn bias_relu(col: &mut [f32], b: f32) {
        for v in col.iter_mut() {
            *v = (*v + b).max(0.0);
        }
    }
}

multiversion! {
    /// Whether every value is finite (the update's gradient check). `v · 0` is `±0` for a
    /// finite `v` and NaN for an infinite or NaN one, and a NaN stays in a sum of zeros, so
    /// 16 lanes of such sums find any non-finite value without a branch per element.
    pub fn all_finite(values: &[f32]) -> bool {
        let mut lanes = [0.0f32; 16];
        let chunks = values.chunks_exact(16);
        let tail = chunks.remainder();
        for chunk in chunks {
            for (l, v) in lanes.iter_mut().zip(chunk) {
                *l += v * 0.0;
            }
        }
        lanes.iter().all(|l| *l == 0.0) && tail.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_finds_every_non_finite_value_wherever_it_is() {
        for len in [0, 1, 15, 16, 17, 100] {
            let finite: Vec<f32> = (0..len).map(|i| (i as f32 - 50.0) * 1e36).collect();
            assert!(all_finite(&finite), "len {len}");
            for at in 0..len {
                for bad in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
                    let mut v = finite.clone();
                    v[at] = bad;
                    assert!(!all_finite(&v), "len {len}, {bad} at {at}");
                }
            }
        }
        assert!(all_finite(&[f32::MAX; 33]) && all_finite(&[-f32::MAX; 33]));
    }

    #[test]
    fn column_sums_match_a_plain_sum() {
        let rows = 37;
        let dz: Vec<f32> = (0..rows * 3).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut out = [0.0f32; 3];
        column_sums(&dz, rows, rows, &mut out);
        for j in 0..3 {
            let plain: f64 = dz[j * rows..(j + 1) * rows].iter().map(|x| *x as f64).sum();
            assert!((out[j] as f64 - plain).abs() < 1e-5);
        }
    }
}
