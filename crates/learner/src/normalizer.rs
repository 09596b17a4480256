//! Running input normaliser with the semantics of the HER reference (`her/normalizer.py`).

/// Sums from which normaliser statistics are computed; several workers' sums can be merged.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalizerStats {
    /// Per component, the sum of the values seen.
    pub sum: Vec<f64>,
    /// Per component, the sum of their squares.
    pub sumsq: Vec<f64>,
    /// Number of vectors seen.
    pub count: f64,
}

/// Running mean / std normaliser.
///
/// `normalize(x) = clip((clip(x, ±clip_raw) − mean) / std, ±norm_clip)` with
/// `mean = sum / count` and `std = sqrt(max(norm_eps², sumsq / count − mean²))`. Statistics
/// only change when [`Normalizer::recompute_stats`] is called, as in the reference. When
/// `enabled` is false, inputs are only clipped to `±clip_raw` (the "no normalisation" ablation
/// of the student report).
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizer {
    size: usize,
    /// Std floor (reference: 0.01).
    pub norm_eps: f32,
    /// Clip after normalising (reference: 5).
    pub norm_clip: f32,
    /// Clip of raw inputs before normalising (reference `clip_obs`: 200).
    pub clip_raw: f32,
    /// Whether `normalize` transforms; a disabled normaliser passes values through (clipped to `±clip_raw`).
    pub enabled: bool,
    stats: NormalizerStats,
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl Normalizer {
    /// A normaliser of `size` components with no data yet (mean 0, std 1); `norm_eps` floors the std, `norm_clip` clips the normalised values, `clip_raw` the raw ones.
    pub fn new(size: usize, norm_eps: f32, norm_clip: f32, clip_raw: f32, enabled: bool) -> Self {
        Normalizer {
            size,
            norm_eps,
            norm_clip,
            clip_raw,
            enabled,
            stats: NormalizerStats {
                sum: vec![0.0; size],
                sumsq: vec![0.0; size],
                count: 0.0,
            },
            mean: vec![0.0; size],
            std: vec![1.0; size],
        }
    }

    /// A normaliser of `size` features with a learner's settings.
    pub fn from_settings(size: usize, settings: &crate::NormSettings) -> Self {
        Normalizer::new(
            size,
            settings.norm_eps,
            settings.norm_clip,
            settings.clip_raw,
            settings.enabled,
        )
    }

    /// Number of components.
    pub fn size(&self) -> usize {
        self.size
    }
    /// The current mean per component (as of the last [`Normalizer::recompute_stats`]).
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }
    /// The current standard deviation per component, floored at `norm_eps`.
    pub fn std(&self) -> &[f32] {
        &self.std
    }
    /// The running sums the mean and std are computed from.
    pub fn stats(&self) -> &NormalizerStats {
        &self.stats
    }

    /// Adds row-major rows of `size` values to the running sums (raw values clipped to
    /// `±clip_raw` first, as the reference clips before updating).
    pub fn update(&mut self, rows: &[f32]) {
        if self.size == 0 {
            return;
        }
        assert_eq!(
            rows.len() % self.size,
            0,
            "normaliser update with a partial row"
        );
        for row in rows.chunks_exact(self.size) {
            for ((s, q), x) in self
                .stats
                .sum
                .iter_mut()
                .zip(&mut self.stats.sumsq)
                .zip(row)
            {
                let x = x.clamp(-self.clip_raw, self.clip_raw) as f64;
                *s += x;
                *q += x * x;
            }
        }
        self.stats.count += (rows.len() / self.size) as f64;
    }

    /// Adds another worker's sums.
    pub fn merge(&mut self, other: &NormalizerStats) {
        assert_eq!(
            other.sum.len(),
            self.size,
            "merging statistics of another size"
        );
        for (a, b) in self.stats.sum.iter_mut().zip(&other.sum) {
            *a += b;
        }
        for (a, b) in self.stats.sumsq.iter_mut().zip(&other.sumsq) {
            *a += b;
        }
        self.stats.count += other.count;
    }

    /// Recomputes mean and std from the sums. Without data the normaliser stays the
    /// identity (mean 0, std 1), as it starts.
    pub fn recompute_stats(&mut self) {
        if self.stats.count == 0.0 {
            self.mean.fill(0.0);
            self.std.fill(1.0);
            return;
        }
        let count = self.stats.count;
        let eps2 = (self.norm_eps as f64).powi(2);
        for i in 0..self.size {
            let mean = self.stats.sum[i] / count;
            let var = (self.stats.sumsq[i] / count - mean * mean).max(eps2);
            self.mean[i] = mean as f32;
            self.std[i] = var.sqrt() as f32;
        }
    }

    /// Restores sums (checkpoint loading) and recomputes mean and std.
    pub fn set_stats(&mut self, stats: NormalizerStats) -> Result<(), (usize, usize)> {
        if stats.sum.len() != self.size || stats.sumsq.len() != self.size {
            return Err((self.size, stats.sum.len()));
        }
        self.stats = stats;
        self.recompute_stats();
        Ok(())
    }

    /// Normalises one value of feature `i`.
    #[inline]
    pub fn normalize_value(&self, i: usize, x: f32) -> f32 {
        let x = x.clamp(-self.clip_raw, self.clip_raw);
        if self.enabled {
            ((x - self.mean[i]) / self.std[i]).clamp(-self.norm_clip, self.norm_clip)
        } else {
            x
        }
    }

    /// Normalises `rows` row-major rows of `src` into columns `first_col..first_col + size`
    /// of the column-major matrix `dst` (`rows × ncols`).
    pub fn normalize_into_columns(
        &self,
        src: &[f32],
        rows: usize,
        dst: &mut [f32],
        first_col: usize,
    ) {
        assert_eq!(
            src.len(),
            rows * self.size,
            "normaliser input is not rows × size"
        );
        assert!(
            dst.len() >= (first_col + self.size) * rows,
            "destination too small"
        );
        for i in 0..self.size {
            let col = &mut dst[(first_col + i) * rows..(first_col + i + 1) * rows];
            for (r, out) in col.iter_mut().enumerate() {
                *out = self.normalize_value(i, src[r * self.size + i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_reference_formula() {
        let mut n = Normalizer::new(2, 0.01, 5.0, 200.0, true);
        // Feature 0 varies, feature 1 is constant (std floored at norm_eps).
        n.update(&[1.0, 3.0, 2.0, 3.0, 6.0, 3.0, 300.0, 3.0]);
        n.recompute_stats();
        // Feature 0 raw values after clip_raw: 1, 2, 6, 200.
        let xs = [1.0f64, 2.0, 6.0, 200.0];
        let mean = xs.iter().sum::<f64>() / 4.0;
        let var = xs.iter().map(|x| x * x).sum::<f64>() / 4.0 - mean * mean;
        assert!((n.mean()[0] as f64 - mean).abs() < 1e-4);
        assert!((n.std()[0] as f64 - var.sqrt()).abs() < 1e-4);
        assert_eq!(n.std()[1], 0.01);
        assert!((n.normalize_value(0, 10.0) as f64 - (10.0 - mean) / var.sqrt()).abs() < 1e-5);
        // (3.5 − 3) / 0.01 = 50 → clipped to 5.
        assert_eq!(n.normalize_value(1, 3.5), 5.0);
        assert_eq!(n.normalize_value(1, -1e9), -5.0);
    }

    #[test]
    fn merged_workers_equal_one_worker() {
        let data: Vec<f32> = (0..40).map(|i| (i as f32 * 0.37).sin() * 3.0).collect();
        let mut whole = Normalizer::new(4, 0.01, 5.0, 200.0, true);
        whole.update(&data);
        whole.recompute_stats();
        let mut a = Normalizer::new(4, 0.01, 5.0, 200.0, true);
        let mut b = Normalizer::new(4, 0.01, 5.0, 200.0, true);
        a.update(&data[..16]);
        b.update(&data[16..]);
        a.merge(b.stats());
        a.recompute_stats();
        for i in 0..4 {
            assert!((a.mean()[i] - whole.mean()[i]).abs() < 1e-6);
            assert!((a.std()[i] - whole.std()[i]).abs() < 1e-6);
        }
    }

    #[test]
    fn writes_transposed_columns() {
        let n = Normalizer::new(2, 0.01, 5.0, 200.0, false);
        let mut dst = vec![0.0; 3 * 4];
        n.normalize_into_columns(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 3, &mut dst, 1);
        assert_eq!(&dst[3..9], &[1.0, 3.0, 5.0, 2.0, 4.0, 6.0]);
    }
}
