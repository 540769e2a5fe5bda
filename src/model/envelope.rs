//! The trust envelope: the range of every input feature that training covered densely, the
//! 0.05% to 99.95% quantiles of the training contacts (so that a handful of rattlers does not
//! stretch it). A contact whose features leave the range widened by `margin` (a fraction of the
//! range) is outside what the model was trained on, and the pair style computes it with the
//! analytic model instead.

use ndarray::{Array1, ArrayView1, ArrayView2, Axis};

#[derive(Clone, Debug, PartialEq)]
pub struct Envelope {
    pub min: Array1<f64>,
    pub max: Array1<f64>,
}

impl Envelope {
    /// Quantile of the training features kept out at each end.
    pub const TAIL: f64 = 5e-4;

    /// Column quantiles [TAIL, 1 - TAIL] of the training features [rows, cols].
    pub fn fit(x: ArrayView2<f64>) -> Envelope {
        let n = x.ncols();
        let (mut min, mut max) = (Array1::zeros(n), Array1::zeros(n));
        for (k, col) in x.axis_iter(Axis(1)).enumerate() {
            let mut v: Vec<f64> = col.iter().copied().filter(|v| v.is_finite()).collect();
            v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
            if v.is_empty() {
                continue;
            }
            let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
            min[k] = at(Self::TAIL);
            max[k] = at(1.0 - Self::TAIL);
        }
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

    /// Moves a feature row onto the nearest point of the envelope widened by `margin` times
    /// each range (a non-finite feature stays as it is).
    #[inline]
    pub fn clamp(&self, x: &mut [f64], margin: f64) {
        for (v, (&lo, &hi)) in x.iter_mut().zip(self.min.iter().zip(self.max.iter())) {
            let w = margin * (hi - lo);
            if *v < lo - w {
                *v = lo - w;
            } else if *v > hi + w {
                *v = hi + w;
            }
        }
    }

    /// The first feature outside (index), for diagnostics.
    pub fn first_outside(&self, x: ArrayView1<f64>, margin: f64) -> Option<usize> {
        (0..x.len()).find(|&k| {
            let w = margin * (self.max[k] - self.min[k]);
            !(x[k].is_finite() && x[k] >= self.min[k] - w && x[k] <= self.max[k] + w)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn clamp_moves_a_row_onto_the_nearest_point_of_the_widened_envelope() {
        let e = Envelope { min: array![0.0, -1.0], max: array![1.0, 1.0] };
        // margin 0.1: [-0.1, 1.1] and [-1.2, 1.2]
        let mut x = [2.0, -5.0];
        e.clamp(&mut x, 0.1);
        assert_eq!(x, [1.1, -1.2]);
        assert!(e.contains(ArrayView1::from(&x[..]), 0.1 + 1e-12));
        let mut inside = [0.5, 0.3];
        e.clamp(&mut inside, 0.1);
        assert_eq!(inside, [0.5, 0.3], "a row inside is left as it is");
        let mut nan = [f64::NAN, 0.0];
        e.clamp(&mut nan, 0.0);
        assert!(nan[0].is_nan(), "a non-finite feature stays non-finite (the contact is then refused)");
    }
}
