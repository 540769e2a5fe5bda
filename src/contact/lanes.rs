//! The analytic law of the common contact models on [`LANES`] contacts at once: the contact
//! geometry, the normal force (hooke, hertz, hertz/material), any of the five damping models,
//! the tangential spring-dashpot of `linear_history` or `mindlin` with its Coulomb cap, and the
//! rolling (`sds`) and twisting (`marshall`, `sds`) spring-dashpot-sliders, as
//! [`super::evaluate`] computes them, for models without heat, `synchronized_verlet` or a
//! classic law ([`LaneLaw::of`] says which).
//!
//! A block holds its contacts as structure of arrays ([`LaneBlock`]: one array per component,
//! one entry per contact). The law runs on [`Lanes`], eight f64 values whose operations are
//! element-wise IEEE operations (+, -, *, /, sqrt, no fused multiply-add), which LLVM turns into
//! AVX-512 instructions in the `avx512f` copy of the loop and AVX2 ones in the `avx2` copy
//! ([`law`] picks one at run time), and into SSE2's two-wide vectors otherwise. Each lane's
//! arithmetic is the scalar law's, operation for operation and in the same order, and the
//! scalar law's branches become selections between
//! both results (a branch's result computed for every lane, kept where its condition holds,
//! with Rust's comparisons, NaN included). So every value is the scalar law's to the bit,
//! which the tests check on random contacts of every kind, sliding, rotating and not.

use super::damping::DampingModel;
use super::geometry::Separation;
use super::normal::NormalModel;
use super::rolling::RollingModel;
use super::tangential::TangentialModel;
use super::twisting::{TwistingModel, TWO_THIRDS};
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

/// The twisting resistance of a lane law: none, `marshall` (its coefficients made of the
/// tangential model's and the contact radius) or `sds` (its own).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneTwisting {
    None,
    Marshall,
    Sds,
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
    /// Rolling resistance `sds`.
    pub rolling: bool,
    pub twisting: LaneTwisting,
}

impl LaneKind {
    /// Whether the law reads the relative rotation and the rolling or twisting history.
    #[inline(always)]
    pub fn has_resistance(&self) -> bool {
        self.rolling || self.twisting != LaneTwisting::None
    }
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
    /// Rolling stiffness k_roll, damping gamma_roll and friction coefficient mu_roll (0 without
    /// rolling resistance).
    pub roll: [f64; 3],
    /// Twisting: k_t, x_gamma_t and mu of the tangential model (`marshall`), or k_twist,
    /// gamma_twist and mu_twist (`sds`); 0 without twisting resistance.
    pub twist: [f64; 3],
}

impl LaneLaw {
    /// The lane law of `model`, when its sub-models are ones the lane law computes (module
    /// docs); None otherwise (the contact-by-contact law then computes it).
    pub fn of(model: &ContactModel) -> Option<LaneLaw> {
        let g = model.geometry;
        if model.classic.is_some() || model.heat.conducts() || model.synchronized_verlet || g.contact_point_lever || g.half_step_normal {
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
        let (rolling, roll) = match model.rolling {
            RollingModel::None => (false, [0.0; 3]),
            RollingModel::Sds { k, gamma, mu } => (true, [k, gamma, mu]),
        };
        let (twisting, twist) = match model.twisting {
            TwistingModel::None => (LaneTwisting::None, [0.0; 3]),
            TwistingModel::Marshall { k_tang, xt, mu_tang } => (LaneTwisting::Marshall, [k_tang, xt, mu_tang]),
            TwistingModel::Sds { k, damp, mu } => (LaneTwisting::Sds, [k, damp, mu]),
        };
        let kind = LaneKind { normal, damping, tangential, limit_damping: model.limit_damping, contact_radius: g.contact_radius, rolling, twisting };
        Some(LaneLaw { kind, kn, damp, kt, xt, mu, roll, twist })
    }
}

/// The inputs of the lane law, one contact per entry of each `T`: a block's arrays
/// (`T` = [f64; [`LANE_BLOCK`]]) or one vector of them (`T` = [`Lanes`]).
#[derive(Clone, Debug, Default)]
pub struct LaneInputs<T> {
    /// The branch vector x_i - x_j [length] (3 components), |dx|^2, R_i + R_j, R_i, R_j.
    pub dx: [T; 3],
    pub rsq: T,
    pub radsum: T,
    pub radi: T,
    pub radj: T,
    /// v_i - v_j [length/time], omega_i and omega_j [1/time], the masses m_i and m_j [mass]
    /// and whether each is frozen (1) or not (0), of which m_eff is made as
    /// `pair::atoms::effective_mass` makes it.
    pub vr: [T; 3],
    pub wi: [T; 3],
    pub wj: [T; 3],
    pub mass: [T; 2],
    pub frozen: [T; 2],
    /// The coefficients of each contact's [`LaneLaw`].
    pub kn: T,
    pub damp: T,
    pub kt: T,
    pub xt: T,
    pub mu: T,
}

/// The rolling and twisting coefficients and histories of the contacts of a kind with the
/// resistance ([`LaneKind::has_resistance`]; apart from [`LaneInputs`], so that the other kinds
/// neither load nor pad them).
#[derive(Clone, Debug, Default)]
pub struct LaneResistance<T> {
    /// [`LaneLaw::roll`] and [`LaneLaw::twist`].
    pub roll: [T; 3],
    pub twist: [T; 3],
    /// In and out: the rolling displacement xi_r [length] and the twist angle phi [radian]
    /// (each 0 without its model).
    pub xr: [T; 3],
    pub phi: T,
}

impl<T> LaneResistance<T> {
    /// `f` of every field.
    #[inline(always)]
    fn map<U>(&self, mut f: impl FnMut(&T) -> U) -> LaneResistance<U> {
        LaneResistance { roll: self.roll.each_ref().map(&mut f), twist: self.twist.each_ref().map(&mut f), xr: self.xr.each_ref().map(&mut f), phi: f(&self.phi) }
    }

