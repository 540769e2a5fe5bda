//! Normalisation statistics, computed from the training split and stored with the weights.

use super::features::{softplus, EdgeFrame, NormalOutput};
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

    crate::wide::wide_dispatch! {
        /// [`Normalizer::apply_one`] on a block of columns in place (`cols[k][r]`: column k of row
        /// r), column after column so that it runs as vectors.
        pub fn apply_columns / apply_columns_avx512 / apply_columns_avx2 => apply_columns_lanes <const N: usize> (&self, cols: &mut [[f64; N]])
    }

    /// [`Normalizer::apply_columns`]: loops that the compiler turns into vectors (IEEE
    /// quotients: the same values at every width).
    #[inline(always)]
    fn apply_columns_lanes<const N: usize>(&self, cols: &mut [[f64; N]]) {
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
    /// The output `k` of one normalised network output `v`.
    #[inline]
    pub fn to_output(&self, k: usize, v: f64) -> f64 {
        v * self.scale[k] + self.shift[k]
    }

    /// The dimensionless outputs y of `features.rs` (1 or 3 of them, written to y[..n]; returns
    /// n) of one contact's normalised network outputs `raw` (all of the network's outputs) in
    /// its frame. With [`NormalOutput::Dissipative`] the last network output is the damping
    /// coefficient z, and y0 = y_el - softplus(z) s_z u (v_n/v_s) d^((p-1)/2) (with
    /// [`NormalOutput::DissipativeLoad`] y_el d^p in place of y_el; u the frame's damping unit,
    /// [`crate::model::features::DampingUnit`]); else y = raw * scale + shift.
    #[inline]
    pub fn outputs(&self, normal: NormalOutput, raw: &[f64], frame: &EdgeFrame, y: &mut [f64; 3]) -> usize {
        let n = if normal.is_dissipative() { raw.len() - 1 } else { raw.len() };
        for (k, (v, &r)) in y[..n].iter_mut().zip(raw).enumerate() {
            *v = self.to_output(k, r);
        }
        if let NormalOutput::DissipativeLoad { .. } = normal {
            y[0] *= normal.elastic_load(frame.delta_over_r);
        }
        if normal.is_dissipative() {
            let c = softplus(raw[n]) * self.scale[n];
            y[0] -= c * normal.viscous_load(frame.delta_over_r, frame.vn_over_vs) * frame.damping;
        }
        n
    }

    /// [`OutputScale::outputs`] of a block of contacts (structure of arrays, entry k one
    /// contact): the normalised network outputs `raw` [output][contact] (the first `n_raw`
    /// rows), with each contact's delta/R, v_n/v_s and damping unit u (what the frame gives
    /// `outputs`; None: u = 1), into y [output][contact]; returns the number of outputs. The
    /// same operations in the same order, entry by entry, so every value is that of `outputs`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn outputs_block(&self, normal: NormalOutput, raw: &[[f64; LB]; 4], n_raw: usize, delta_over_r: &[f64; LB], vn_over_vs: &[f64; LB], damping: Option<&[f64; LB]>, y: &mut [[f64; LB]; 3]) -> usize {
        let n = if normal.is_dissipative() { n_raw - 1 } else { n_raw };
        for (o, (yo, ro)) in y[..n].iter_mut().zip(raw).enumerate() {
            let (scale, shift) = (self.scale[o], self.shift[o]);
            for (v, &r) in yo.iter_mut().zip(ro) {
                *v = r * scale + shift;
            }
        }
        if let NormalOutput::DissipativeLoad { .. } = normal {
            for (v, &d) in y[0].iter_mut().zip(delta_over_r) {
                *v *= normal.elastic_load(d);
            }
        }
        if normal.is_dissipative() {
            for k in 0..LB {
                let c = softplus(raw[n][k]) * self.scale[n];
                y[0][k] -= c * normal.viscous_load(delta_over_r[k], vn_over_vs[k]) * damping.map_or(1.0, |u| u[k]);
            }
        }
        n
    }
}

/// Contacts of one lane block (`crate::contact::lanes::LANE_BLOCK`).
const LB: usize = crate::contact::lanes::LANE_BLOCK;

#[cfg(test)]
mod tests {
    use super::*;

    /// A dissipative normal output is the first output de-normalised, minus softplus(z) s_z
    /// (v_n/v_s) d^((p-1)/2) (z the last output), so its velocity term opposes v_n for every z;
    /// a total output is the first output whatever v_n is.
    #[test]
    fn a_dissipative_normal_output_is_the_elastic_output_minus_a_damping_that_opposes_v_n() {
        let out = OutputScale { shift: Array1::from_vec(vec![0.3, 0.0, 0.0, 0.0]), scale: Array1::from_vec(vec![2.0, 0.5, 0.5, 0.7]) };
        let (hertz, hooke) = (NormalOutput::Dissipative { exponent: 1.5 }, NormalOutput::Dissipative { exponent: 1.0 });
        for z in [-40.0, -3.0, 0.0, 2.0, 40.0] {
            let raw = [0.1, -0.2, 0.4, z];
            for d in [1e-5, 1e-3, 0.05] {
                for v in [-0.3, -1e-6, 0.0, 1e-4, 0.3] {
                    let frame = EdgeFrame { delta_over_r: d, vn_over_vs: v, ..EdgeFrame::default() };
                    let mut y = [0.0; 3];
                    assert_eq!(out.outputs(hertz, &raw, &frame, &mut y), 3);
                    let el = 0.1 * 2.0 + 0.3;
                    let c = (1.0 + f64::exp(z)).ln() * 0.7;
                    let want = el - c * v * d.powf(0.25);
                    assert!((y[0] - want).abs() <= 1e-15 * (el.abs() + (c * v).abs()) + 1e-300, "z {z}, d {d}, v {v}: {} against {want}", y[0]);
                    assert!((y[0] - el) * v <= 0.0, "z {z}, d {d}, v {v}: the damping term {} does not oppose v", y[0] - el);
                    assert_eq!((y[1], y[2]), (-0.1, 0.2));
                    out.outputs(hooke, &raw, &frame, &mut y);
                    assert!((y[0] - (el - c * v)).abs() <= 1e-15 * (el.abs() + (c * v).abs()) + 1e-300, "hooke: no d dependence");
                    assert_eq!(out.outputs(NormalOutput::Total, &raw[..3], &frame, &mut y), 3);
                    assert_eq!(y[0], el);
                }
            }
        }
        assert_eq!(softplus(800.0), 800.0);
        assert!(softplus(-800.0) >= 0.0 && softplus(-30.0) > 0.0);
    }

