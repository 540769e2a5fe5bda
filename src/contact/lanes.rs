//! The analytic law of the common contact models on [`LANES`] contacts at once: the contact
//! geometry, the normal force (hooke, hertz, hertz/material), any of the five damping models,
//! and the tangential spring-dashpot of `linear_history` or `mindlin` with its Coulomb cap, as
//! [`super::evaluate`] computes them, for models without rolling, twisting, heat,
//! `synchronized_verlet` or a classic law ([`LaneLaw::of`] says which).
//!
//! A block holds its contacts as structure of arrays ([`LaneBlock`]: one array per component,
//! one entry per contact). The law runs on [`Lanes`], eight f64 values whose operations are
//! element-wise IEEE operations (+, -, *, /, sqrt, no fused multiply-add), which LLVM turns into
//! AVX-512 instructions in the `avx512f` copy of the loop ([`law`] picks it at run time) and
//! into narrower vectors otherwise. Each lane's arithmetic is the scalar law's, operation for
//! operation and in the same order, and the scalar law's branches become selections between
//! both results (a branch's result computed for every lane, kept where its condition holds,
//! with Rust's comparisons, NaN included). So every value is the scalar law's to the bit,
//! which the tests check on random contacts of every kind, sliding, rotating and not.

use super::damping::DampingModel;
use super::normal::NormalModel;
use super::tangential::TangentialModel;
use super::ContactModel;
use std::ops::{Add, Div, Mul, Sub};

/// Contacts per vector.
pub const LANES: usize = 8;
/// Contacts per block (a multiple of [`LANES`]).
pub const LANE_BLOCK: usize = 32;

/// The normal force of a lane law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneNormal {
    /// F_ne = k delta (`hooke`).
    Hooke,
    /// F_ne = k a delta (`hertz`, `hertz/material`).
    Hertz,
}

/// The damping prefactor eta_n of a lane law (`velocity`, `mass_velocity`, `viscoelastic`,
/// and `tsuji` and `coeff_restitution`, which both scale sqrt(m_eff F_ne / delta)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneDamping {
    Velocity,
    MassVelocity,
    Viscoelastic,
    SqrtMassStiffness,
}

/// The tangential stiffness of a lane law: k_t (`linear_history`) or k_t a (`mindlin`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneTangential {
    LinearHistory,
    Mindlin,
}

/// The sub-models of a lane law: the same for every contact of a block (the coefficients may
/// differ per type pair).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LaneKind {
    pub normal: LaneNormal,
    pub damping: LaneDamping,
    pub tangential: LaneTangential,
    /// `limit_damping`: F_n,tot clamped at 0.
    pub limit_damping: bool,
    /// Some slot reads the contact radius a = sqrt(delta R_eff) (hertz, viscoelastic, mindlin:
    /// the model's `GeometryNeeds::contact_radius`); otherwise its square root is skipped and
    /// a is 0, as in the contact geometry.
    pub contact_radius: bool,
}

/// A contact model as the lane law reads it: its kind and its five coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneLaw {
    pub kind: LaneKind,
    /// Normal stiffness k_n [force/length, or pressure for hertz].
    pub kn: f64,
    /// The damping model's coefficient (eta_n0, or the tsuji alpha, or the coeff_restitution
    /// factor).
    pub damp: f64,
    /// Tangential stiffness k_t, damping ratio x_gamma_t and friction coefficient mu.
    pub kt: f64,
    pub xt: f64,
    pub mu: f64,
}

