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
//! Outputs y (dimensionless): F_ntot = F_o y0 along n, and F_t = F_ot (y1 b_xi + y2 b_v) with the
//! output scales F_o of the model's [`OutputUnit`] (F_s, or the contact loads F_s L_n and F_s L_t
//! for the normal and the tangential outputs) and the
//! softly normalised directions b_xi = (xi/R) / (|xi/R| + eps_xi), b_v = (v_trel/v_s) /
//! (|v_trel/v_s| + eps_v) (eps: training RMS values, stored in the model). Every tangential law
//! of pair granular (spring-dashpot, Coulomb-capped) lies in span(xi, v_trel); the soft
//! normalisation keeps y1, y2 bounded for a contact sliding fast (where F_t = mu F_n along a unit
//! direction). The pair of forces (+F on i, -F on j) conserves momentum by construction.

use crate::contact::damping::DampingModel;
use crate::contact::vec3::*;
use crate::contact::{ContactGeometry, ContactModel};
use serde::{Deserialize, Serialize};

/// Names of the edge features, in order, without and with friction.
pub const EDGE_FEATURES_FRICTIONLESS: [&str; 2] = ["delta_over_r", "vn_over_vs"];
pub const EDGE_FEATURES_FRICTION: [&str; 6] = ["delta_over_r", "vn_over_vs", "vt_over_vs", "xi_over_r", "xi_dot_vt", "xi_dot_n"];
/// Column of delta/R_eff among the edge features (first in both lists).
pub const EDGE_DELTA_OVER_R: usize = 0;
/// The most edge features a model has: the geometric ones with friction and every
/// [`MaterialInput`].
pub const MAX_EDGE_FEATURES: usize = EDGE_FEATURES_FRICTION.len() + MaterialInput::ALL.len();

/// A coefficient of the contact law that a model may take as an edge feature, after the
/// geometric ones, so that one model serves a range of it (`select.material_inputs`; stored
/// in the model file as `material_inputs`). Every contact of a type pair has the pair's value.
/// The value is dimensionless, as the rest of the features: E and the radii are scaled out
/// by F_s and v_s, which leaves the restitution coefficient, the friction coefficient and
/// Poisson's ratio of the law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaterialInput {
    /// The damping ratio of the restitution coefficient e of the `tsuji` and
    /// `coeff_restitution` damping, zeta = -ln e / sqrt(pi^2 + ln^2 e) (0 for e = 1): a linear
    /// spring-dashpot's damping ratio with restitution e, to which both laws' damping
    /// coefficient is proportional for the dashpot (so the viscous force is linear in it).
    Restitution,
    /// The friction coefficient mu of the tangential model.
    Friction,
    /// Poisson's ratio nu of `hertz/material` (it sets Mindlin's k_t / k_n).
    Poisson,
}

impl MaterialInput {
    pub const ALL: [MaterialInput; 3] = [MaterialInput::Restitution, MaterialInput::Friction, MaterialInput::Poisson];

    /// The feature's name among the edge features.
    pub fn feature_name(self) -> &'static str {
        match self {
            MaterialInput::Restitution => "restitution_damping_ratio",
            MaterialInput::Friction => "mu",
            MaterialInput::Poisson => "nu",
        }
    }

    /// The coefficient's name in a training config and in the trained ranges (`e`, `mu`, `nu`).
    pub fn coefficient(self) -> &'static str {
        match self {
            MaterialInput::Restitution => "e",
            MaterialInput::Friction => "mu",
            MaterialInput::Poisson => "nu",
        }
    }

    /// The input of a config name (`e`, `mu` or `nu`).
    pub fn parse(name: &str) -> Option<MaterialInput> {
        MaterialInput::ALL.into_iter().find(|m| m.coefficient() == name)
    }

    /// The coefficient as law `m` has it (e, mu or nu as pair_coeff gives them; what the
    /// trained ranges compare, `crate::pair::ranges`), or why the law has none (a damping law
    /// without a restitution coefficient, a normal model without nu).
    pub fn coefficient_of(self, m: &ContactModel) -> std::result::Result<f64, String> {
        match self {
            MaterialInput::Restitution => match m.damping {
                DampingModel::Tsuji { .. } | DampingModel::CoeffRestitution { .. } => Ok(m.normal.damp()),
                _ => Err(format!("damping {} has no restitution coefficient", m.damping.name())),
            },
            MaterialInput::Friction => Ok(m.tangential.mu()),
            MaterialInput::Poisson => match m.normal.material() {
                Some((_, nu)) => Ok(nu),
                None => Err(format!("normal model {} has no Poisson's ratio", m.normal.name())),
            },
        }
    }

    /// The feature's value for contacts of law `m` (the coefficient, e as its damping ratio),
    /// or why the law has none ([`Self::coefficient_of`]).
    pub fn value(self, m: &ContactModel) -> std::result::Result<f64, String> {
        let c = self.coefficient_of(m)?;
        Ok(if self == MaterialInput::Restitution { restitution_damping_ratio(c) } else { c })
    }
}

