//! Normalisation statistics, computed from the training split and stored with the weights.

use ndarray::{Array1, Array2, ArrayView2, Axis};

/// x_norm = (x - mean) / std, per column.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalizer {
    pub mean: Array1<f64>,
    pub std: Array1<f64>,
}

/// Smallest standard deviation used (a constant feature is centred, not blown up).
pub const MIN_STD: f64 = 1e-12;

impl Normalizer {
    /// Column means and standard deviations of `x` [rows, cols].
    pub fn fit(x: ArrayView2<f64>) -> Normalizer {
        let n = x.nrows().max(1) as f64;
        let mean = x.sum_axis(Axis(0)) / n;
        let mut var = Array1::zeros(x.ncols());
        for (k, c) in x.axis_iter(Axis(1)).enumerate() {
            var[k] = c.iter().map(|&v| (v - mean[k]).powi(2)).sum::<f64>() / n;
        }
        let std = var.mapv(|v| v.sqrt().max(MIN_STD));
        Normalizer { mean, std }
    }

    pub fn apply(&self, x: ArrayView2<f64>) -> Array2<f64> {
        (&x - &self.mean) / &self.std
    }

    /// The normalised value of `v` in column `k` (the same arithmetic as [`Normalizer::apply`]).
    #[inline]
    pub fn apply_one(&self, k: usize, v: f64) -> f64 {
        (v - self.mean[k]) / self.std[k]
    }

    /// [`Normalizer::apply_one`] on a block of columns in place (`cols[k][r]`: column k of row
    /// r), column after column so that it runs as vectors.
    pub fn apply_columns<const N: usize>(&self, cols: &mut [[f64; N]]) {
        for (k, col) in cols.iter_mut().enumerate() {
            let (m, s) = (self.mean[k], self.std[k]);
            for v in col.iter_mut() {
                *v = (*v - m) / s;
            }
        }
    }
}

/// Output scales: y = out * scale + shift (shift only on the normal component), from the
/// network's normalised outputs to the dimensionless outputs of `features.rs`.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputScale {
    pub shift: Array1<f64>,
    pub scale: Array1<f64>,
}

impl OutputScale {
    /// y = out * scale + shift, in place, for every row of `out` [rows, n_out].
    pub fn to_outputs(&self, out: &mut Array2<f64>) {
        for mut row in out.rows_mut() {
            for k in 0..row.len() {
                row[k] = self.to_output(k, row[k]);
            }
        }
    }

    /// The output `k` of one normalised network output `v`.
    #[inline]
    pub fn to_output(&self, k: usize, v: f64) -> f64 {
        v * self.scale[k] + self.shift[k]
    }
}
