//! Dimensionless, rotation-invariant contact features and the contact frame in which the
//! network's outputs become a force.
//!
//! Scales of one contact (R = R_eff, m = m_eff, F_s from the analytic normal model, see
//! [`crate::contact::normal::NormalModel::force_scale`]):
//!   length R, force F_s (k R^2 for Hertz, k R for Hooke), velocity v_s = sqrt(F_s R / m).
//! With them every elastic and damping law of pair granular is a function of dimensionless
//! numbers only, so one model serves other particle sizes and stiffnesses within its range.
//!
//! Features (all invariant under rotations and under the exchange of i and j, which flips n,
//! v_trel and the history together):
//!   delta/R, v_n/v_s, |v_trel|/v_s                          (every model)
//!   |xi|/R, (xi . v_trel)/(R v_s), (xi . n)/R                (with friction; xi = history)
//! Outputs y (dimensionless): F_ntot = F_s y0 along n, and F_t = F_s (y1 b_xi + y2 b_v) with the
//! softly normalised directions b_xi = (xi/R) / (|xi/R| + eps_xi), b_v = (v_trel/v_s) /
//! (|v_trel/v_s| + eps_v) (eps: training RMS values, stored in the model). Every tangential law
//! of pair granular (spring-dashpot, Coulomb-capped) lies in span(xi, v_trel); the soft
//! normalisation keeps y1, y2 bounded for a contact sliding fast (where F_t = mu F_n along a unit
//! direction). The pair of forces (+F on i, -F on j) conserves momentum by construction.

use crate::contact::vec3::*;
use crate::contact::ContactGeometry;

/// Names of the edge features, in order, without and with friction.
pub const EDGE_FEATURES_FRICTIONLESS: [&str; 2] = ["delta_over_r", "vn_over_vs"];
pub const EDGE_FEATURES_FRICTION: [&str; 6] = ["delta_over_r", "vn_over_vs", "vt_over_vs", "xi_over_r", "xi_dot_vt", "xi_dot_n"];
/// Column of delta/R_eff among the edge features (first in both lists).
pub const EDGE_DELTA_OVER_R: usize = 0;
/// Names of the node features (used by message passing).
pub const NODE_FEATURES: [&str; 2] = ["contacts_over_6", "radius_over_neighbour_mean"];
/// Names of the outputs y, in order, without and with friction: F_ntot/F_s, then the
/// coefficients of b_xi and b_v in F_t/F_s.
pub const OUTPUTS_FRICTIONLESS: [&str; 1] = ["fn_over_fs"];
pub const OUTPUTS_FRICTION: [&str; 3] = ["fn_over_fs", "ft_xi_coeff", "ft_vt_coeff"];

/// The edge features of a model with or without friction, in order.
pub fn edge_feature_names(friction: bool) -> &'static [&'static str] {
    if friction { &EDGE_FEATURES_FRICTION } else { &EDGE_FEATURES_FRICTIONLESS }
}
/// The outputs of a model with or without friction, in order.
pub fn output_names(friction: bool) -> &'static [&'static str] {
    if friction { &OUTPUTS_FRICTION } else { &OUTPUTS_FRICTIONLESS }
}

/// Number of edge features and of outputs.
pub fn n_edge_features(friction: bool) -> usize {
    edge_feature_names(friction).len()
}
pub fn n_outputs(friction: bool) -> usize {
    output_names(friction).len()
}

/// The contact frame: what turns dimensionless outputs into a force on i.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EdgeFrame {
    /// Unit normal from j to i.
    pub n: Vec3,
    /// History over R (dimensionless vector), 0 without friction.
    pub xi: Vec3,
    /// v_trel / v_s (dimensionless vector).
    pub vt: Vec3,
    /// Force scale F_s [force].
    pub fs: f64,
    /// |xi| and |vt| (the features xi_over_r and vt_over_vs, kept for the tangential basis).
    pub xi_len: f64,
    pub vt_len: f64,
}

impl EdgeFrame {
    /// The frame of normal `n`, history over R `xi`, v_trel / v_s `vt` and force scale `fs`.
    pub fn new(n: Vec3, xi: Vec3, vt: Vec3, fs: f64) -> EdgeFrame {
        EdgeFrame { n, xi, vt, fs, xi_len: len3(&xi), vt_len: len3(&vt) }
    }
}

/// Features of one touching contact, written to `out` (length [`n_edge_features`]).
/// `history` is the tangential spring displacement the force uses [length] (None: frictionless),
/// `fs` the force scale of the contact's analytic model.
pub fn edge_features(g: &ContactGeometry, history: Option<&Vec3>, fs: f64, out: &mut [f64]) -> EdgeFrame {
    let r = g.reff;
    let vs = (fs * r / g.meff).sqrt();
    let vt = scale3(1.0 / vs, &g.vtr);
    out[EDGE_DELTA_OVER_R] = g.delta / r;
    out[1] = g.vnnr / vs;
    match history {
        Some(h) => {
            let xi = scale3(1.0 / r, h);
            let (vt_len, xi_len) = (len3(&vt), len3(&xi));
            out[2] = vt_len;
            out[3] = xi_len;
            out[4] = dot3(&xi, &vt);
            out[5] = dot3(&xi, &g.nx);
            EdgeFrame { n: g.nx, xi, vt, fs, xi_len, vt_len }
        }
        None => EdgeFrame::new(g.nx, [0.0; 3], vt, fs),
    }
}

