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

    /// The envelope widened by `margin` with its blend band `band`, laid out once for the trust
    /// weight of many rows ([`Banded::weight`], the pair style's per-contact call).
    pub fn banded(&self, margin: f64, band: f64) -> Banded {
        let (lo, hi) = (self.min.to_vec(), self.max.to_vec());
        let r: Vec<f64> = lo.iter().zip(&hi).map(|(&l, &h)| h - l).collect();
        Banded {
            margin,
            band,
            lo_w: lo.iter().zip(&r).map(|(&l, &r)| l - margin * r).collect(),
            hi_w: hi.iter().zip(&r).map(|(&h, &r)| h + margin * r).collect(),
            width: r.iter().map(|&r| band * r).collect(),
            lo,
            hi,
        }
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

/// An envelope widened by a margin, with its blend band ([`Envelope::banded`]): per feature the
/// range [lo, hi], the widened edges lo - margin r and hi + margin r and the band's width
/// band r (r = hi - lo), computed once.
#[derive(Clone, Debug, PartialEq)]
pub struct Banded {
    margin: f64,
    band: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
    lo_w: Vec<f64>,
    hi_w: Vec<f64>,
    width: Vec<f64>,
}

impl Banded {
    /// Whether this was made from `env` with `margin` and `band`.
    pub fn is_for(&self, env: &Envelope, margin: f64, band: f64) -> bool {
        self.margin.to_bits() == margin.to_bits() && self.band.to_bits() == band.to_bits() && self.lo.as_slice() == env.min.as_slice().expect("contiguous") && self.hi.as_slice() == env.max.as_slice().expect("contiguous")
    }

    /// The trust weight of a feature row in [0, 1]: 0 outside the envelope widened by the margin
    /// times each range (and for a non-finite feature), 1 further inside than the band times
    /// each range from that widened edge, and [`smoothstep`] of the distance in between,
    /// multiplied over the features. A continuous function of the row (with a continuous slope),
    /// so that a force blended with it has no jump at the envelope; band 0 gives the hard edge of
    /// [`Envelope::contains`] (1 inside, 0 outside).
    ///
    /// The common fully-inside row is tested without branches, and the distance into a band is
    /// divided by its width only inside it: for a positive width w, a / w < 1 exactly when
    /// a < w (the quotient of a < w rounds below 1), so the weight is that of the definition.
    #[inline]
    pub fn weight(&self, x: &[f64]) -> f64 {
        let n = x.len().min(self.lo.len());
        let (x, lo_w, hi_w, width) = (&x[..n], &self.lo_w[..n], &self.hi_w[..n], &self.width[..n]);
        if self.band <= 0.0 {
            // the hard edge of `Envelope::contains`
            let inside = x.iter().zip(lo_w.iter().zip(hi_w)).all(|(&v, (&l, &h))| v.is_finite() && v >= l && v <= h);
            return if inside { 1.0 } else { 0.0 };
        }
        let mut deep = true;
        for k in 0..n {
            let w = width[k];
            deep &= (x[k] - lo_w[k]).min(hi_w[k] - x[k]) >= w && w > 0.0 && w < f64::INFINITY;
        }
        if deep {
            return 1.0;
        }
        let mut weight = 1.0;
        for k in 0..n {
            let (v, lo, hi) = (x[k], self.lo[k], self.hi[k]);
            if !v.is_finite() {
                return 0.0;
            }
            if hi - lo <= 0.0 {
                // a feature the training never varied: the hard edge of `contains`
                if !(v >= lo && v <= hi) {
                    return 0.0;
                }
                continue;
            }
            let into = (v - lo_w[k]).min(hi_w[k] - v);
            let w = width[k];
            if !(into >= w && w > 0.0 && w.is_finite()) {
                let depth = into / w;
                if depth < 1.0 {
                    weight *= smoothstep(depth);
                    if weight == 0.0 {
                        return 0.0;
                    }
                }
            }
        }
        weight
    }

    crate::wide::wide_dispatch! {
        /// Which rows of a block of feature columns (`cols[f][k]`: feature f of row k) lie deeper
        /// than the band inside the widened envelope, where [`Banded::weight`] is 1 without further
        /// work: `deep[k]` true only then (false for every row with band 0). The same comparisons as
        /// `weight`, feature after feature over the block so that they run as vectors.
        pub fn deep_rows / deep_rows_avx512 / deep_rows_avx2 => deep_rows_lanes <const N: usize> (&self, cols: &[[f64; N]], deep: &mut [bool; N])
    }

    /// [`Banded::deep_rows`]: loops that the compiler turns into vectors.
    #[inline(always)]
    fn deep_rows_lanes<const N: usize>(&self, cols: &[[f64; N]], deep: &mut [bool; N]) {
        let n = cols.len().min(self.lo.len());
        *deep = [self.band > 0.0; N];
        for f in 0..n {
            let (l, h, w) = (self.lo_w[f], self.hi_w[f], self.width[f]);
            let usable = w > 0.0 && w < f64::INFINITY;
            for (d, &v) in deep.iter_mut().zip(&cols[f]) {
                *d &= (v - l).min(h - v) >= w && usable;
            }
        }
    }
}

/// The quintic smoothstep t^3 (10 - 15 t + 6 t^2) of t clamped to [0, 1]: 0 at and below 0, 1 at
/// and above 1, with zero first and second derivatives at both ends (so a force blended with it
/// has a continuous slope and curvature where the band begins and ends).
#[inline(always)]
pub fn smoothstep(t: f64) -> f64 {
    if !(t > 0.0) {
        0.0
    } else if t >= 1.0 {
        1.0
    } else {
        t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn the_weight_ramps_continuously_from_the_widened_edge_inwards() {
        let e = Envelope { min: array![0.0, -1.0], max: array![1.0, 1.0] };
        let w = |a: f64, band: f64| e.banded(0.1, band).weight(&[a, 0.0]);
        // margin 0.1: the widened edge of the first feature at -0.1 and 1.1; band 0.2: weight 1
        // from 0.1 to 0.9
        assert_eq!(w(-0.1, 0.2), 0.0);
        assert_eq!(w(-0.2, 0.2), 0.0);
        assert_eq!(w(0.1, 0.2), 1.0);
        assert_eq!(w(0.5, 0.2), 1.0);
        assert_eq!(w(1.1, 0.2), 0.0);
        assert!((w(0.0, 0.2) - 0.5).abs() < 1e-12, "half way through the band: {}", w(0.0, 0.2));
        // continuous: no step between neighbouring points anywhere across the band
        let mut prev = w(-0.15, 0.2);
        for k in 1..=3000 {
            let a = -0.15 + k as f64 * 1e-4;
            let cur = w(a, 0.2);
            assert!((cur - prev).abs() < 2e-3, "jump of {} at {a}", cur - prev);
            prev = cur;
        }
        // band 0 is the hard edge of contains()
        assert_eq!(w(1.05, 0.0), 1.0);
        assert_eq!(w(1.15, 0.0), 0.0);
        assert_eq!(e.banded(0.1, 0.2).weight(&[f64::NAN, 0.0]), 0.0);
    }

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
    #[test]
    fn the_fast_weight_is_the_plain_product_of_smoothsteps_bit_for_bit() {
        // the definition: each feature's smoothstep of its depth into the band, multiplied
        let plain = |e: &Envelope, x: &[f64], margin: f64, band: f64| -> f64 {
            let mut w = 1.0;
            for (k, &v) in x.iter().enumerate() {
                let (lo, hi) = (e.min[k], e.max[k]);
                let r = hi - lo;
                if !v.is_finite() {
                    return 0.0;
                }
                if r <= 0.0 {
                    if !(v >= lo && v <= hi) {
                        return 0.0;
                    }
                    continue;
                }
                let depth = (v - (lo - margin * r)).min((hi + margin * r) - v) / (band * r);
                if depth < 1.0 {
                    w *= smoothstep(depth);
                }
            }
            w
        };
        // a constant feature, a narrow one and wide ones; rows inside, in the bands, outside
        let e = Envelope { min: array![0.0, -1.0, 2.0, 1e-3, -3e5], max: array![1.0, 1.0, 2.0, 1.1e-3, 7e5] };
        let mut state = 11u64;
        let mut u = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut banded, mut deep) = (0, 0);
        for _ in 0..200_000 {
            let x: Vec<f64> = (0..5).map(|k| e.min[k] + (e.max[k] - e.min[k]) * (1.3 * u() - 0.15)).collect();
            for band in [0.05, 0.2] {
                let (a, b) = (e.banded(0.05, band).weight(&x), plain(&e, &x, 0.05, band));
                assert_eq!(a.to_bits(), b.to_bits(), "{x:?}, band {band}: {a} against {b}");
                banded += (a > 0.0 && a < 1.0) as usize;
                deep += (a == 1.0) as usize;
            }
        }
        assert!(banded > 10_000 && deep > 10_000, "{banded} rows in a band, {deep} fully inside");
    }
}