    /// Calls `f` on every field.
    fn for_each_mut(&mut self, mut f: impl FnMut(&mut T)) {
        let LaneResistance { roll, twist, xr, phi } = self;
        for a in roll.iter_mut().chain(twist).chain(xr) {
            f(a);
        }
        f(phi);
    }
}

/// What the law computes besides the forces and torques, one entry per contact, for a caller
/// that needs each contact's geometry and force parts (the learned pair style's analytic pass):
/// the fields of [`super::ContactGeometry`] that are not inputs, and those of
/// [`super::ContactForces`] that are not in [`LaneBlock`] (`fr` and `twist` 0 without the
/// resistance).
#[derive(Clone, Debug, Default)]
pub struct LaneDetail<T> {
    pub r: T,
    pub rinv: T,
    pub delta: T,
    pub reff: T,
    pub dr: T,
    pub nx: [T; 3],
    pub vnnr: T,
    pub vtr: [T; 3],
    pub contact_radius: T,
    pub meff: T,
    pub fn_total: T,
    pub ft: [T; 3],
    pub fr: [T; 3],
    pub twist: T,
}

impl<T> LaneInputs<T> {
    /// `f` of every field.
    #[inline(always)]
    fn map<U>(&self, mut f: impl FnMut(&T) -> U) -> LaneInputs<U> {
        LaneInputs {
            dx: self.dx.each_ref().map(&mut f),
            rsq: f(&self.rsq),
            radsum: f(&self.radsum),
            radi: f(&self.radi),
            radj: f(&self.radj),
            vr: self.vr.each_ref().map(&mut f),
            wi: self.wi.each_ref().map(&mut f),
            wj: self.wj.each_ref().map(&mut f),
            mass: self.mass.each_ref().map(&mut f),
            frozen: self.frozen.each_ref().map(&mut f),
            kn: f(&self.kn),
            damp: f(&self.damp),
            kt: f(&self.kt),
            xt: f(&self.xt),
            mu: f(&self.mu),
        }
    }

    /// Calls `f` on every field.
    fn for_each_mut(&mut self, mut f: impl FnMut(&mut T)) {
        let LaneInputs { dx, rsq, radsum, radi, radj, vr, wi, wj, mass, frozen, kn, damp, kt, xt, mu } = self;
        for a in dx.iter_mut().chain(vr).chain(wi).chain(wj).chain(mass).chain(frozen) {
            f(a);
        }
        for a in [rsq, radsum, radi, radj, kn, damp, kt, xt, mu] {
            f(a);
        }
    }
}

/// [`LANE_BLOCK`] contacts as structure of arrays: entry k of every array is contact k.
#[derive(Clone, Debug, Default)]
#[repr(C, align(64))]
pub struct LaneBlock {
    /// In: the law's inputs.
    pub input: LaneInputs<[f64; LANE_BLOCK]>,
    /// In and out: the tangential history xi (its three values).
    pub xi: [[f64; LANE_BLOCK]; 3],
    /// In (and out for the histories), for a kind with the resistance.
    pub resistance: LaneResistance<[f64; LANE_BLOCK]>,
    /// Out, when [`law`] is asked for it.
    pub detail: LaneDetail<[f64; LANE_BLOCK]>,
    /// Out: the force on i, the torques on i and on j.
    pub force: [[f64; LANE_BLOCK]; 3],
    pub torque_i: [[f64; LANE_BLOCK]; 3],
    pub torque_j: [[f64; LANE_BLOCK]; 3],
}

impl LaneBlock {
    /// Writes contact k's separation: x_i - x_j, its square, the radii and their sum.
    #[inline(always)]
    pub fn set_separation(&mut self, k: usize, sep: &Separation) {
        let a = &mut self.input;
        for d in 0..3 {
            a.dx[d][k] = sep.dx[d];
        }
        (a.rsq[k], a.radsum[k], a.radi[k], a.radj[k]) = (sep.rsq, sep.radsum, sep.radi, sep.radj);
    }