/// zeta(e) = -ln e / sqrt(pi^2 + ln^2 e) [-], e in (0, 1] (Schwager & Poeschel 2007, the
/// linear dashpot's restitution e = exp(-pi zeta / sqrt(1 - zeta^2)) solved for zeta).
pub fn restitution_damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

/// What a dissipative normal output's damping coefficient is in units of (`select.damping_unit`;
/// stored in the model file as `damping_unit`): the viscous term of
/// [`NormalOutput::Dissipative`] and [`NormalOutput::DissipativeLoad`] is
///   softplus(z) s_z u (v_n/v_s) d^((p-1)/2),
/// with u the contact's [`EdgeFrame::damping`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingUnit {
    /// u = 1 (every model before this field, and the default).
    #[default]
    One,
    /// u = zeta(e), the contact law's restitution damping ratio ([`restitution_damping_ratio`],
    /// the model's [`MaterialInput::Restitution`] input). The dashpot of `damping
    /// coeff_restitution` is eta = 2 zeta sqrt(m_eff k_n) exactly (Schwager & Poeschel 2007), so
    /// softplus(z) s_z is then a function of the geometry alone, the same at every e: the
    /// network need not learn how the damping grows with zeta from the few restitution
    /// coefficients of its training runs (issue 18: slow impacts at an unseen, low e).
    RestitutionDampingRatio,
}

impl DampingUnit {
    /// Its name in a training config and in `gnn-train describe`.
    pub fn name(self) -> &'static str {
        match self {
            DampingUnit::One => "one",
            DampingUnit::RestitutionDampingRatio => "restitution_damping_ratio",
        }
    }

    /// The column among a model's edge features (`friction`, material inputs `inputs`) whose raw
    /// value is u, or None for u = 1; Err when the model has no such input.
    pub fn column(self, friction: bool, inputs: &[MaterialInput]) -> std::result::Result<Option<usize>, String> {
        match self {
            DampingUnit::One => Ok(None),
            DampingUnit::RestitutionDampingRatio => match inputs.iter().position(|&m| m == MaterialInput::Restitution) {
                Some(k) => Ok(Some(n_edge_features(friction) + k)),
                None => Err("damping_unit \"restitution_damping_ratio\" needs e among the material inputs".into()),
            },
        }
    }
}

/// u of a contact with the raw edge features `raw` (all of them): `raw[column]`, or 1.
#[inline(always)]
pub fn damping_factor(column: Option<usize>, raw: &[f64]) -> f64 {
    column.map_or(1.0, |c| raw[c])
}

/// The edge feature names of a model: the geometric ones ([`edge_feature_names`]), then its
/// material inputs.
pub fn model_edge_feature_names(friction: bool, inputs: &[MaterialInput]) -> Vec<&'static str> {
    let mut v = edge_feature_names(friction).to_vec();
    v.extend(inputs.iter().map(|m| m.feature_name()));
    v
}

/// The values of `inputs` for law `m`, in order (the edge features after the geometric ones).
pub fn material_values(inputs: &[MaterialInput], m: &ContactModel) -> std::result::Result<Vec<f64>, String> {
    inputs.iter().map(|i| i.value(m)).collect()
}

/// Names of the node features (used by message passing).
pub const NODE_FEATURES: [&str; 2] = ["contacts_over_6", "radius_over_neighbour_mean"];
/// Names of the outputs y, in order, without and with friction: F_ntot/F_s, then the
/// coefficients of b_xi and b_v in F_t/F_s ([`OutputUnit::ForceScale`]).
pub const OUTPUTS_FRICTIONLESS: [&str; 1] = ["fn_over_fs"];
pub const OUTPUTS_FRICTION: [&str; 3] = ["fn_over_fs", "ft_xi_coeff", "ft_vt_coeff"];
/// The same outputs over the contact load F_s L ([`OutputUnit::ContactLoad`]).
pub const OUTPUTS_FRICTIONLESS_LOAD: [&str; 1] = ["fn_over_load"];
pub const OUTPUTS_FRICTION_LOAD: [&str; 3] = ["fn_over_load", "ft_xi_over_load", "ft_vt_over_load"];
/// The outputs of [`OutputUnit::TangentialLoad`]: the normal one over F_s, the tangential ones
/// over the tangential load F_s L_t.
pub const OUTPUTS_FRICTION_TANGENTIAL_LOAD: [&str; 3] = ["fn_over_fs", "ft_xi_over_load", "ft_vt_over_load"];