    /// With the elastic output in units of the elastic load, y0 = y_el d^p - softplus(z) s_z u
    /// (v_n/v_s) d^((p-1)/2): a constant y_el gives F_ne / F_s = y_el d^p at rest, for every d,
    /// and the viscous term is linear in the damping unit u.
    #[test]
    fn a_dissipative_load_output_scales_the_elastic_output_by_the_elastic_load() {
        let out = OutputScale { shift: Array1::from_vec(vec![1.0, 0.0, 0.0, 0.0]), scale: Array1::from_vec(vec![1.0, 0.5, 0.5, 0.7]) };
        for (p, pow) in [(1.5, 1.5f64), (1.0, 1.0)] {
            let normal = NormalOutput::DissipativeLoad { exponent: p };
            for d in [1e-5, 1e-3, 0.05] {
                for (v, u) in [(-0.3, 1.0), (0.0, 1.0), (1e-4, 1.0), (-0.3, 0.215), (1e-4, 0.04)] {
                    let raw = [0.02, -0.2, 0.4, 0.5];
                    // u: the damping unit (a damping ratio zeta(e) with damping_unit = restitution_damping_ratio)
                    let frame = EdgeFrame { delta_over_r: d, vn_over_vs: v, damping: u, ..EdgeFrame::default() };
                    let mut y = [0.0; 3];
                    assert_eq!(out.outputs(normal, &raw, &frame, &mut y), 3);
                    let c = (1.0 + f64::exp(0.5)).ln() * 0.7 * u;
                    let want = 1.02 * d.powf(pow) - c * v * d.powf(0.5 * (pow - 1.0));
                    assert!((y[0] - want).abs() <= 1e-14 * (want.abs() + (c * v).abs()) + 1e-300, "p {p}, d {d}, v {v}: {} against {want}", y[0]);
                    assert_eq!((y[1], y[2]), (-0.1, 0.2));
                }
            }
        }
    }

    /// The block form gives every contact the values of the contact-by-contact one, bit for
    /// bit, for every normal output.
    #[test]
    fn the_block_outputs_are_the_outputs_of_each_contact() {
        let out = OutputScale { shift: Array1::from_vec(vec![0.9, 0.0, 0.0, 0.0]), scale: Array1::from_vec(vec![1.3, 0.5, 0.5, 0.7]) };
        for normal in [NormalOutput::Total, NormalOutput::Dissipative { exponent: 1.5 }, NormalOutput::DissipativeLoad { exponent: 1.5 }, NormalOutput::DissipativeLoad { exponent: 1.0 }, NormalOutput::DissipativeLoad { exponent: 1.2 }] {
            let n_raw = if normal.is_dissipative() { 4 } else { 3 };
            let (mut raw, mut d, mut v) = ([[0.0; LB]; 4], [0.0; LB], [0.0; LB]);
            for k in 0..LB {
                let x = k as f64 / LB as f64;
                for (o, r) in raw.iter_mut().enumerate() {
                    r[k] = (0.37 * (k + 3 * o) as f64).sin();
                }
                (d[k], v[k]) = (1e-4 + 0.1 * x * x, 0.01 * (x - 0.4));
            }
            // the damping unit u = 1 (None) and per contact (a damping ratio zeta(e))
            let u: [f64; LB] = std::array::from_fn(|k| 0.05 + 0.3 * (k % 5) as f64 / 4.0);
            for damping in [None, Some(&u)] {
                let mut y = [[0.0; LB]; 3];
                assert_eq!(out.outputs_block(normal, &raw, n_raw, &d, &v, damping, &mut y), 3);
                for k in 0..LB {
                    let r: Vec<f64> = (0..n_raw).map(|o| raw[o][k]).collect();
                    let frame = EdgeFrame { delta_over_r: d[k], vn_over_vs: v[k], damping: damping.map_or(1.0, |u| u[k]), ..EdgeFrame::default() };
                    let mut one = [0.0; 3];
                    out.outputs(normal, &r, &frame, &mut one);
                    for o in 0..3 {
                        assert_eq!(one[o].to_bits(), y[o][k].to_bits(), "{normal:?}, u {:?}, contact {k}, output {o}", damping.map(|u| u[k]));
                    }
                }
            }
        }
    }
}