impl LaneLaw {
    /// The lane law of `model`, when its sub-models are ones the lane law computes (module
    /// docs); None otherwise (the contact-by-contact law then computes it).
    pub fn of(model: &ContactModel) -> Option<LaneLaw> {
        use super::rolling::RollingModel;
        use super::twisting::TwistingModel;
        let g = model.geometry;
        if model.classic.is_some()
            || model.rolling != RollingModel::None
            || model.twisting != TwistingModel::None
            || model.heat.conducts()
            || model.synchronized_verlet
            || g.contact_point_lever
            || g.relative_rotation
            || g.half_step_normal
        {
            return None;
        }
        let (normal, kn) = match model.normal {
            NormalModel::Hooke { k, .. } => (LaneNormal::Hooke, k),
            NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } => (LaneNormal::Hertz, k),
            NormalModel::Dmt { .. } | NormalModel::Jkr { .. } => return None,
        };
        let (damping, damp) = match model.damping {
            DampingModel::Velocity { eta } => (LaneDamping::Velocity, eta),
            DampingModel::MassVelocity { eta } => (LaneDamping::MassVelocity, eta),
            DampingModel::Viscoelastic { eta } => (LaneDamping::Viscoelastic, eta),
            DampingModel::Tsuji { alpha } => (LaneDamping::SqrtMassStiffness, alpha),
            DampingModel::CoeffRestitution { d } => (LaneDamping::SqrtMassStiffness, d),
        };
        let (tangential, kt, xt, mu) = match model.tangential {
            TangentialModel::LinearHistory { k, xt, mu } => (LaneTangential::LinearHistory, k, xt, mu),
            TangentialModel::Mindlin { k, xt, mu } => (LaneTangential::Mindlin, k, xt, mu),
            _ => return None,
        };
        let kind = LaneKind { normal, damping, tangential, limit_damping: model.limit_damping, contact_radius: g.contact_radius };
        Some(LaneLaw { kind, kn, damp, kt, xt, mu })
    }
}

/// [`LANE_BLOCK`] contacts as structure of arrays: entry k of every array is contact k.
#[derive(Clone, Debug)]
#[repr(C, align(64))]
pub struct LaneBlock {
    /// In: the branch vector x_i - x_j [length] (3 components), |dx|^2, R_i + R_j, R_i, R_j.
    pub dx: [[f64; LANE_BLOCK]; 3],
    pub rsq: [f64; LANE_BLOCK],
    pub radsum: [f64; LANE_BLOCK],
    pub radi: [f64; LANE_BLOCK],
    pub radj: [f64; LANE_BLOCK],
    /// In: v_i - v_j [length/time], omega_i and omega_j [1/time], the masses m_i and m_j
    /// [mass] and whether each is frozen (1) or not (0), of which m_eff is made as
    /// `pair::atoms::effective_mass` makes it.
    pub vr: [[f64; LANE_BLOCK]; 3],
    pub wi: [[f64; LANE_BLOCK]; 3],
    pub wj: [[f64; LANE_BLOCK]; 3],
    pub mass: [[f64; LANE_BLOCK]; 2],
    pub frozen: [[f64; LANE_BLOCK]; 2],
    /// In: the coefficients of each contact's [`LaneLaw`].
    pub kn: [f64; LANE_BLOCK],
    pub damp: [f64; LANE_BLOCK],
    pub kt: [f64; LANE_BLOCK],
    pub xt: [f64; LANE_BLOCK],
    pub mu: [f64; LANE_BLOCK],
    /// In and out: the tangential history xi (its three values).
    pub xi: [[f64; LANE_BLOCK]; 3],
    /// Out: the force on i, the torques on i and on j.
    pub force: [[f64; LANE_BLOCK]; 3],
    pub torque_i: [[f64; LANE_BLOCK]; 3],
    pub torque_j: [[f64; LANE_BLOCK]; 3],
}

impl Default for LaneBlock {
    fn default() -> Self {
        let (a, v) = ([0.0; LANE_BLOCK], [[0.0; LANE_BLOCK]; 3]);
        LaneBlock { dx: v, rsq: a, radsum: a, radi: a, radj: a, vr: v, wi: v, wj: v, mass: [a; 2], frozen: [a; 2], kn: a, damp: a, kt: a, xt: a, mu: a, xi: v, force: v, torque_i: v, torque_j: v }
    }
}

impl LaneBlock {
    /// Writes contact k's separation: x_i - x_j, its square, the radii and their sum.
    #[inline(always)]
    pub fn set_separation(&mut self, k: usize, dx: &[f64; 3], rsq: f64, radsum: f64, radi: f64, radj: f64) {
        for d in 0..3 {
            self.dx[d][k] = dx[d];
        }
        (self.rsq[k], self.radsum[k], self.radi[k], self.radj[k]) = (rsq, radsum, radi, radj);
    }