/// The softly normalised tangential directions (b_xi, b_v) of a contact.
#[inline]
pub fn tangential_basis(frame: &EdgeFrame, eps: [f64; 2]) -> (Vec3, Vec3) {
    (scale3(1.0 / (frame.xi_len + eps[0]), &frame.xi), scale3(1.0 / (frame.vt_len + eps[1]), &frame.vt))
}

/// The force on i [force] from the dimensionless outputs y (length [`n_outputs`]): (F_ntot, F_t).
#[inline]
pub fn edge_force(frame: &EdgeFrame, y: &[f64], eps: [f64; 2]) -> (f64, Vec3) {
    let fntot = frame.fs * y[0];
    let ft = if y.len() > 1 {
        let (bx, bv) = tangential_basis(frame, eps);
        scale3(frame.fs, &add3(&scale3(y[1], &bx), &scale3(y[2], &bv)))
    } else {
        [0.0; 3]
    };
    (fntot, ft)
}

/// Contacts of one lane block (`crate::contact::lanes::LANE_BLOCK`).
const LB: usize = crate::contact::lanes::LANE_BLOCK;

/// The edge features and frames of a block of contacts (structure of arrays, entry k of each
/// array one contact), with [`edge_features`]' operations in its order, so that every value is
/// that function's, bit for bit (IEEE square roots and quotients, no fused operations); as
/// vectors of the CPU's width where it has AVX2.
#[derive(Clone, Debug, Default)]
pub struct BlockFeatures {
    /// The raw features [feature][contact] ([`n_edge_features`] rows used).
    pub raw: [[f64; LB]; 6],
    /// The frames' xi (history over R), vt (v_trel / v_s) and their lengths.
    pub xi: [[f64; LB]; 3],
    pub vt: [[f64; LB]; 3],
    pub xi_len: [f64; LB],
    pub vt_len: [f64; LB],
}

/// What [`block_features`] reads of each contact of a block: the law's geometry
/// (`crate::contact::lanes::LaneDetail`), the tangential histories as stored [length] (used
/// with friction) and the force scales F_s [force].
pub struct BlockGeometry<'a> {
    pub delta: &'a [f64; LB],
    pub reff: &'a [f64; LB],
    pub meff: &'a [f64; LB],
    pub vnnr: &'a [f64; LB],
    pub vtr: &'a [[f64; LB]; 3],
    pub nx: &'a [[f64; LB]; 3],
    pub history: &'a [[f64; LB]; 3],
    pub fs: &'a [f64; LB],
}

impl BlockFeatures {
    /// The frame of contact `k` (as [`edge_features`] returns it), with its normal `n`.
    #[inline(always)]
    pub fn frame(&self, k: usize, n: Vec3, fs: f64) -> EdgeFrame {
        let v3 = |a: &[[f64; LB]; 3]| [a[0][k], a[1][k], a[2][k]];
        EdgeFrame { n, xi: v3(&self.xi), vt: v3(&self.vt), fs, xi_len: self.xi_len[k], vt_len: self.vt_len[k] }
    }
}

/// The features of every entry of a block into `out` (see [`BlockFeatures`]; entries past the
/// block's contacts get values that nothing reads); `friction` as the model's.
pub fn block_features(g: &BlockGeometry, friction: bool, out: &mut BlockFeatures) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { block_features_avx2(g, friction, out) };
        }
    }
    block_features_lanes(g, friction, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_features_avx2(g: &BlockGeometry, friction: bool, out: &mut BlockFeatures) {
    block_features_lanes(g, friction, out)
}

/// [`block_features`]: loops over the block that the compiler turns into vectors.
#[inline(always)]
fn block_features_lanes(g: &BlockGeometry, friction: bool, out: &mut BlockFeatures) {
    let mut vs = [0.0; LB];
    for k in 0..LB {
        vs[k] = (g.fs[k] * g.reff[k] / g.meff[k]).sqrt();
    }
    for k in 0..LB {
        let inv = 1.0 / vs[k];
        for c in 0..3 {
            out.vt[c][k] = inv * g.vtr[c][k];
        }
        out.raw[EDGE_DELTA_OVER_R][k] = g.delta[k] / g.reff[k];
        out.raw[1][k] = g.vnnr[k] / vs[k];
        let vt = [out.vt[0][k], out.vt[1][k], out.vt[2][k]];
        out.vt_len[k] = len3(&vt);
    }
    if friction {
        for k in 0..LB {
            let inv = 1.0 / g.reff[k];
            let xi = [inv * g.history[0][k], inv * g.history[1][k], inv * g.history[2][k]];
            let vt = [out.vt[0][k], out.vt[1][k], out.vt[2][k]];
            let nx = [g.nx[0][k], g.nx[1][k], g.nx[2][k]];
            out.xi_len[k] = len3(&xi);
            out.raw[2][k] = out.vt_len[k];
            out.raw[3][k] = out.xi_len[k];
            out.raw[4][k] = dot3(&xi, &vt);
            out.raw[5][k] = dot3(&xi, &nx);
            for c in 0..3 {
                out.xi[c][k] = xi[c];
            }
        }
    } else {
        out.xi = [[0.0; LB]; 3];
        out.xi_len = [0.0; LB];
    }
}