    /// Writes the rest of contact k's inputs: relative velocity, spins, masses and whether they
    /// are frozen, law coefficients and tangential history.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn set_motion(&mut self, k: usize, vr: &[f64; 3], wi: &[f64; 3], wj: &[f64; 3], mass: [f64; 2], frozen: [bool; 2], law: &LaneLaw, xi: &[f64]) {
        let a = &mut self.input;
        for d in 0..3 {
            a.vr[d][k] = vr[d];
            a.wi[d][k] = wi[d];
            a.wj[d][k] = wj[d];
            self.xi[d][k] = xi[d];
        }
        for s in 0..2 {
            a.mass[s][k] = mass[s];
            a.frozen[s][k] = frozen[s] as u8 as f64;
        }
        (a.kn[k], a.damp[k], a.kt[k], a.xt[k], a.mu[k]) = (law.kn, law.damp, law.kt, law.xt, law.mu);
    }

    /// Writes contact k's rolling and twisting coefficients and history (the rolling
    /// displacement `xr`, 3 values, and the twist angle `phi`; each 0 without its model), for a
    /// kind with the resistance.
    #[inline(always)]
    pub fn set_resistance(&mut self, k: usize, law: &LaneLaw, xr: [f64; 3], phi: f64) {
        let r = &mut self.resistance;
        for d in 0..3 {
            r.roll[d][k] = law.roll[d];
            r.twist[d][k] = law.twist[d];
            r.xr[d][k] = xr[d];
        }
        r.phi[k] = phi;
    }

    /// Copies contact 0's inputs into entries n.. up to the next multiple of [`LANES`], so that
    /// every lane of the last vector holds a contact (whose results are not read); the
    /// resistance's too when `resistance`.
    fn pad(&mut self, n: usize, resistance: bool) -> usize {
        let end = n.div_ceil(LANES) * LANES;
        if end == n {
            // a full block (most of them): nothing to pad
            return end;
        }
        let pad = |a: &mut [f64; LANE_BLOCK]| {
            for k in n..end {
                a[k] = a[0];
            }
        };
        self.input.for_each_mut(pad);
        self.xi.iter_mut().for_each(pad);
        if resistance {
            self.resistance.for_each_mut(pad);
        }
        end
    }
}

/// Computes the first `n` contacts of `block` (1 <= n <= [`LANE_BLOCK`]) with the sub-models
/// `kind`: their forces and torques (and with `detail` their [`LaneDetail`]), and their
/// tangential history advanced (integrated when `history_update`, over the timestep `dt`), in
/// place.
pub fn law(kind: LaneKind, block: &mut LaneBlock, n: usize, history_update: bool, dt: f64, detail: bool) {
    assert!((1..=LANE_BLOCK).contains(&n), "a lane block holds 1 to {LANE_BLOCK} contacts, not {n}");
    let end = block.pad(n, kind.has_resistance());
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            unsafe { law_avx512(kind, block, end, history_update, dt, detail) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            unsafe { law_avx2(kind, block, end, history_update, dt, detail) };
            return;
        }
    }
    law_vectors(kind, block, end, history_update, dt, detail);
}

/// [`law_vectors`] compiled for AVX2 (four f64 a vector; without it the law runs on SSE2's
/// two: 2026-12-23, this project's machines are not all AVX-512). The same IEEE operations, so
/// the same numbers.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn law_avx2(kind: LaneKind, block: &mut LaneBlock, end: usize, history_update: bool, dt: f64, detail: bool) {
    law_vectors(kind, block, end, history_update, dt, detail);
}

/// [`law_vectors`] compiled for AVX-512.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn law_avx512(kind: LaneKind, block: &mut LaneBlock, end: usize, history_update: bool, dt: f64, detail: bool) {
    law_vectors(kind, block, end, history_update, dt, detail);
}