    /// Writes the rest of contact k's inputs: relative velocity, spins, masses and whether they
    /// are frozen, law coefficients and tangential history.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn set_motion(&mut self, k: usize, vr: &[f64; 3], wi: &[f64; 3], wj: &[f64; 3], mass: [f64; 2], frozen: [bool; 2], law: &LaneLaw, xi: &[f64]) {
        for d in 0..3 {
            self.vr[d][k] = vr[d];
            self.wi[d][k] = wi[d];
            self.wj[d][k] = wj[d];
            self.xi[d][k] = xi[d];
        }
        for s in 0..2 {
            self.mass[s][k] = mass[s];
            self.frozen[s][k] = frozen[s] as u8 as f64;
        }
        (self.kn[k], self.damp[k], self.kt[k], self.xt[k], self.mu[k]) = (law.kn, law.damp, law.kt, law.xt, law.mu);
    }

    /// Copies contact 0's inputs into entries n.. up to the next multiple of [`LANES`], so that
    /// every lane of the last vector holds a contact (whose results are not read).
    fn pad(&mut self, n: usize) -> usize {
        let end = n.div_ceil(LANES) * LANES;
        for k in n..end {
            for d in 0..3 {
                self.dx[d][k] = self.dx[d][0];
                self.vr[d][k] = self.vr[d][0];
                self.wi[d][k] = self.wi[d][0];
                self.wj[d][k] = self.wj[d][0];
                self.xi[d][k] = self.xi[d][0];
            }
            for s in 0..2 {
                self.mass[s][k] = self.mass[s][0];
                self.frozen[s][k] = self.frozen[s][0];
            }
            for a in [&mut self.rsq, &mut self.radsum, &mut self.radi, &mut self.radj, &mut self.kn, &mut self.damp, &mut self.kt, &mut self.xt, &mut self.mu] {
                a[k] = a[0];
            }
        }
        end
    }
}

/// Computes the first `n` contacts of `block` (1 <= n <= [`LANE_BLOCK`]) with the sub-models
/// `kind`: their forces and torques, and their tangential history advanced (integrated when
/// `history_update`, over the timestep `dt`), in place.
pub fn law(kind: LaneKind, block: &mut LaneBlock, n: usize, history_update: bool, dt: f64) {
    assert!((1..=LANE_BLOCK).contains(&n), "a lane block holds 1 to {LANE_BLOCK} contacts, not {n}");
    let end = block.pad(n);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            unsafe { law_avx512(kind, block, end, history_update, dt) };
            return;
        }
    }
    law_vectors(kind, block, end, history_update, dt);
}

/// [`law_vectors`] compiled for AVX-512.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn law_avx512(kind: LaneKind, block: &mut LaneBlock, end: usize, history_update: bool, dt: f64) {
    law_vectors(kind, block, end, history_update, dt);
}

/// The law on the vectors of entries 0..end (a multiple of [`LANES`]).
#[inline(always)]
fn law_vectors(kind: LaneKind, b: &mut LaneBlock, end: usize, history_update: bool, dt: f64) {
    for c in (0..end).step_by(LANES) {
        let ld = |a: &[f64; LANE_BLOCK]| Lanes::load(&a[c..c + LANES]);
        let ld3 = |a: &[[f64; LANE_BLOCK]; 3]| [ld(&a[0]), ld(&a[1]), ld(&a[2])];
        let input = LaneInput {
            dx: ld3(&b.dx),
            rsq: ld(&b.rsq),
            radsum: ld(&b.radsum),
            radi: ld(&b.radi),
            radj: ld(&b.radj),
            vr: ld3(&b.vr),
            wi: ld3(&b.wi),
            wj: ld3(&b.wj),
            mass: [ld(&b.mass[0]), ld(&b.mass[1])],
            frozen: [ld(&b.frozen[0]), ld(&b.frozen[1])],
            kn: ld(&b.kn),
            damp: ld(&b.damp),
            kt: ld(&b.kt),
            xt: ld(&b.xt),
            mu: ld(&b.mu),
        };
        let mut xi = ld3(&b.xi);
        let out = contact(kind, &input, &mut xi, history_update, dt);
        let st = |a: &mut [[f64; LANE_BLOCK]; 3], v: &[Lanes; 3]| {
            for d in 0..3 {
                v[d].store(&mut a[d][c..c + LANES]);
            }
        };
        st(&mut b.xi, &xi);
        st(&mut b.force, &out.force);
        st(&mut b.torque_i, &out.torque_i);
        st(&mut b.torque_j, &out.torque_j);
    }
}

/// One vector of contacts' inputs (the fields of [`LaneBlock`]).
struct LaneInput {
    dx: [Lanes; 3],
    rsq: Lanes,
    radsum: Lanes,
    radi: Lanes,
    radj: Lanes,
    vr: [Lanes; 3],
    wi: [Lanes; 3],
    wj: [Lanes; 3],
    mass: [Lanes; 2],
    frozen: [Lanes; 2],
    kn: Lanes,
    damp: Lanes,
    kt: Lanes,
    xt: Lanes,
    mu: Lanes,
}