/// Name of the extra network output of [`NormalOutput::Dissipative`] (after the outputs of
/// [`output_names`]): the normal damping coefficient before its softplus.
pub const NORMAL_DAMPING_OUTPUT: &str = "fn_damping_coeff";

/// How the network's outputs give the normal output y0 = F_ntot / F_o (stored in the model file
/// as `normal_output`; `select.normal_output` in a training config).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalOutput {
    /// y0 is the network's first output: any function of the features, v_n/v_s included.
    #[default]
    Total,
    /// Dissipative by construction. The network does not read v_n/v_s (its first layer's weights
    /// on that feature are 0, checked when the file is read), and has one more output z, so that
    ///   y0 = y_el - softplus(z) s_c (v_n/v_s) d^((p-1)/2),  d = delta/R_eff,
    /// with y_el (the first output), z and the other outputs functions of the other features
    /// only (s_c: the output scale of z; p the elastic load exponent of the training data's
    /// normal model, 3/2 for Hertz, 1 for Hooke). It is the form of every damping law of pair
    /// granular without limit_damping, F_ntot = F_ne(delta) - eta(delta) v_n with eta >= 0 (for
    /// Hertz eta ~ sqrt(m k_n) ~ d^(1/4) in these units). For a contact whose tangential state
    /// does not change, the elastic part is a function of the overlap alone, so a closed cycle
    /// of the overlap does no work with it, and the viscous part's power on the normal motion,
    /// -softplus(z) s_c F_o v_n^2 d^((p-1)/2) / v_s, is never positive: the network's error
    /// cannot put energy in through the normal force's velocity dependence.
    Dissipative { exponent: f64 },
    /// [`NormalOutput::Dissipative`] with the elastic output in units of the elastic load d^p:
    ///   y0 = y_el d^p - softplus(z) s_c (v_n/v_s) d^((p-1)/2).
    /// An elastic contact of hooke, hertz and hertz/material has y_el = 1 (F_ne / F_s = d^p,
    /// [`crate::contact::normal::NormalModel::force_scale`]), so the network learns a function
    /// that is nearly constant instead of one that spans the forces' orders of magnitude, and
    /// its relative error need not grow as the overlap falls (issue 18: the weak contacts of a
    /// packing at low pressure). The loss still weighs the contacts by their error in units of
    /// F_s, as for the other normal outputs.
    DissipativeLoad { exponent: f64 },
}

impl NormalOutput {
    /// Whether the network has the extra damping output (and does not read v_n/v_s).
    pub fn is_dissipative(self) -> bool {
        matches!(self, NormalOutput::Dissipative { .. } | NormalOutput::DissipativeLoad { .. })
    }

    /// The elastic load exponent p of a dissipative normal output (None for a total one).
    pub fn exponent(self) -> Option<f64> {
        match self {
            NormalOutput::Total => None,
            NormalOutput::Dissipative { exponent } | NormalOutput::DissipativeLoad { exponent } => Some(exponent),
        }
    }

    /// What the elastic output y_el multiplies: d^p for [`NormalOutput::DissipativeLoad`]
    /// (d = delta/R_eff), else 1; p = 3/2 and 1 with square roots instead of powers.
    #[inline(always)]
    pub fn elastic_load(self, d: f64) -> f64 {
        match self {
            NormalOutput::DissipativeLoad { exponent } => load_powers(d, exponent).0,
            _ => 1.0,
        }
    }

    /// (v_n/v_s) d^((p-1)/2) of a contact with features d = delta/R_eff and v = v_n/v_s: what
    /// the damping coefficient multiplies (0 for [`NormalOutput::Total`]); p = 3/2 and 1 with
    /// square roots instead of powers.
    #[inline(always)]
    pub fn viscous_load(self, d: f64, v: f64) -> f64 {
        match self {
            NormalOutput::Total => 0.0,
            NormalOutput::Dissipative { exponent } | NormalOutput::DissipativeLoad { exponent } => v * load_powers(d, exponent).2,
        }
    }
}