/// The law on the vectors of entries 0..end (a multiple of [`LANES`]).
#[inline(always)]
fn law_vectors(kind: LaneKind, b: &mut LaneBlock, end: usize, history_update: bool, dt: f64, detail: bool) {
    match (kind.has_resistance(), detail) {
        (true, true) => law_loop::<true, true>(kind, b, end, history_update, dt),
        (true, false) => law_loop::<true, false>(kind, b, end, history_update, dt),
        (false, true) => law_loop::<false, true>(kind, b, end, history_update, dt),
        (false, false) => law_loop::<false, false>(kind, b, end, history_update, dt),
    }
}

/// [`law_vectors`] for a kind with the resistance (`RESIST`) or without (which then neither
/// loads nor computes it), storing the [`LaneDetail`] when `DETAIL`.
#[inline(always)]
fn law_loop<const RESIST: bool, const DETAIL: bool>(kind: LaneKind, b: &mut LaneBlock, end: usize, history_update: bool, dt: f64) {
    for c in (0..end).step_by(LANES) {
        let input = b.input.map(|a| Lanes::load(&a[c..c + LANES]));
        let mut xi = b.xi.each_ref().map(|a| Lanes::load(&a[c..c + LANES]));
        let mut res = if RESIST { b.resistance.map(|a| Lanes::load(&a[c..c + LANES])) } else { LaneResistance::default() };
        let out = contact::<RESIST>(kind, &input, &mut xi, &mut res, history_update, dt);
        let st = |a: &mut [[f64; LANE_BLOCK]; 3], v: &[Lanes; 3]| {
            for d in 0..3 {
                v[d].store(&mut a[d][c..c + LANES]);
            }
        };
        st(&mut b.xi, &xi);
        if RESIST {
            st(&mut b.resistance.xr, &res.xr);
            res.phi.store(&mut b.resistance.phi[c..c + LANES]);
        }
        st(&mut b.force, &out.force);
        st(&mut b.torque_i, &out.torque_i);
        st(&mut b.torque_j, &out.torque_j);
        if DETAIL {
            let (d, o) = (&mut b.detail, &out.detail);
            let s1 = |a: &mut [f64; LANE_BLOCK], v: Lanes| v.store(&mut a[c..c + LANES]);
            for (a, v) in [(&mut d.r, o.r), (&mut d.rinv, o.rinv), (&mut d.delta, o.delta), (&mut d.reff, o.reff), (&mut d.dr, o.dr), (&mut d.vnnr, o.vnnr)] {
                s1(a, v);
            }
            for (a, v) in [(&mut d.contact_radius, o.contact_radius), (&mut d.meff, o.meff), (&mut d.fn_total, o.fn_total), (&mut d.twist, o.twist)] {
                s1(a, v);
            }
            st(&mut d.nx, &o.nx);
            st(&mut d.vtr, &o.vtr);
            st(&mut d.ft, &o.ft);
            st(&mut d.fr, &o.fr);
        }
    }
}

/// Force on i and torques on i and j of one vector of contacts, and the rest of what the law
/// computed.
struct LaneForces {
    force: [Lanes; 3],
    torque_i: [Lanes; 3],
    torque_j: [Lanes; 3],
    detail: LaneDetail<Lanes>,
}

/// The law of one vector of contacts, operation for operation that of
/// [`super::contact_geometry_step`], [`super::normal_part`], the `linear_history` and `mindlin`
/// arms of `TangentialModel::force`, [`super::ContactForces::from_normal_tangential`] and, for a
/// kind with them, `RollingModel::force`, `TwistingModel::torque` and
/// [`super::ContactForces::with_resistance`] (`RESIST`: the kind has the resistance, whose
/// inputs and histories `res` holds; otherwise `res` is not read). `xi` is the tangential
/// history.
#[inline(always)]
fn contact<const RESIST: bool>(kind: LaneKind, c: &LaneInputs<Lanes>, xi: &mut [Lanes; 3], res: &mut LaneResistance<Lanes>, history_update: bool, dt: f64) -> LaneForces {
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
    let detail = LaneDetail { r, rinv, delta, reff, dr, nx: n, vnnr, vtr, contact_radius: a, meff, fn_total, ft: fs, fr: [zero; 3], twist: zero };
    let mut out = LaneForces { force: add(&scale(fn_total, &n), &fs), torque_i: scale(lever_i, &t), torque_j: scale(lever_j, &t), detail };
    if !RESIST {
        return out;
    }
    let relrot = sub(&c.wi, &c.wj);
    if kind.rolling {
        let fr = rolling_sds(res.roll, &relrot, &n, reff, fncrit, &mut res.xr, history_update, dt);
        // rolling::rolling_torque
        let t = scale(reff, &cross(&n, &fr));
        out.torque_i = add(&out.torque_i, &t);
        out.torque_j = sub(&out.torque_j, &t);
        out.detail.fr = fr;
    }
    if kind.twisting != LaneTwisting::None {
        let [tk, tdamp, tmu] = res.twist;
        let (k, damp, mu) = match kind.twisting {
            LaneTwisting::Marshall => (half * tk * a * a, half * (tdamp * damp_prefactor) * a * a, Lanes::splat(TWO_THIRDS) * tmu * a),
            _ => (tk, tdamp, tmu),
        };
        let m = twisting_spring_torque(k, damp, mu, dot(&relrot, &n), fncrit, &mut res.phi, history_update, dt);
        let t = scale(m, &n);
        out.torque_i = add(&out.torque_i, &t);
        out.torque_j = sub(&out.torque_j, &t);
        out.detail.twist = m;
    }
    out
}