/// Force on i and torques on i and j of one vector of contacts.
struct LaneForces {
    force: [Lanes; 3],
    torque_i: [Lanes; 3],
    torque_j: [Lanes; 3],
}

/// The law of one vector of contacts, operation for operation that of
/// [`super::contact_geometry_step`], [`super::normal_part`], the `linear_history` and `mindlin`
/// arms of `TangentialModel::force` and [`super::ContactForces::from_normal_tangential`].
#[inline(always)]
fn contact(kind: LaneKind, c: &LaneInput, xi: &mut [Lanes; 3], history_update: bool, dt: f64) -> LaneForces {
    let zero = Lanes::splat(0.0);
    // geometry
    let reff = c.radi * c.radj / c.radsum;
    let r = c.rsq.sqrt();
    let rinv = Lanes::splat(1.0) / r;
    let delta = c.radsum - r;
    let dr = delta * reff;
    let n = scale(rinv, &c.dx);
    let vnnr = dot(&c.vr, &n);
    let vt = sub(&c.vr, &scale(vnnr, &n));
    let wr = add(&scale(c.radi, &c.wi), &scale(c.radj, &c.wj));
    let vtr = sub(&vt, &cross(&wr, &n));
    let a = if kind.contact_radius { dr.sqrt() } else { zero };
    // pair::atoms::effective_mass
    let [mi, mj] = c.mass;
    let mut meff = mi * mj / (mi + mj);
    meff = Lanes::select(c.frozen[0].ne(zero), mj, meff);
    meff = Lanes::select(c.frozen[1].ne(zero), mi, meff);

    // normal force, damping, friction bound
    let fne = match kind.normal {
        LaneNormal::Hooke => c.kn * delta,
        LaneNormal::Hertz => c.kn * a * delta,
    };
    let damp_prefactor = match kind.damping {
        LaneDamping::Velocity => c.damp,
        LaneDamping::MassVelocity => c.damp * meff,
        LaneDamping::Viscoelastic => c.damp * meff * a,
        LaneDamping::SqrtMassStiffness => {
            // damping::sqrt_mass_stiffness
            let arg = Lanes::select(delta.gt(zero), meff * fne / delta, zero);
            c.damp * Lanes::select(arg.lt(zero), zero, arg).sqrt()
        }
    };
    let fdamp = damp_prefactor.neg() * vnnr;
    let mut fn_total = fne + fdamp;
    if kind.limit_damping {
        fn_total = Lanes::select(fn_total.lt(zero), zero, fn_total);
    }
    let fncrit = fn_total.abs();

    // tangential: tangential::spring_dashpot_force::<false, false>
    let k = match kind.tangential {
        LaneTangential::LinearHistory => c.kt,
        LaneTangential::Mindlin => c.kt * a,
    };
    let damp = c.xt * damp_prefactor;
    let fscrit = fncrit * c.mu;
    if history_update {
        let rsht = dot(xi, &n);
        let projection = rsht.abs() * k;
        let rotate = projection.gt(Lanes::splat(1e-10) * fscrit);
        if any(&rotate) {
            *xi = select3(&rotate, &rotate_rescale(xi, &n), xi);
        }
        *xi = add(xi, &scale(Lanes::splat(dt), &vtr));
    }
    let fdamp_t = scale(damp.neg(), &vtr);
    let mut fs = add(&scale(k.neg(), xi), &fdamp_t);
    let magfs = len(&fs);
    let slip = magfs.gt(fscrit);
    if any(&slip) {
        let shrmag = len(xi);
        let held = shrmag.ne(zero);
        let capped = scale(fscrit * (Lanes::splat(1.0) / magfs), &fs);
        let elastic = sub(&capped, &fdamp_t);
        let xi_capped = scale(Lanes::splat(-1.0) / k, &elastic);
        let (slip_held, slip_free) = (and(&slip, &held), and(&slip, &not(&held)));
        fs = select3(&slip_held, &capped, &select3(&slip_free, &[zero; 3], &fs));
        *xi = select3(&slip_held, &xi_capped, xi);
    }

    // ContactForces::from_normal_tangential (contact_torques with levers R - delta/2)
    let half = Lanes::splat(0.5);
    let t = scale(Lanes::splat(-1.0), &cross(&n, &fs));
    let lever_i = c.radi - delta * half;
    let lever_j = c.radj - delta * half;
    LaneForces { force: add(&scale(fn_total, &n), &fs), torque_i: scale(lever_i, &t), torque_j: scale(lever_j, &t) }
}