/// softplus(x) = ln(1 + e^x) > 0, without overflow (the trainer computes the same expression).
#[inline(always)]
pub fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// The network's output names of a model: [`output_names`], then the damping output of a
/// dissipative normal output ([`NormalOutput::is_dissipative`]).
pub fn model_output_names(friction: bool, unit: OutputUnit, dissipative: bool) -> Vec<&'static str> {
    let mut v = output_names(friction, unit).to_vec();
    if dissipative {
        v.push(NORMAL_DAMPING_OUTPUT);
    }
    v
}

/// The force of an output of 1, F_o [force], which turns the network's dimensionless outputs
/// into forces (stored in the model file; training divides the recorded forces by the same).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputUnit {
    /// F_o = F_s, the contact's force scale (the elastic force at delta = R_eff). The outputs
    /// span the contact forces' orders of magnitude, so a network of roughly constant absolute
    /// error is least accurate, relatively, on the weakest contacts (`crate::eval::accuracy`).
    #[default]
    ForceScale,
    /// F_o = F_s L_n for the normal output and F_s L_t for the tangential ones, with the contact
    /// loads (d = delta/R_eff, p the exponent of the training data's normal model: 3/2 for
    /// Hertz, 1 for Hooke; [`crate::contact::normal::NormalModel::elastic_load_exponent`]):
    ///   L_n = d^p + |v_n/v_s| d^((p-1)/2),  L_t = d^(p-1) |xi/R| + |v_t/v_s| d^((p-1)/2):
    /// the elastic forces of a spring of the normal model's stiffness (k_n ~ d^(p-1)) at the
    /// overlap and at the tangential spring's length xi (Mindlin's k_t ~ a ~ d^(p-1) for
    /// Hertz, a constant k_t for Hooke), plus the scale of a viscous force of that stiffness
    /// (eta ~ sqrt(m k)). A contact's force over them is of order 1 at every load (a constant
    /// for a purely elastic contact, about the damping coefficient where the viscous force
    /// dominates), so the loss weighs every contact by its relative error.
    ContactLoad { exponent: f64 },
    /// F_o = F_s for the normal output and F_s L_t for the tangential ones (L_t of
    /// [`OutputUnit::ContactLoad`]): the tangential outputs weigh every contact by its relative
    /// error, while the normal unit does not depend on v_n, so that it serves a dissipative
    /// normal output ([`NormalOutput::DissipativeLoad`] gives the normal force the same
    /// relative accuracy through its elastic load). Without friction it is
    /// [`OutputUnit::ForceScale`].
    TangentialLoad { exponent: f64 },
}

impl OutputUnit {
    /// (F_o of the normal output, F_o of the tangential outputs) [force] of a contact with force
    /// scale `fs` [force] and the features d = delta/R_eff, v_n/v_s, |xi/R| and |v_t/v_s|. Both
    /// are at least the smallest positive f64 (a contact of no tangential spring and no sliding
    /// has no tangential load).
    #[inline(always)]
    pub fn scales(self, fs: f64, delta_over_r: f64, vn_over_vs: f64, xi_len: f64, vt_len: f64) -> (f64, f64) {
        match self {
            OutputUnit::ForceScale => (fs, fs),
            OutputUnit::ContactLoad { exponent } => {
                let (n, t) = contact_loads(delta_over_r, vn_over_vs, xi_len, vt_len, exponent);
                (fs * n, fs * t)
            }
            OutputUnit::TangentialLoad { exponent } => {
                let (_, t) = contact_loads(delta_over_r, vn_over_vs, xi_len, vt_len, exponent);
                (fs, fs * t)
            }
        }
    }
}

/// (d^p, d^(p-1), d^((p-1)/2)) of d = delta/R_eff and the elastic load exponent p: the
/// elastic, spring and viscous loads of [`contact_loads`] and [`NormalOutput::viscous_load`];
/// p = 3/2 and 1 with square roots instead of powers.
#[inline(always)]
fn load_powers(d: f64, exponent: f64) -> (f64, f64, f64) {
    if exponent == 1.5 {
        let s = d.sqrt();
        (d * s, s, s.sqrt())
    } else if exponent == 1.0 {
        (d, 1.0, 1.0)
    } else {
        (d.powf(exponent), d.powf(exponent - 1.0), d.powf(0.5 * (exponent - 1.0)))
    }
}