/// `rolling::sds_rolling_force` on lanes (without synchronized_verlet's second projection): the
/// rolling pseudo-force F_r with coefficients `roll` (k_roll, gamma_roll, mu_roll), relative
/// rotation `relrot`, normal `n`, R_eff `reff` and |F_n,tot| `fncrit`; the rolling displacement
/// `xr` is written back only when `history_update`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rolling_sds(roll: [Lanes; 3], relrot: &[Lanes; 3], n: &[Lanes; 3], reff: Lanes, fncrit: Lanes, xr: &mut [Lanes; 3], history_update: bool, dt: f64) -> [Lanes; 3] {
    let zero = Lanes::splat(0.0);
    let [k, gamma, mu] = roll;
    let frcrit = mu * fncrit;
    let vrl = scale(reff, &cross(relrot, n));
    let mut x = *xr;
    if history_update {
        let rotate = (dot(&x, n).abs() * k).gt(Lanes::splat(1e-10) * frcrit);
        if any(&rotate) {
            x = select3(&rotate, &rotate_rescale(&x, n), &x);
        }
        x = add(&x, &scale(Lanes::splat(dt), &vrl));
    }
    let mut fr = add(&scale(k.neg(), &x), &scale(gamma.neg(), &vrl));
    let magfr = len(&fr);
    let slip = magfr.gt(frcrit);
    if any(&slip) {
        let held = len(&x).ne(zero);
        let (k_inv, magfr_inv) = (Lanes::splat(1.0) / k, Lanes::splat(1.0) / magfr);
        let x_capped = add(&scale(frcrit.neg() * k_inv * magfr_inv, &fr), &scale(gamma.neg() * k_inv, &vrl));
        let fr_capped = scale(frcrit * magfr_inv, &fr);
        let (slip_held, slip_free) = (and(&slip, &held), and(&slip, &not(&held)));
        x = select3(&slip_held, &x_capped, &x);
        fr = select3(&slip_held, &fr_capped, &select3(&slip_free, &[zero; 3], &fr));
    }
    if history_update {
        *xr = x;
    }
    fr
}

/// `twisting::twisting_spring_torque` on lanes: the twisting torque M_t of stiffness `k`,
/// damping `damp`, friction coefficient `mu`, twist rate `magtwist` and |F_n,tot| `fncrit`,
/// advancing the twist angle `phi` (and resetting it onto the cap, with or without a history
/// update).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn twisting_spring_torque(k: Lanes, damp: Lanes, mu: Lanes, magtwist: Lanes, fncrit: Lanes, phi: &mut Lanes, history_update: bool, dt: f64) -> Lanes {
    let (zero, one) = (Lanes::splat(0.0), Lanes::splat(1.0));
    if history_update {
        *phi = *phi + magtwist * Lanes::splat(dt);
    }
    let mut torque = k.neg() * *phi - damp * magtwist;
    let sign = Lanes::select(magtwist.gt(zero), one, zero) - Lanes::select(magtwist.lt(zero), one, zero);
    let mtcrit = mu * fncrit;
    let cap = torque.abs().gt(mtcrit);
    if any(&cap) {
        *phi = Lanes::select(cap, (mtcrit * sign - damp * magtwist) / k, *phi);
        torque = Lanes::select(cap, mtcrit.neg() * sign, torque);
    }
    torque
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
#[derive(Clone, Copy, Debug, Default)]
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
