//! The trust envelope: the range of every input feature seen in training. A contact whose
//! features leave the range widened by `margin` (a fraction of the range) is outside what the
//! model was trained on, and the pair style computes it with the analytic model instead.

use ndarray::{Array1, ArrayView1, ArrayView2, Axis};

#[derive(Clone, Debug, PartialEq)]
pub struct Envelope {
    pub min: Array1<f64>,
    pub max: Array1<f64>,
}

impl Envelope {
    /// Column minima and maxima of the training features [rows, cols].
    pub fn fit(x: ArrayView2<f64>) -> Envelope {
        let min = x.fold_axis(Axis(0), f64::INFINITY, |a, &b| a.min(b));
        let max = x.fold_axis(Axis(0), f64::NEG_INFINITY, |a, &b| a.max(b));
        Envelope { min, max }
    }

    /// Whether a feature row lies inside the envelope widened by `margin` times each range; a
    /// non-finite feature is never inside.
    #[inline]
    pub fn contains(&self, x: ArrayView1<f64>, margin: f64) -> bool {
        x.iter().zip(self.min.iter().zip(self.max.iter())).all(|(&v, (&lo, &hi))| {
            let w = margin * (hi - lo);
            v.is_finite() && v >= lo - w && v <= hi + w
        })
    }

    /// The first feature outside (index), for diagnostics.
    pub fn first_outside(&self, x: ArrayView1<f64>, margin: f64) -> Option<usize> {
        (0..x.len()).find(|&k| {
            let w = margin * (self.max[k] - self.min[k]);
            !(x[k].is_finite() && x[k] >= self.min[k] - w && x[k] <= self.max[k] + w)
        })
    }
}