/// The contact loads (L_n, L_t) of [`OutputUnit::ContactLoad`] (d = delta/R_eff, v = v_n/v_s,
/// xi = |xi/R|, vt = |v_t/v_s|), each at least the smallest positive f64; p = 3/2 and 1 with
/// square roots instead of powers.
#[inline(always)]
pub fn contact_loads(d: f64, v: f64, xi: f64, vt: f64, exponent: f64) -> (f64, f64) {
    let (elastic, spring, viscous) = load_powers(d, exponent);
    ((elastic + v.abs() * viscous).max(f64::MIN_POSITIVE), (spring * xi + vt * viscous).max(f64::MIN_POSITIVE))
}

/// The edge features of a model with or without friction, in order.
pub fn edge_feature_names(friction: bool) -> &'static [&'static str] {
    if friction { &EDGE_FEATURES_FRICTION } else { &EDGE_FEATURES_FRICTIONLESS }
}
/// The outputs of a model with or without friction and with output unit `unit`, in order.
pub fn output_names(friction: bool, unit: OutputUnit) -> &'static [&'static str] {
    match (friction, unit) {
        (true, OutputUnit::ForceScale) => &OUTPUTS_FRICTION,
        (false, OutputUnit::ForceScale) => &OUTPUTS_FRICTIONLESS,
        (true, OutputUnit::ContactLoad { .. }) => &OUTPUTS_FRICTION_LOAD,
        (false, OutputUnit::ContactLoad { .. }) => &OUTPUTS_FRICTIONLESS_LOAD,
        (true, OutputUnit::TangentialLoad { .. }) => &OUTPUTS_FRICTION_TANGENTIAL_LOAD,
        (false, OutputUnit::TangentialLoad { .. }) => &OUTPUTS_FRICTIONLESS,
    }
}

/// Number of edge features and of outputs.
pub fn n_edge_features(friction: bool) -> usize {
    edge_feature_names(friction).len()
}
pub fn n_outputs(friction: bool) -> usize {
    output_names(friction, OutputUnit::ForceScale).len()
}

/// The contact frame: what turns dimensionless outputs into a force on i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeFrame {
    /// Unit normal from j to i.
    pub n: Vec3,
    /// History over R (dimensionless vector), 0 without friction.
    pub xi: Vec3,
    /// v_trel / v_s (dimensionless vector).
    pub vt: Vec3,
    /// Output scales F_o [force] ([`OutputUnit::scales`]): the force of a normal output of 1
    /// and of a tangential one.
    pub fs: f64,
    pub fst: f64,
    /// |xi| and |vt| (the features xi_over_r and vt_over_vs, kept for the tangential basis).
    pub xi_len: f64,
    pub vt_len: f64,
    /// The features delta/R_eff and v_n/v_s (for [`NormalOutput::viscous_load`]).
    pub delta_over_r: f64,
    pub vn_over_vs: f64,
    /// The unit u of the damping coefficient ([`DampingUnit`]; 1 unless the model's
    /// `damping_unit` says otherwise, set by whoever writes the material inputs).
    pub damping: f64,
}

impl Default for EdgeFrame {
    fn default() -> EdgeFrame {
        EdgeFrame { n: [0.0; 3], xi: [0.0; 3], vt: [0.0; 3], fs: 0.0, fst: 0.0, xi_len: 0.0, vt_len: 0.0, delta_over_r: 0.0, vn_over_vs: 0.0, damping: 1.0 }
    }
}

impl EdgeFrame {
    /// The frame of normal `n`, history over R `xi`, v_trel / v_s `vt` and output scale `fs`
    /// (normal and tangential).
    pub fn new(n: Vec3, xi: Vec3, vt: Vec3, fs: f64) -> EdgeFrame {
        EdgeFrame { n, xi, vt, fs, fst: fs, xi_len: len3(&xi), vt_len: len3(&vt), delta_over_r: 0.0, vn_over_vs: 0.0, damping: 1.0 }
    }
}