/// vec3::rotate_rescale on lanes: v projected onto the plane normal to n, rescaled to |v|.
#[inline(always)]
fn rotate_rescale(v: &[Lanes; 3], n: &[Lanes; 3]) -> [Lanes; 3] {
    let rsht = dot(v, n);
    let shrmag = len(v);
    let projected = sub(v, &scale(rsht, n));
    let prjmag = len(&projected);
    let factor = Lanes::select(prjmag.gt(Lanes::splat(0.0)), shrmag / prjmag, Lanes::splat(0.0));
    scale(factor, &projected)
}

/// Eight f64 values with element-wise IEEE operations.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct Lanes(pub [f64; LANES]);

/// The lanes where a condition holds.
type Mask = [bool; LANES];

impl Lanes {
    #[inline(always)]
    fn splat(v: f64) -> Lanes {
        Lanes([v; LANES])
    }

    #[inline(always)]
    fn load(a: &[f64]) -> Lanes {
        let mut l = [0.0; LANES];
        l.copy_from_slice(&a[..LANES]);
        Lanes(l)
    }

    #[inline(always)]
    fn store(self, a: &mut [f64]) {
        a[..LANES].copy_from_slice(&self.0);
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Lanes {
        Lanes(self.0.map(f))
    }

    #[inline(always)]
    fn sqrt(self) -> Lanes {
        self.map(f64::sqrt)
    }

    #[inline(always)]
    fn abs(self) -> Lanes {
        self.map(f64::abs)
    }

    #[inline(always)]
    fn neg(self) -> Lanes {
        self.map(|v| -v)
    }

    #[inline(always)]
    fn cmp(self, o: Lanes, f: impl Fn(f64, f64) -> bool) -> Mask {
        let mut m = [false; LANES];
        for l in 0..LANES {
            m[l] = f(self.0[l], o.0[l]);
        }
        m
    }

    #[inline(always)]
    fn lt(self, o: Lanes) -> Mask {
        self.cmp(o, |a, b| a < b)
    }

    #[inline(always)]
    fn gt(self, o: Lanes) -> Mask {
        self.cmp(o, |a, b| a > b)
    }

    #[inline(always)]
    fn ne(self, o: Lanes) -> Mask {
        self.cmp(o, |a, b| a != b)
    }

    /// `a` where `m` holds, else `b`.
    #[inline(always)]
    fn select(m: Mask, a: Lanes, b: Lanes) -> Lanes {
        let mut r = [0.0; LANES];
        for l in 0..LANES {
            r[l] = if m[l] { a.0[l] } else { b.0[l] };
        }
        Lanes(r)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                let mut r = [0.0; LANES];
                for l in 0..LANES {
                    r[l] = self.0[l] $op o.0[l];
                }
                Lanes(r)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

#[inline(always)]
fn any(m: &Mask) -> bool {
    m.iter().any(|&b| b)
}

#[inline(always)]
fn and(a: &Mask, b: &Mask) -> Mask {
    std::array::from_fn(|l| a[l] & b[l])
}

#[inline(always)]
fn not(a: &Mask) -> Mask {
    a.map(|b| !b)
}

// vec3's operations on lanes, with its association orders.
#[inline(always)]
fn add(a: &[Lanes; 3], b: &[Lanes; 3]) -> [Lanes; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub(a: &[Lanes; 3], b: &[Lanes; 3]) -> [Lanes; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn scale(s: Lanes, a: &[Lanes; 3]) -> [Lanes; 3] {
    [s * a[0], s * a[1], s * a[2]]
}

#[inline(always)]
fn dot(a: &[Lanes; 3], b: &[Lanes; 3]) -> Lanes {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn len(a: &[Lanes; 3]) -> Lanes {
    dot(a, a).sqrt()
}

#[inline(always)]
fn cross(a: &[Lanes; 3], b: &[Lanes; 3]) -> [Lanes; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline(always)]
fn select3(m: &Mask, a: &[Lanes; 3], b: &[Lanes; 3]) -> [Lanes; 3] {
    [Lanes::select(*m, a[0], b[0]), Lanes::select(*m, a[1], b[1]), Lanes::select(*m, a[2], b[2])]
}