/// Features of one touching contact, written to `out` (length [`n_edge_features`]), and its
/// frame with the output scale of `unit`. `history` is the tangential spring displacement the
/// force uses [length] (None: frictionless), `fs` the force scale of the contact's analytic
/// model.
pub fn edge_features(g: &ContactGeometry, history: Option<&Vec3>, fs: f64, unit: OutputUnit, out: &mut [f64]) -> EdgeFrame {
    let r = g.reff;
    let vs = (fs * r / g.meff).sqrt();
    let vt = scale3(1.0 / vs, &g.vtr);
    out[EDGE_DELTA_OVER_R] = g.delta / r;
    out[1] = g.vnnr / vs;
    let mut frame = match history {
        Some(h) => {
            let xi = scale3(1.0 / r, h);
            let (vt_len, xi_len) = (len3(&vt), len3(&xi));
            out[2] = vt_len;
            out[3] = xi_len;
            out[4] = dot3(&xi, &vt);
            out[5] = dot3(&xi, &g.nx);
            EdgeFrame { n: g.nx, xi, vt, fs, fst: fs, xi_len, vt_len, delta_over_r: 0.0, vn_over_vs: 0.0, damping: 1.0 }
        }
        None => EdgeFrame::new(g.nx, [0.0; 3], vt, fs),
    };
    (frame.delta_over_r, frame.vn_over_vs) = (out[EDGE_DELTA_OVER_R], out[1]);
    (frame.fs, frame.fst) = unit.scales(fs, out[EDGE_DELTA_OVER_R], out[1], frame.xi_len, frame.vt_len);
    frame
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
        scale3(frame.fst, &add3(&scale3(y[1], &bx), &scale3(y[2], &bv)))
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
/// vectors of the CPU's width where it has AVX2 or AVX-512.
#[derive(Clone, Debug, Default)]
pub struct BlockFeatures {
    /// The raw features [feature][contact] (the model's edge features: [`n_edge_features`]
    /// geometric rows from [`block_features`], then its material inputs, which the caller
    /// writes).
    pub raw: [[f64; LB]; MAX_EDGE_FEATURES],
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
    /// The frame of contact `k` (as [`edge_features`] returns it), with its normal `n`, force
    /// scale `fs` and the output unit `unit`.
    #[inline(always)]
    pub fn frame(&self, k: usize, n: Vec3, fs: f64, unit: OutputUnit) -> EdgeFrame {
        let v3 = |a: &[[f64; LB]; 3]| [a[0][k], a[1][k], a[2][k]];
        let (xi_len, vt_len) = (self.xi_len[k], self.vt_len[k]);
        let (fs, fst) = unit.scales(fs, self.raw[EDGE_DELTA_OVER_R][k], self.raw[1][k], xi_len, vt_len);
        EdgeFrame { n, xi: v3(&self.xi), vt: v3(&self.vt), fs, fst, xi_len, vt_len, delta_over_r: self.raw[EDGE_DELTA_OVER_R][k], vn_over_vs: self.raw[1][k], damping: 1.0 }
    }
}

crate::wide::wide_dispatch! {
    /// The features of every entry of a block into `out` (see [`BlockFeatures`]; entries past the
    /// block's contacts get values that nothing reads); `friction` as the model's.
    pub fn block_features / block_features_avx512 / block_features_avx2 => block_features_lanes (g: &BlockGeometry, friction: bool, out: &mut BlockFeatures)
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

/// The forces of a block's contacts from their network outputs (structure of arrays, entry k
/// one contact), as [`edge_force`] and `ContactForces::from_normal_tangential` compute them,
/// with their operations in their order, so that every value is theirs bit for bit; as vectors
/// of the CPU's width where it has AVX2 or AVX-512.
#[derive(Clone, Debug, Default)]
pub struct BlockForces {
    /// F_n,tot [force] along n (on i).
    pub fn_total: [f64; LB],
    /// F_t [force] (on i).
    pub ft: [[f64; LB]; 3],
    /// F_n,tot n + F_t [force] (on i).
    pub force: [[f64; LB]; 3],
    /// The torques on i and on j [force length].
    pub torque_i: [[f64; LB]; 3],
    pub torque_j: [[f64; LB]; 3],
}

/// What [`block_edge_forces`] reads of each contact of a block besides its features: the
/// dimensionless outputs y [output][contact] (1 without friction, else 3; de-normalised), the
/// normal and tangential force units (the frame's fs and fst) [force], the unit normal, the
/// radii and the overlap [length].
pub struct BlockOutputs<'a> {
    pub y: &'a [[f64; LB]; 3],
    pub n_y: usize,
    pub fs: &'a [f64; LB],
    pub fst: &'a [f64; LB],
    pub nx: &'a [[f64; LB]; 3],
    pub radi: &'a [f64; LB],
    pub radj: &'a [f64; LB],
    pub delta: &'a [f64; LB],
}

crate::wide::wide_dispatch! {
    /// The forces of every entry of a block (`o`, with the tangential basis from `fe` and its soft
    /// normalisations `eps`) into `out` (see [`BlockForces`]).
    pub fn block_edge_forces / block_edge_forces_avx512 / block_edge_forces_avx2 => block_edge_forces_lanes (fe: &BlockFeatures, o: &BlockOutputs, eps: [f64; 2], out: &mut BlockForces)
}

/// [`block_edge_forces`]: loops over the block that the compiler turns into vectors.
#[inline(always)]
fn block_edge_forces_lanes(fe: &BlockFeatures, o: &BlockOutputs, eps: [f64; 2], out: &mut BlockForces) {
    for k in 0..LB {
        out.fn_total[k] = o.fs[k] * o.y[0][k];
    }
    if o.n_y > 1 {
        for k in 0..LB {
            // tangential_basis, then edge_force's sum
            let (ix, iv) = (1.0 / (fe.xi_len[k] + eps[0]), 1.0 / (fe.vt_len[k] + eps[1]));
            for c in 0..3 {
                let (bx, bv) = (ix * fe.xi[c][k], iv * fe.vt[c][k]);
                out.ft[c][k] = o.fst[k] * (o.y[1][k] * bx + o.y[2][k] * bv);
            }
        }
    } else {
        out.ft = [[0.0; LB]; 3];
    }
    for k in 0..LB {
        let n = [o.nx[0][k], o.nx[1][k], o.nx[2][k]];
        let ft = [out.ft[0][k], out.ft[1][k], out.ft[2][k]];
        // contact_torques
        let t = scale3(-1.0, &cross3(&n, &ft));
        let (li, lj) = (crate::contact::torque_lever(o.radi[k], o.delta[k]), crate::contact::torque_lever(o.radj[k], o.delta[k]));
        for c in 0..3 {
            out.force[c][k] = out.fn_total[k] * n[c] + ft[c];
            out.torque_i[c][k] = li * t[c];
            out.torque_j[c][k] = lj * t[c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The restitution input is the linear dashpot's damping ratio of e (its closed form
    /// inverted: e = exp(-pi zeta / sqrt(1 - zeta^2))), a law without e has none, and the
    /// material inputs come after the geometric features under their names.
    #[test]
    fn material_inputs_are_the_laws_coefficients_after_the_geometric_features() {
        assert_eq!(restitution_damping_ratio(1.0), 0.0);
        for e in [0.05, 0.25, 0.5, 0.7, 0.9, 0.99] {
            let z = restitution_damping_ratio(e);
            let back = (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
            assert!((back - e).abs() <= 1e-14, "e {e}: zeta {z} gives back {back}");
        }
        let law = |l: &str| crate::contact::model::analytic_model(l).unwrap().1;
        let hm = law("hertz/material 1e7 0.7 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4");
        assert_eq!(material_values(&MaterialInput::ALL, &hm).unwrap(), vec![restitution_damping_ratio(0.7), 0.4, 0.25]);
        let ts = law("hertz/material 1e7 0.3 0.3 damping tsuji tangential mindlin NULL 1.0 0.5");
        assert_eq!(MaterialInput::Restitution.value(&ts).unwrap(), restitution_damping_ratio(0.3));
        let mv = law("hooke 300 0.5 damping mass_velocity tangential linear_history 150 0.5 0.1");
        assert_eq!(MaterialInput::Restitution.value(&mv).unwrap_err(), "damping mass_velocity has no restitution coefficient");
        assert_eq!(MaterialInput::Poisson.value(&mv).unwrap_err(), "normal model hooke has no Poisson's ratio");
        assert_eq!(MaterialInput::Friction.value(&mv).unwrap(), 0.1);
        assert_eq!(model_edge_feature_names(false, &[MaterialInput::Restitution, MaterialInput::Friction]), vec!["delta_over_r", "vn_over_vs", "restitution_damping_ratio", "mu"]);
        assert_eq!(MaterialInput::parse("e"), Some(MaterialInput::Restitution));
        assert_eq!(MaterialInput::parse("E"), None);
        assert_eq!(serde_json::to_string(&[MaterialInput::Restitution, MaterialInput::Poisson]).unwrap(), r#"["restitution","poisson"]"#);
    }

    /// The contact-load unit divides out Hertz's and Hooke's elastic forces (normal, and
    /// Mindlin's spring on the history) where the contact is at rest, and bounds a viscous force
    /// of the same stiffness: a purely elastic contact has constant outputs at every overlap, so
    /// they no longer span the forces' decades.
    #[test]
    fn the_contact_loads_are_the_elastic_forces_at_rest_and_bound_the_viscous_ones() {
        let (k, r) = (1.3e7_f64, 4e-4_f64);
        let fs = k * r * r;
        let u = OutputUnit::ContactLoad { exponent: 1.5 };
        for d in [1e-5, 3e-4, 1e-2, 0.1] {
            let delta = d * r;
            for xi in [0.0, 1e-7, 1e-3] {
                // hertz: F_ne = k sqrt(R delta) delta and a spring of k sqrt(R delta) on xi R;
                // hooke (F_s = k R): F_ne = k delta, k xi R
                let (hertz, mindlin) = (k * (r * delta).sqrt() * delta, k * (r * delta).sqrt() * xi * r);
                let (n, t) = u.scales(fs, d, 0.0, xi, 0.0);
                assert!((n - hertz).abs() <= 1e-14 * hertz && (t - mindlin).abs() <= 1e-14 * mindlin + fs * f64::MIN_POSITIVE, "hertz at delta/R {d}, xi/R {xi}: {n} {t} against {hertz} {mindlin}");
                let (n, t) = OutputUnit::ContactLoad { exponent: 1.0 }.scales(k * r, d, 0.0, xi, 0.0);
                assert!((n - k * delta).abs() <= 1e-14 * k * delta && (t - k * xi * r).abs() <= 1e-14 * k * xi * r + k * r * f64::MIN_POSITIVE, "hooke at delta/R {d}");
                let (n, t) = OutputUnit::ContactLoad { exponent: 1.25 }.scales(fs, d, 0.0, xi, 0.0);
                assert!((n - fs * d.powf(1.25)).abs() <= 1e-14 * n && (t - fs * d.powf(0.25) * xi).abs() <= 1e-14 * t + fs * f64::MIN_POSITIVE);
                assert_eq!(OutputUnit::ForceScale.scales(fs, d, 0.3, xi, 0.2), (fs, fs));
            }
            // a Hertz dashpot's force c |v| sqrt(m k_n) over F_s is c |v/v_s| d^(1/4), for either
            // sign of v: over the load it is at most c
            for v in [1e-6, -1e-3, 0.2] {
                let (n, t) = contact_loads(d, v, 0.0, v.abs(), 1.5);
                let y = (d.powf(1.5) + 0.7 * v * d.powf(0.25)) / n;
                assert!(y.abs() <= 1.0 + 1e-12, "delta/R {d}, v {v}: {y}");
                assert!((n - (d.powf(1.5) + v.abs() * d.powf(0.25))).abs() <= 1e-14 * n);
                assert!((t - v.abs() * d.powf(0.25)).abs() <= 1e-14 * t);
            }
        }
        // no tangential spring and no sliding: no tangential load, but a positive scale
        assert_eq!(contact_loads(1e-3, 0.0, 0.0, 0.0, 1.5).1, f64::MIN_POSITIVE);
        // the unit names the outputs, so that a file's outputs say which unit they are in
        assert_eq!(output_names(true, OutputUnit::ContactLoad { exponent: 1.5 }), &OUTPUTS_FRICTION_LOAD);
        assert_eq!(output_names(false, OutputUnit::ForceScale), &OUTPUTS_FRICTIONLESS);
        assert_eq!(serde_json::to_string(&OutputUnit::ContactLoad { exponent: 1.5 }).unwrap(), r#"{"contact_load":{"exponent":1.5}}"#);
        assert_eq!(OutputUnit::TangentialLoad { exponent: 1.5 }.scales(2.0, 0.01, 0.3, 0.02, 0.1), (2.0, OutputUnit::ContactLoad { exponent: 1.5 }.scales(2.0, 0.01, 0.3, 0.02, 0.1).1));
        assert_eq!(output_names(true, OutputUnit::TangentialLoad { exponent: 1.5 }), &OUTPUTS_FRICTION_TANGENTIAL_LOAD);
        assert_eq!(output_names(false, OutputUnit::TangentialLoad { exponent: 1.5 }), &OUTPUTS_FRICTIONLESS);
        assert_eq!(serde_json::to_string(&OutputUnit::ForceScale).unwrap(), r#""force_scale""#);
    }
}
