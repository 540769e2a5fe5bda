//! Linearly implicit contact forces (`pair_style gnn ... implicit yes`): time steps above the
//! explicit limit of the contacts, for quasi-static loading.
//!
//! An explicit contact force under LAMMPS's velocity Verlet (`fix nve/sphere`) is stable only
//! for omega dt < 2, omega the highest contact frequency. A force that is local to one contact
//! and one step cannot do better (README, "Coarse-step models"). This module makes the update
//! non-local: after the force loop (analytic or learned) it solves, over the whole contact
//! network, the backward-Euler step of the linearised contact laws, and adds to each contact the
//! force change that step predicts, so that LAMMPS's ordinary update of the next step lands
//! where the implicit one would.
//!
//! With the velocities v at the force call (LAMMPS's half-step velocities), the forces F of the
//! loop, the mass matrix M (m, and 0.4 m R^2 for rotation, as fix nve/sphere), and per contact
//! its tangent stiffness K_c and damping C_c, the velocity change Δv of the coming step solves
//!
//! ```text
//!   (M + dt C + dt^2 K) Δv = dt F - dt^2 K v                                   (1)
//! ```
//!
//! (backward Euler, F(x + dt (v + Δv), v + Δv) linearised at (x, v); Hairer & Wanner,
//! Solving ODEs II, IV.7, linearly implicit Euler). `implicit_damping` gamma in [0, 1] scales
//! its term dt^2 K v (1': gamma = 1 is (1), the default): that term is a stiffness-proportional
//! damping of coefficient gamma dt K, which damps the stiff modes but also every resolved mode
//! at a rate of about gamma omega^2 dt. Each contact's force becomes
//!
//! ```text
//!   f_c' = f_c - dt K_c B_c (gamma v + Δv) - C_c B_c Δv                         (2)
//! ```
//!
//! with B_c the relative motion at its contact point, so that M Δv / dt = sum_c B_c^T f_c'
//! exactly: LAMMPS's kick dt F'/m gives Δv. The force stays one per contact (+f on i, -f on j),
//! so momentum is conserved by construction. The virial is that of the loop's forces f_c, the
//! stress of the configuration at this step, as pair granular's: f_c' is the force of the state
//! the step goes to, and its virial would lead the printed strain by one step (at 10 T_R that
//! is a strain of 2.6e-4 per step in the README's compressions, a few percent of the stress at
//! their start; the changes were in the virial before, 2026-12-17).
//!
//! For a mode of frequency omega and damping rate c the scheme under velocity Verlet has, with
//! D = 1 + c dt + omega^2 dt^2, the transfer matrix [[1, 1], [-a, 1 - a - b]] on (x, dt v) with
//! a = omega^2 dt^2 / D and b = (c + gamma omega^2 dt) dt / D: stable for every omega and dt
//! (a + 2 b < 4), and with gamma = 1 its stiff modes are damped (b -> 1), not
//! just bounded; with gamma = 0 they are not damped (b -> 0), and a nonlinear run can then
//! blow up (measured: stable at 3 T_R, not at 10 T_R; README).
//!
//! `implicit_filter` W > 0 keeps the damping of the stiff modes and spares the resolved ones:
//! the damping term acts on y instead of v,
//!
//! ```text
//!   (W^2 M + dt^2 K) y = dt^2 K v,    (M + dt C + dt^2 K) Δv = dt F - gamma dt^2 K y     (3)
//! ```
//!
//! that is, on each mode of M^-1 K, v times phi = s / (W^2 + s), s = (omega dt)^2 (the modal
//! analysis above takes C diagonal in those modes). In the transfer matrix above b becomes (c + gamma phi omega^2 dt) dt / D: still
//! stable for every mode (phi <= 1), the stiff modes still damped (phi -> 1), and the
//! numerical damping of a resolved mode falls from about s to s^2 / W^2 per step (a frequency
//! filter, as the generalized-alpha methods of structural dynamics damp the high modes and
//! spare the low ones; Chung & Hulbert 1993). The forces (2) take y in place of v. The first
//! system is solved as (1), by conjugate gradients to `implicit_tol`; an inexact y only moves
//! the damping, since (1) and (2) take the same y.
//!
//! K_c and C_c come from the analytic model of the contact's type pair (also under a learned
//! model, whose forces approximate it): normal dF_n/d delta (k_n for hooke, 1.5 k a for hertz,
//! hertz/material and dmt) and eta_n; tangential k_t (k_t a for the mindlin models) and x_gamma_t
//! eta_n. Lever arms are R - delta/2, as pair granular's torques. A contact sliding at its
//! Coulomb bound (|F_t| >= 0.99 mu F_n,crit) has no tangential stiffness: its tangential force
//! does not follow the tangential displacement. Left explicit, its friction is the one part of
//! the step with no implicit counterpart, and at large dt it pumps energy into the packing's
//! rattlers and sliding contacts (README: without it `implicit_filter 10` lost atoms at 6 to 10
//! T_R; the kinetic energy before the blow-up sat in particles with no or few contacts, spinning
//! and colliding). `implicit_friction` c (> 0, the default 0.03) gives it the tangential damping
//!
//! ```text
//!   eta_t = min(mu F_n,crit / |v_t|, c dt k_t)                                   (4)
//! ```
//!
//! (|v_t| the slip speed at the contact point at the force call, k_t the stiffness it would have
//! sticking): Coulomb's force as a viscosity, the secant of the friction law at the current slip,
//! so that the step's friction cannot reverse the slip it opposes; capped at c times the damping
//! dt k_t of the sticking contact, which keeps the system's conditioning (uncapped, the CG took
//! twice the iterations). It is a damping (C stays positive semi-definite, the step's linear
//! stability is unchanged), and the force change (2) of the contact is -eta_t B_c Δv along its
//! tangent plane. With c = 0 a sliding contact keeps eta_t = 0 (the step before this term).
//! System (1) is symmetric positive definite; it is solved by conjugate gradients with the
//! diagonal as preconditioner, to a relative residual `implicit_tol` (default 0.1) in the
//! preconditioned norm. An inexact Δv is an inexact Newton step of the quasi-static problem,
//! which the next steps correct; but the forces (2) of an inexact Δv would give LAMMPS's kick
//! Δv + M^-1 r (r the residual of (1)), and M^-1 magnifies the residual of a stiff direction by
//! (omega dt)^2 against the diagonal's: at a loose tolerance the run blew up (5 T_R,
//! `implicit_tol` 0.01). So each free atom also takes the force -r/dt, plus its mass-weighted
//! share of the sum of those (momentum stays conserved): the kick then gives Δv itself, and a
//! compression runs at `implicit_tol` 0.3 (measured at 3 to 20 T_R). A violent scene needs a
//! tighter solve: an inexact Δv is the step of the linearised laws only in the Krylov space
//! reached, and contacts that open and close within the step are not in it (README: a closed box
//! of fast particles at 10 T_R lost atoms at 0.2, not at 0.1). These residual forces are not
//! contact forces and are not in the virial.
//!
//! On one rank the unknowns have a row per owned atom: every ghost is a periodic image, and its
//! parts go to its owner's row (the owner map of the atom IDs). On several ranks they have a row
//! per atom, owned and ghost, a ghost's row mirroring its owner's through LAMMPS's forward and
//! reverse communication, and the dot products are summed over the ranks: the solve spans the
//! whole contact network, and every rank count gives the same step (`tests/lammps_implicit.rs`:
//! 1 and 2 ranks, newton on and off). With newton on, a contact is listed once and acts on both
//! rows; with newton off, a contact with a ghost is listed by both owners, each acting on its
//! own atom.
//!
//! Limits, refused where they apply: no rigid bodies, no rolling, twisting, classic or jkr
//! models. Every atom is taken as integrated by fix nve/sphere (solid spheres); atoms of the
//! `fix freeze` group do not move. Forces that other styles and fixes add after the pair style
//! (walls, gravity) stay explicit.

use super::accumulate::accumulate;
use super::atoms::{effective_mass, neighbor_entry, AtomArrays, ForceCall, StepOutputs, StepSettings};
use super::table::TypePairTable;
use crate::contact::normal::NormalModel;
use crate::contact::spec::Slot;
use crate::contact::tangential::TangentialModel;
use crate::contact::vec3::*;
use crate::contact::{rolling::RollingModel, twisting::TwistingModel, ContactForces, ContactModel};
use crate::error::{GnnError, Result};
use crate::history::ContactHistory;
use crate::model::network::NodeExchange;

/// Moment of inertia of a solid sphere over m R^2 (fix nve/sphere).
pub const INERTIA: f64 = 0.4;

/// The default c of (4) (`implicit_friction`): of 0.01, 0.03 and 0.1 the smallest with which
/// the README's size-ratio-2 compression stayed stable at 10 T_R with `implicit_filter 10`
/// (0.01 was not; the larger c, the stiffer the sliding and the more iterations).
pub const DEFAULT_FRICTION: f64 = 0.03;

/// The settings of the implicit step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImplicitSettings {
    /// Relative residual of the solve, in the preconditioned norm.
    pub tol: f64,
    /// Iterations at most; a solve that stops there keeps its last iterate (counted).
    pub max_iter: usize,
    /// gamma of (1') in [0, 1]: 1 is backward Euler (the default), 0 removes the numerical
    /// damping of the resolved modes and the damping of the stiff ones with it.
    pub damping: f64,
    /// W of (3) (`implicit_filter`, >= 0): the damping term acts on the modes above omega dt = W
    /// and spares those below; 0 applies it to every mode, as (1').
    pub filter: f64,
    /// c of (4) (`implicit_friction`, >= 0): a sliding contact enters the solve with the
    /// tangential damping min(mu |F_n| / |v_t|, c dt k_t); 0 leaves its friction explicit.
    pub friction: f64,
}

impl Default for ImplicitSettings {
    fn default() -> Self {
        ImplicitSettings { tol: 0.1, max_iter: 1000, damping: 1.0, filter: 0.0, friction: DEFAULT_FRICTION }
    }
}

/// Counts of one implicit step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImplicitStats {
    /// Contacts in the solve.
    pub links: u64,
    /// Conjugate-gradient iterations, of both solves with `implicit_filter`.
    pub iterations: u64,
    /// Relative residual reached.
    pub residual: f64,
    /// Whether it reached the tolerance within the iterations allowed.
    pub converged: bool,
}

/// Why a model cannot be stepped implicitly, or None when it can.
pub fn unsupported(model: &ContactModel) -> Option<&'static str> {
    if model.classic.is_some() {
        return Some("a classic model");
    }
    if matches!(model.normal, NormalModel::Jkr { .. }) {
        return Some("the jkr normal model");
    }
    if model.rolling != RollingModel::None {
        return Some("a rolling model");
    }
    if model.twisting != TwistingModel::None {
        return Some("a twisting model");
    }
    None
}

/// Refuses a table with a type pair that [`unsupported`] names.
pub fn check_table(table: &TypePairTable) -> Result<()> {
    let n = table.ntypes();
    for i in 1..=n {
        for j in i..=n {
            if let Some(why) = table.model(i, j).and_then(unsupported) {
                return Err(GnnError::Coeff(format!(
                    "implicit yes: types {i} {j} have {why}; the implicit step supports hooke, hertz, hertz/material and dmt with any \
                     damping and tangential model, without rolling or twisting"
                )));
            }
        }
    }
    Ok(())
}

/// Unknowns of one atom: velocity change (3) and angular velocity change (3).
type Dof = [f64; 6];

/// One contact as the solve sees it.
#[derive(Clone, Copy, Debug)]
struct Link {
    /// Atom indices of i (owned) and j (owned or ghost).
    ai: u32,
    aj: u32,
    /// Their rows of the unknowns: on one rank their owned atoms, on several their atom indices
    /// (a ghost's row mirrors its owner's, [`Rows`]).
    ri: u32,
    rj: u32,
    /// Whether this listing acts on j's row too: with newton on (each contact listed once, a
    /// ghost's row summed into its owner's) or when j is owned; with newton off a contact with a
    /// ghost is listed by both owners, each for its own atom.
    both: bool,
    /// Unit normal from j to i, and the levers R - delta/2.
    n: Vec3,
    li: f64,
    lj: f64,
    /// Coefficients of (1): dt^2 k + dt eta, normal and tangential [mass].
    an: f64,
    at: f64,
    /// dt k [mass/time] and eta [mass/time], normal and tangential, for (2).
    kn: f64,
    kt: f64,
    en: f64,
    et: f64,
}

impl Link {
    /// B q: the relative motion at the contact point of i against j for atom motions `qi`, `qj`
    /// (translation, rotation): u_i - u_j - (l_i theta_i + l_j theta_j) x n.
    #[inline(always)]
    fn relative(&self, qi: &Dof, qj: &Dof) -> Vec3 {
        contact_point_motion(&self.n, self.li, self.lj, qi, qj)
    }

    /// c_n (u . n) n + c_t (u - (u . n) n).
    #[inline(always)]
    fn split(&self, u: &Vec3, cn: f64, ct: f64) -> Vec3 {
        let un = dot3(u, &self.n);
        let s = (cn - ct) * un;
        [ct * u[0] + s * self.n[0], ct * u[1] + s * self.n[1], ct * u[2] + s * self.n[2]]
    }

    /// Adds B^T f (f on i at its contact point, -f on j) times `sign` to `q` (j's row when
    /// [`Link::both`]), without bounds checks.
    ///
    /// # Safety
    /// `ri` and `rj` below `q.len()` (checked for every link in [`apply`]).
    #[inline(always)]
    unsafe fn spread(&self, f: &Vec3, sign: f64, q: &mut [Dof]) {
        let t = cross3(&self.n, f);
        let qi = q.get_unchecked_mut(self.ri as usize);
        for k in 0..3 {
            qi[k] += sign * f[k];
            qi[3 + k] -= sign * self.li * t[k];
        }
        if self.both {
            let qj = q.get_unchecked_mut(self.rj as usize);
            for k in 0..3 {
                qj[k] -= sign * f[k];
                qj[3 + k] -= sign * self.lj * t[k];
            }
        }
    }
}

/// The relative motion at the contact point of i against j for atom motions `qi`, `qj`
/// (translation, rotation), unit normal `n` from j to i and levers `li`, `lj`:
/// u_i - u_j - (l_i theta_i + l_j theta_j) x n ([`Link::relative`]).
#[inline(always)]
fn contact_point_motion(n: &Vec3, li: f64, lj: f64, qi: &Dof, qj: &Dof) -> Vec3 {
    let w = [li * qi[3] + lj * qj[3], li * qi[4] + lj * qj[4], li * qi[5] + lj * qj[5]];
    let t = cross3(&w, n);
    [qi[0] - qj[0] - t[0], qi[1] - qj[1] - t[1], qi[2] - qj[2] - t[2]]
}

/// Atom `a`'s velocity and angular velocity as unknowns of the step.
#[inline(always)]
fn atom_motion(atoms: &AtomArrays, a: usize) -> Dof {
    let (v, w) = (atoms.v[a], atoms.omega[a]);
    [v[0], v[1], v[2], w[0], w[1], w[2]]
}

/// What the implicit step keeps between force calls (sized once, reused).
#[derive(Default)]
pub struct ImplicitScratch {
    /// Neighbour build and atom count the owner map was made for.
    owners_for: Option<(i64, usize)>,
    /// On one rank: the owned atom of every atom (itself for owned atoms, the periodic original
    /// for ghosts).
    owner: Vec<u32>,
    by_tag: Vec<u32>,
    links: Vec<Link>,
    /// Per row: mass and moment of inertia, 0 for a frozen atom and a ghost.
    mass: Vec<[f64; 2]>,
    /// Rows of the unknowns: the owned atoms' on one rank, every atom's on several (a ghost's
    /// mirroring its owner's).
    b: Vec<Dof>,
    x: Vec<Dof>,
    p: Vec<Dof>,
    q: Vec<Dof>,
    /// Rows of the owned atoms.
    r: Vec<Dof>,
    z: Vec<Dof>,
    /// y of (3), the motion the filtered damping acts on (rows).
    y: Vec<Dof>,
    /// Inverse of the diagonal of the system being solved, 0 for a frozen atom.
    dinv: Vec<Dof>,
}

fn zeroed(v: &mut Vec<Dof>, n: usize) {
    v.clear();
    v.resize(n, [0.0; 6]);
}

/// How the rows of ghost atoms follow their owners: on one rank there are none (every ghost is
/// a periodic image, whose parts go to its owner's row), on several the plugin's communication
/// moves them (LAMMPS's forward and reverse communication, and a sum over the ranks).
enum Rows<'a> {
    /// One rank: the rows are those of the owned atoms (a ghost's parts go to its owner's row).
    Local,
    Ranks(&'a dyn NodeExchange),
}

impl Rows<'_> {
    /// Copies each owned atom's row to its ghosts.
    #[inline(always)]
    fn forward(&self, v: &mut [Dof]) {
        if let Rows::Ranks(x) = self {
            x.forward(v.as_flattened_mut(), 6);
        }
    }

    /// Adds each ghost's row into its owner's (the ghosts' rows are left as they are).
    #[inline(always)]
    fn reverse_sum(&self, v: &mut [Dof]) {
        if let Rows::Ranks(x) = self {
            x.reverse_sum(v.as_flattened_mut(), 6);
        }
    }

    /// Sums `values` over the ranks.
    #[inline(always)]
    fn sum(&self, values: &mut [f64]) {
        if let Rows::Ranks(x) = self {
            x.sum_over_ranks(values);
        }
    }

    /// The dot product of the owned rows, over all ranks.
    #[inline(always)]
    fn dot(&self, a: &[Dof], b: &[Dof]) -> f64 {
        // one partial sum per component (independent chains, in registers)
        let mut lanes = [0.0; 6];
        for (x, y) in a.iter().zip(b) {
            for k in 0..6 {
                lanes[k] += x[k] * y[k];
            }
        }
        let mut d = [lanes.iter().sum::<f64>()];
        self.sum(&mut d);
        d[0]
    }
}

impl ImplicitScratch {
    /// The owner of every atom from the atom IDs (one rank: every ghost is an image of an owned
    /// atom), made once per neighbour-list build.
    fn owners(&mut self, atoms: &AtomArrays, build: i64) -> Result<()> {
        let nall = atoms.x.len();
        if self.owners_for == Some((build, nall)) {
            return Ok(());
        }
        let n = atoms.nlocal;
        let max_tag = atoms.tag.iter().copied().max().unwrap_or(0).max(0) as usize;
        self.by_tag.clear();
        self.by_tag.resize(max_tag + 1, u32::MAX);
        for (a, &t) in atoms.tag[..n].iter().enumerate() {
            if t < 0 {
                return Err(GnnError::State(format!("implicit yes: atom {a} has the negative atom ID {t}")));
            }
            self.by_tag[t as usize] = a as u32;
        }
        self.owner.clear();
        for &t in atoms.tag {
            let o = if t >= 0 { self.by_tag[t as usize] } else { u32::MAX };
            if o == u32::MAX {
                return Err(GnnError::State(format!("implicit yes: ghost atom ID {t} is not a periodic image of an atom of this rank")));
            }
            self.owner.push(o);
        }
        self.owners_for = Some((build, nall));
        Ok(())
    }

    /// The contacts of the list with their coefficients: every listing (see [`Link::both`]).
    ///
    /// # Safety
    /// As [`super::compute_analytic`].
    #[inline(always)]
    unsafe fn gather(&mut self, table: &TypePairTable, history: &ContactHistory, call: &ForceCall, owner: Option<&[u32]>, friction: f64) {
        let ForceCall { atoms, list, step } = call;
        let (dt, hlen, nall) = (step.dt, history.len_per_contact(), atoms.x.len());
        self.links.clear();
        for (ii, &i) in list.ilist.iter().enumerate() {
            let i = i as usize;
            assert!(i < nall, "list atom {i} beyond nall {nall}");
            let row = history.row(ii);
            for (jj, &jraw) in list.neighbors(i).iter().enumerate() {
                let (j, w) = neighbor_entry(jraw, &step.special_lj);
                if w == 0.0 {
                    continue;
                }
                assert!(j < nall, "neighbour index {j} beyond nall {nall}");
                let Some(model) = table.model(atoms.type_[i] as usize, atoms.type_[j] as usize) else { continue };
                let dx = sub3(&atoms.x[i], &atoms.x[j]);
                let (ri, rj) = (atoms.radius[i], atoms.radius[j]);
                let rsq = lensq3(&dx);
                if rsq >= (ri + rj) * (ri + rj) {
                    continue;
                }
                let r = rsq.sqrt();
                let n = scale3(1.0 / r, &dx);
                let delta = ri + rj - r;
                let reff = ri * rj / (ri + rj);
                let a = (delta * reff).sqrt();
                let meff = effective_mass(atoms, i, j);
                let fne = model.normal.force(delta, a, reff);
                let kn = match model.normal {
                    NormalModel::Hooke { k, .. } => k,
                    NormalModel::Hertz { k, .. } | NormalModel::HertzMaterial { k, .. } | NormalModel::Dmt { k, .. } => 1.5 * k * a,
                    NormalModel::Jkr { .. } => unreachable!("refused by check_table"),
                };
                let eta_n = model.damping.prefactor(meff, a, fne, delta);
                let vn = dot3(&sub3(&atoms.v[i], &atoms.v[j]), &n);
                let fn_total = if model.limit_damping { (fne - eta_n * vn).max(0.0) } else { fne - eta_n * vn };
                let t = &model.tangential;
                let (mut kt, mut eta_t) = (match *t {
                    TangentialModel::LinearNoHistory { .. } => 0.0,
                    TangentialModel::LinearHistory { k, .. } => k,
                    _ => t.stiffness() * a,
                }, t.damping_ratio() * eta_n);
                // a contact at its Coulomb bound slides: its tangential force does not follow
                // the tangential displacement
                let bound = t.mu() * model.normal.critical_force(fne, fn_total, reff);
                let elastic = if hlen == 0 || kt == 0.0 {
                    0.0
                } else {
                    let xi = model.slot_history_ref(Slot::Tangential, &row[jj * hlen..(jj + 1) * hlen]);
                    let s = len3(&[xi[0], xi[1], xi[2]]);
                    if matches!(t, TangentialModel::MindlinForce { .. } | TangentialModel::MindlinRescaleForce { .. }) { s } else { kt * s }
                };
                let lever = |rad: f64| rad - 0.5 * delta;
                if elastic >= 0.99 * bound {
                    // (4): its friction as the viscosity mu |F_n| / |v_t|, capped at c dt k_t
                    let u = contact_point_motion(&n, lever(ri), lever(rj), &atom_motion(atoms, i), &atom_motion(atoms, j));
                    let slip = len3(&sub3(&u, &scale3(dot3(&u, &n), &n)));
                    eta_t = if slip > 0.0 { (bound / slip).min(friction * dt * kt) } else { 0.0 };
                    kt = 0.0;
                }
                self.links.push(Link {
                    ai: i as u32,
                    aj: j as u32,
                    ri: owner.map_or(i as u32, |o| o[i]),
                    rj: owner.map_or(j as u32, |o| o[j]),
                    both: step.newton_pair || j < atoms.nlocal,
                    n,
                    li: lever(ri),
                    lj: lever(rj),
                    an: w * (dt * dt * kn + dt * eta_n),
                    at: w * (dt * dt * kt + dt * eta_t),
                    kn: w * dt * kn,
                    kt: w * dt * kt,
                    en: w * eta_n,
                    et: w * eta_t,
                });
            }
        }
    }

    /// q = A p on the owned rows, A the matrix of `system` (p's ghost rows first take their
    /// owners'; a ghost's row of q starts at 0 through its zero mass; the rows of frozen atoms
    /// are not read: their p stays 0).
    #[inline(always)]
    fn apply_matrix(&mut self, rows: &Rows, sum_ghosts: bool, system: System) {
        rows.forward(&mut self.p);
        let (p, q) = (&self.p, &mut self.q);
        for ((qa, pa), m) in q.iter_mut().zip(p).zip(&self.mass) {
            let m = system.mass(m);
            *qa = [m[0] * pa[0], m[0] * pa[1], m[0] * pa[2], m[1] * pa[3], m[1] * pa[4], m[1] * pa[5]];
        }
        for l in &self.links {
            // SAFETY: every row index is below the number of rows (checked in `apply`)
            let (pi, pj) = unsafe { (p.get_unchecked(l.ri as usize), p.get_unchecked(l.rj as usize)) };
            let u = l.relative(pi, pj);
            let (cn, ct) = system.coefficients(l);
            let f = l.split(&u, cn, ct);
            unsafe { l.spread(&f, 1.0, q) };
        }
        if sum_ghosts {
            rows.reverse_sum(q);
        }
    }

    /// The inverse of the diagonal of `system`'s matrix into `dinv` (0 for a frozen atom and a
    /// ghost's row), over `nrows` rows.
    #[inline(always)]
    fn diagonal(&mut self, rows: &Rows, sum_ghosts: bool, system: System, nrows: usize) {
        zeroed(&mut self.dinv, nrows);
        for (d, m) in self.dinv.iter_mut().zip(&self.mass) {
            let m = system.mass(m);
            *d = [m[0], m[0], m[0], m[1], m[1], m[1]];
        }
        for l in &self.links {
            let (cn, ct) = system.coefficients(l);
            for k in 0..3 {
                let nk = l.n[k] * l.n[k];
                let trans = cn * nk + ct * (1.0 - nk);
                let rot = ct * (1.0 - nk);
                self.dinv[l.ri as usize][k] += trans;
                self.dinv[l.ri as usize][3 + k] += l.li * l.li * rot;
                if l.both {
                    self.dinv[l.rj as usize][k] += trans;
                    self.dinv[l.rj as usize][3 + k] += l.lj * l.lj * rot;
                }
            }
        }
        if sum_ghosts {
            rows.reverse_sum(&mut self.dinv);
        }
        for (d, m) in self.dinv.iter_mut().zip(&self.mass) {
            for k in 0..6 {
                // a frozen atom (mass 0 marks it, and a ghost's row) keeps its velocity
                d[k] = if m[0] > 0.0 && d[k] > 0.0 { 1.0 / d[k] } else { 0.0 };
            }
        }
    }

    /// Adds B^T (c B u) over the links to `b` times `sign`, u the motion `motion` gives a link
    /// and c its coefficients (normal, tangential) from `coefficients`; then sums the ghosts'
    /// rows into their owners' when `sum_ghosts`.
    #[inline(always)]
    fn add_link_forces(&mut self, rows: &Rows, sum_ghosts: bool, sign: f64, motion: impl Fn(&Link) -> Vec3, coefficients: impl Fn(&Link) -> (f64, f64)) {
        for l in &self.links {
            let u = motion(l);
            let (cn, ct) = coefficients(l);
            // SAFETY: the rows are checked in `apply`
            unsafe { l.spread(&l.split(&u, cn, ct), sign, &mut self.b) };
        }
        if sum_ghosts {
            rows.reverse_sum(&mut self.b);
        }
    }

    /// Solves A x = b for `system`'s A by conjugate gradients with the diagonal (`dinv`, made
    /// by [`Self::diagonal`]) as preconditioner, from x = 0, over the `n` owned rows of
    /// `nrows`, to the relative residual `settings.tol` in the preconditioned norm; `r` is left
    /// holding the residual b - A x. The rows of frozen atoms of b are zeroed first.
    #[inline(always)]
    fn solve(&mut self, rows: &Rows, sum_ghosts: bool, system: System, n: usize, nrows: usize, settings: &ImplicitSettings) -> ImplicitStats {
        for (b, d) in self.b.iter_mut().zip(&self.dinv).take(n) {
            for k in 0..6 {
                if d[k] == 0.0 {
                    b[k] = 0.0;
                }
            }
        }
        zeroed(&mut self.x, nrows);
        zeroed(&mut self.p, nrows);
        zeroed(&mut self.q, nrows);
        self.r.clear();
        self.r.extend_from_slice(&self.b[..n]);
        zeroed(&mut self.z, n);
        for ((z, r), d) in self.z.iter_mut().zip(&self.r).zip(&self.dinv) {
            for k in 0..6 {
                z[k] = d[k] * r[k];
            }
        }
        self.p[..n].copy_from_slice(&self.z);
        let mut rz = rows.dot(&self.r, &self.z);
        let rz0 = rz;
        let mut stats = ImplicitStats { links: self.links.len() as u64, converged: true, ..Default::default() };
        let goal = settings.tol * settings.tol * rz0;
        while rz > goal && rz0 > 0.0 {
            if stats.iterations as usize >= settings.max_iter {
                stats.converged = false;
                break;
            }
            self.apply_matrix(rows, sum_ghosts, system);
            let pq = rows.dot(&self.p[..n], &self.q[..n]);
            if !(pq > 0.0) {
                break;
            }
            let alpha = rz / pq;
            // one partial sum per component (independent chains, in registers)
            let mut lanes = [0.0; 6];
            for (((x, r), z), (p, (q, d))) in self.x.iter_mut().zip(&mut self.r).zip(&mut self.z).zip(self.p.iter().zip(self.q.iter().zip(&self.dinv))) {
                for k in 0..6 {
                    x[k] += alpha * p[k];
                    r[k] -= alpha * q[k];
                    z[k] = d[k] * r[k];
                    lanes[k] += r[k] * z[k];
                }
            }
            let mut rz_new = [lanes.iter().sum::<f64>()];
            rows.sum(&mut rz_new);
            let beta = rz_new[0] / rz;
            rz = rz_new[0];
            for (p, z) in self.p.iter_mut().zip(&self.z) {
                for k in 0..6 {
                    p[k] = z[k] + beta * p[k];
                }
            }
            stats.iterations += 1;
        }
        stats.residual = if rz0 > 0.0 { (rz.max(0.0) / rz0).sqrt() } else { 0.0 };
        stats
    }
}

/// The two symmetric positive definite systems of the step.
#[derive(Clone, Copy, Debug)]
enum System {
    /// (1): M + dt C + dt^2 K.
    Step,
    /// (3): W^2 M + dt^2 K, with `s0` = W^2 and the timestep `dt`.
    Filter { s0: f64, dt: f64 },
}

impl System {
    /// The mass and moment of inertia of a row in the matrix.
    #[inline(always)]
    fn mass(self, m: &[f64; 2]) -> [f64; 2] {
        match self {
            System::Step => *m,
            System::Filter { s0, .. } => [s0 * m[0], s0 * m[1]],
        }
    }

    /// A link's coefficients in the matrix, normal and tangential.
    #[inline(always)]
    fn coefficients(self, l: &Link) -> (f64, f64) {
        match self {
            System::Step => (l.an, l.at),
            System::Filter { dt, .. } => (dt * l.kn, dt * l.kt),
        }
    }
}

crate::wide::wide_dispatch! {
    /// Adds to `out` the force changes (2) of the implicit step of this force call (after the force
    /// loop has accumulated the forces F of (1) into it). `exchange`: the plugin's communication on
    /// several MPI ranks (None on one rank).
    ///
    /// # Safety
    /// As [`super::compute_analytic`]; `history` is synced with the list of `call`.
    ///
    /// Compiled for AVX-512 and AVX2 as well as baseline x86-64 and picked at run time (the gather,
    /// the conjugate-gradient solve and the matrix products inlined into each): the same values,
    /// since Rust reorders no floating-point sum and fuses no multiply-add on its own, and IEEE
    /// operations are the same at every vector width.
    pub unsafe fn apply / apply_avx512 / apply_avx2 => apply_any (table: &TypePairTable, history: &ContactHistory, call: &ForceCall, out: &mut StepOutputs, s: &mut ImplicitScratch, settings: &ImplicitSettings, exchange: Option<&dyn NodeExchange>) -> Result<ImplicitStats>
}

#[inline(always)]
unsafe fn apply_any(table: &TypePairTable, history: &ContactHistory, call: &ForceCall, out: &mut StepOutputs, s: &mut ImplicitScratch, settings: &ImplicitSettings, exchange: Option<&dyn NodeExchange>) -> Result<ImplicitStats> {
    let atoms = &call.atoms;
    let step = &call.step;
    let (dt, n, nall, gamma) = (step.dt, atoms.nlocal, atoms.x.len(), settings.damping);
    if atoms.mass_rigid.is_some() {
        return Err(GnnError::State("implicit yes does not support rigid bodies".into()));
    }
    let rows = match exchange {
        Some(x) => Rows::Ranks(x),
        None => Rows::Local,
    };
    // rows: the owned atoms' on one rank, every atom's on several; with newton on a ghost's row
    // there holds its part of a contact listed once, summed into its owner's
    let (nrows, sum_ghosts) = match rows {
        Rows::Local => {
            s.owners(atoms, call.list.build)?;
            let owner = std::mem::take(&mut s.owner);
            s.gather(table, history, call, Some(&owner), settings.friction);
            s.owner = owner;
            (n, false)
        }
        Rows::Ranks(_) => {
            s.gather(table, history, call, None, settings.friction);
            (nall, step.newton_pair)
        }
    };
    assert!(s.links.iter().all(|l| (l.ri as usize) < nrows && (l.rj as usize) < nrows && (l.ai as usize) < nall && (l.aj as usize) < nall), "a row beyond the atoms");

    s.mass.clear();
    for a in 0..nrows {
        let frozen = a >= n || atoms.mask[a] & atoms.freeze_groupbit != 0;
        let m = atoms.rmass[a];
        s.mass.push(if frozen { [0.0; 2] } else { [m, INERTIA * m * atoms.radius[a] * atoms.radius[a]] });
    }
    let velocity = |l: &Link| l.relative(&atom_motion(atoms, l.ai as usize), &atom_motion(atoms, l.aj as usize));
    let mut stats = ImplicitStats::default();
    // the motion the damping term acts on: v, or with the filter y of (3) (rows, the ghosts'
    // mirroring their owners')
    let filtered = settings.filter > 0.0 && gamma > 0.0;
    if filtered {
        let system = System::Filter { s0: settings.filter * settings.filter, dt };
        s.diagonal(&rows, sum_ghosts, system, nrows);
        zeroed(&mut s.b, nrows);
        s.add_link_forces(&rows, sum_ghosts, 1.0, velocity, |l| system.coefficients(l));
        stats = s.solve(&rows, sum_ghosts, system, n, nrows, settings);
        std::mem::swap(&mut s.x, &mut s.y);
        rows.forward(&mut s.y);
    }

    let y = std::mem::take(&mut s.y);
    let damped = |l: &Link| if filtered { l.relative(&y[l.ri as usize], &y[l.rj as usize]) } else { velocity(l) };
    // right-hand side of (1): dt F (the owners' and their ghosts' forces, as LAMMPS sums them;
    // with newton off LAMMPS adds none to ghosts) - gamma dt^2 K v (or y)
    s.diagonal(&rows, sum_ghosts, System::Step, nrows);
    zeroed(&mut s.b, nrows);
    for a in 0..nall {
        if a >= n && !step.newton_pair {
            continue;
        }
        let row = match rows {
            Rows::Local => s.owner[a] as usize,
            Rows::Ranks(_) => a,
        };
        let (f, t) = (out.f[a], out.torque[a]);
        for k in 0..3 {
            s.b[row][k] += dt * f[k];
            s.b[row][3 + k] += dt * t[k];
        }
    }
    s.add_link_forces(&rows, sum_ghosts, -1.0, damped, |l| (gamma * dt * l.kn, gamma * dt * l.kt));
    let main = s.solve(&rows, sum_ghosts, System::Step, n, nrows, settings);
    stats = ImplicitStats { links: main.links, iterations: stats.iterations + main.iterations, residual: main.residual, converged: main.converged && (stats.converged || !filtered) };

    // The solve's residual r = b - A Δv (module docs): each free atom takes -r / dt, so that the
    // kick gives Δv, and the mass-weighted share of their sum back (translation), so that
    // momentum is conserved: all free atoms shift by the same small velocity sum(r) / sum(m).
    {
        let mut sums = [0.0; 4];
        for (r, m) in s.r.iter().zip(&s.mass) {
            if m[0] > 0.0 {
                for k in 0..3 {
                    sums[k] += r[k];
                }
                sums[3] += m[0];
            }
        }
        rows.sum(&mut sums);
        for a in 0..n {
            let (r, m) = (&s.r[a], s.mass[a]);
            if m[0] == 0.0 {
                continue;
            }
            for k in 0..3 {
                out.f[a][k] += (-r[k] + m[0] / sums[3] * sums[k]) / dt;
                out.torque[a][k] -= r[3 + k] / dt;
            }
        }
    }

    // the force changes (2) (Δv of the ghosts from their owners), accumulated as a pair force
    // with its torques (j's only with newton on or j owned: `Link::both`), not in the virial:
    // the virial stays that of the loop's forces, the stress of the configuration at this step
    rows.forward(&mut s.x);
    let step = &StepSettings { vflag_global: false, vflag_atom: false, ..*step };
    for l in &s.links {
        let (i, j) = (l.ai as usize, l.aj as usize);
        let du = l.relative(&s.x[l.ri as usize], &s.x[l.rj as usize]);
        let u = add3(&scale3(gamma, &damped(l)), &du);
        let f = scale3(-1.0, &add3(&l.split(&u, l.kn, l.kt), &l.split(&du, l.en, l.et)));
        let t = cross3(&l.n, &f);
        let change = ContactForces { force: f, torque_i: scale3(-l.li, &t), torque_j: scale3(-l.lj, &t), fn_total: 0.0, ft: [0.0; 3], fr: [0.0; 3], twist: 0.0 };
        // SAFETY: i and j are below nall (checked above)
        unsafe { accumulate(i, j, n, 1.0, &change, &sub3(&atoms.x[i], &atoms.x[j]), step, out) };
    }
    s.y = y;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::vec3::Vec3;
    use crate::pair::test_scene::{scene, table_of, Scene};
    use crate::pair::{compute_analytic, NeighborList, StepSettings};

    /// Two equal spheres of radius 0.5 mm and type 1, all owned (no ghosts), j at centre
    /// distance `r` along x from i, i listing j.
    fn two_spheres(r: f64, vi: Vec3, vj: Vec3) -> Scene {
        let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.5e-3f64.powi(3);
        Scene {
            x: vec![[0.0; 3], [r, 0.0, 0.0]],
            v: vec![vi, vj],
            omega: vec![[0.0; 3]; 2],
            radius: vec![0.5e-3; 2],
            rmass: vec![m; 2],
            type_: vec![1; 2],
            tag: vec![1, 2],
            mask: vec![0; 2],
            neigh: vec![vec![1], vec![]],
        }
    }

    const FROZEN: i32 = 4;

    /// One force call of the analytic loop, followed by the implicit step when `implicit` is
    /// given: forces, torques, virial and the solve's counts.
    fn force_call(table: &TypePairTable, history: &mut ContactHistory, scratch: &mut ImplicitScratch, a: &Scene, dt: f64, implicit: Option<ImplicitSettings>) -> (Vec<Vec3>, Vec<Vec3>, [f64; 6], ImplicitStats) {
        let (na, neigh) = (a.x.len(), &a.neigh);
        let ilist: Vec<i32> = (0..na as i32).collect();
        let numneigh: Vec<i32> = neigh.iter().map(|l| l.len() as i32).collect();
        let firstneigh: Vec<*const i32> = neigh.iter().map(|l| l.as_ptr()).collect();
        let atoms = AtomArrays { nlocal: na, x: &a.x, v: &a.v, omega: &a.omega, radius: &a.radius, rmass: &a.rmass, type_: &a.type_, tag: &a.tag, mask: &a.mask, freeze_groupbit: FROZEN, mass_rigid: None, temperature: None };
        let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
        let step = StepSettings { dt, history_update: true, newton_pair: true, special_lj: [1.0; 4], vflag_global: true, vflag_atom: false };
        let call = ForceCall { atoms, list, step };
        let (mut f, mut t, mut vir) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6]);
        let mut out = StepOutputs { f: &mut f, torque: &mut t, virial: &mut vir, vatom: None, heatflow: None };
        // SAFETY: firstneigh points to numneigh valid indices below na
        let stats = unsafe {
            compute_analytic(table, history, &call, &mut out);
            match implicit {
                Some(settings) => apply(table, history, &call, &mut out, scratch, &settings, None).unwrap(),
                None => ImplicitStats::default(),
            }
        };
        (f, t, vir, stats)
    }

    const HOOKE: &str = "hooke 1000 1e-3 damping velocity tangential linear_nohistory 0.0 0.0";
    const TIGHT: ImplicitSettings = ImplicitSettings { tol: 1e-13, max_iter: 100, damping: 1.0, filter: 0.0, friction: DEFAULT_FRICTION };

    #[test]
    fn two_spheres_take_the_backward_euler_step_in_closed_form() {
        // head-on hooke contact with viscous damping, relative velocity also across the normal
        // (no friction: the tangential and rotational unknowns stay 0)
        let table = table_of([HOOKE; 3]);
        let (k, eta) = (1000.0, 1e-3);
        for (frozen_j, gamma, filter) in [(false, 1.0, 0.0), (true, 1.0, 0.0), (false, 0.5, 0.0), (false, 0.0, 0.0), (false, 1.0, 100.0), (true, 0.5, 300.0)] {
            let mut a = two_spheres(0.99e-3, [0.01, 0.003, 0.0], [-0.02, 0.0, 0.001]);
            a.mask[1] = if frozen_j { FROZEN } else { 0 };
            let m = a.rmass[0];
            let dt = 100.0 * (m / k).sqrt();
            let (mut h, mut s) = (ContactHistory::new(table.history_len()), ImplicitScratch::default());
            let settings = ImplicitSettings { damping: gamma, filter, ..TIGHT };
            let (f, t, vir, stats) = force_call(&table, &mut h, &mut s, &a, dt, Some(settings));
            assert!(stats.converged && stats.links == 1, "{stats:?}");
            // along n = (x_i - x_j)/r = -x: F = k delta - eta w, w = (v_i - v_j) . n
            let (delta, w) = (1e-5, -(0.01 - -0.02));
            let fexp = k * delta - eta * w;
            let a_n = dt * eta + dt * dt * k;
            // the damped motion: w, or with the filter y of (3), from (W^2 m + c) y_i - c y_j = c w
            // and its mirror for j, c = dt^2 k (j frozen: y_j = 0)
            let (c, s0) = (dt * dt * k, filter * filter);
            let y = match (filter > 0.0, frozen_j) {
                (false, _) => w,
                (true, false) => 2.0 * c * w / (s0 * m + 2.0 * c),
                (true, true) => c * w / (s0 * m + c),
            };
            if filter > 0.0 {
                // the filter matters here
                assert!((y / w - 1.0).abs() > 0.1, "{y} {w}");
            }
            let rhs = dt * fexp - gamma * dt * dt * k * y;
            // free: relative velocity change u = 2 rhs / (m + 2 a_n), half on each; frozen j: i alone
            let dv_i = if frozen_j { rhs / (m + a_n) } else { rhs / (m + 2.0 * a_n) };
            let f_on_i = -m * dv_i / dt; // along -x
            // the step's force is a small difference of the explicit force and its change: round-off
            // relative to the explicit force
            let rel = |x: f64, y: f64| (x - y).abs() / fexp.abs();
            assert!(rel(f[0][0], f_on_i) < 1e-12, "frozen j {frozen_j}, gamma {gamma}, filter {filter}: force on i {:e} against {f_on_i:e}", f[0][0]);
            assert!(f[0][1].abs() < 1e-12 * f_on_i.abs() && f[0][2].abs() < 1e-12 * f_on_i.abs(), "{:?}", f[0]);
            // one force per contact: -f on j; no torque; the virial of the loop's force (the
            // stress of this configuration: -fexp along x on i), not of the step's
            assert!(rel(-f[1][0], f_on_i) < 1e-12 || frozen_j, "force on j {:?}", f[1]);
            assert!(t.iter().flatten().all(|x| x.abs() < 1e-12 * f_on_i.abs() * 1e-3), "{t:?}");
            if !frozen_j {
                assert!(rel(vir[0] / -0.99e-3, -fexp) < 1e-12, "virial xx {:e}", vir[0]);
            }
            // the explicit force is far from it: the step matters
            assert!((fexp + f_on_i).abs() > 0.5 * fexp.abs(), "{fexp:e} {f_on_i:e}");
        }
    }

    #[test]
    fn a_sliding_contact_takes_its_friction_as_a_capped_viscosity_in_closed_form() {
        // i slides along y over a frozen j at 1 m/s, pressed by a hooke contact, at 100 times
        // sqrt(m / k): its linear_history spring saturates at the Coulomb bound mu F_n in the
        // force loop. The step's unknowns of the slip are (dv_y, dw_z) of i, its slip at the contact
        // u = dv_y + l dw_z (n = -x, lever l = R - delta/2), so that with (4)'s eta_t,
        // (M + dt eta_t B^T B) dq = dt F B^T (F = -mu F_n, the torque l F) gives the slip change
        // du = dt F s / (1 + dt eta_t s), s = 1/m + l^2/I (Sherman-Morrison).
        let (k, kt, mu) = (1000.0, 300.0, 0.5);
        let table = table_of([&format!("hooke {k} 0.0 damping velocity tangential linear_history {kt} 0.0 {mu}"); 3]);
        let vt = 1.0;
        for c in [0.0, 1e-3, DEFAULT_FRICTION] {
            let mut a = two_spheres(0.99e-3, [0.0, vt, 0.0], [0.0; 3]);
            a.mask[1] = FROZEN;
            let m = a.rmass[0];
            let dt = 100.0 * (m / k).sqrt();
            let (mut h, mut sc) = (ContactHistory::new(table.history_len()), ImplicitScratch::default());
            let settings = ImplicitSettings { friction: c, ..TIGHT };
            let (f, t, _, stats) = force_call(&table, &mut h, &mut sc, &a, dt, Some(settings));
            assert!(stats.converged && stats.links == 1, "{stats:?}");
            let (delta, r) = (1e-5, 0.5e-3);
            let (fn_, l, inertia) = (k * delta, r - 0.5 * delta, INERTIA * m * r * r);
            assert!(kt * vt * dt > 10.0 * mu * fn_, "the spring saturates: the contact slides");
            let s = 1.0 / m + l * l / inertia;
            let eta = (mu * fn_ / vt).min(c * dt * kt);
            let du = dt * -mu * fn_ * s / (1.0 + dt * eta * s);
            // LAMMPS's kick of these forces gives the step's dq
            let got = dt * f[0][1] / m + l * dt * t[0][2] / inertia;
            assert!((got - du).abs() < 1e-9 * du.abs(), "c {c}: slip change {got:e} against {du:e}");
            let after = vt + got;
            if c == 0.0 {
                // explicit friction reverses the slip many times over
                assert!(after < -10.0 * vt, "c 0: slip {vt} -> {after}");
            } else if c == DEFAULT_FRICTION {
                // uncapped: the slip keeps its sign, and slows
                assert!(eta < c * dt * kt && after > 0.0 && after < vt, "c {c}: slip {vt} -> {after}");
            } else {
                assert!(eta == c * dt * kt, "c {c}: the cap applies");
            }
        }
    }

    /// Velocity Verlet of two spheres (fix nve/sphere, no rotation here): the largest of kinetic
    /// plus elastic energy over `steps` steps, relative to the initial elastic energy.
    fn largest_energy(implicit: Option<ImplicitSettings>, dt_over_limit: f64, steps: usize) -> f64 {
        let table = table_of(["hooke 1000 0.0 damping velocity tangential linear_nohistory 0.0 0.0"; 3]);
        let k = 1000.0;
        let mut a = two_spheres(0.98e-3, [0.0; 3], [0.0; 3]);
        let m = a.rmass[0];
        // the explicit limit of the pair: omega = sqrt(2 k / m), dt < 2 / omega
        let dt = dt_over_limit * 2.0 / (2.0 * k / m).sqrt();
        let energy = |a: &Scene| {
            let r = a.x[1][0] - a.x[0][0];
            let delta = (1e-3 - r).max(0.0);
            0.5 * m * a.v.iter().map(|v| v[0] * v[0]).sum::<f64>() + 0.5 * k * delta * delta
        };
        let e0 = energy(&a);
        let (mut h, mut s) = (ContactHistory::new(table.history_len()), ImplicitScratch::default());
        let (mut f, ..) = force_call(&table, &mut h, &mut s, &a, dt, implicit);
        let mut worst: f64 = 1.0;
        for _ in 0..steps {
            for p in 0..2 {
                a.v[p][0] += 0.5 * dt * f[p][0] / m;
                a.x[p][0] += dt * a.v[p][0];
            }
            f = force_call(&table, &mut h, &mut s, &a, dt, implicit).0;
            for p in 0..2 {
                a.v[p][0] += 0.5 * dt * f[p][0] / m;
            }
            worst = worst.max(energy(&a) / e0);
            if !worst.is_finite() {
                break;
            }
        }
        worst
    }

    #[test]
    fn no_energy_is_created_far_above_the_explicit_limit() {
        // an undamped overlapping pair released at rest, at 1.5, 10 and 100 times the explicit
        // limit: the implicit step never gives it more than its elastic energy
        for ratio in [1.5, 10.0, 100.0] {
            for tol in [1e-13, 0.3] {
                for filter in [0.0, 1.0, 3.0] {
                    let e = largest_energy(Some(ImplicitSettings { tol, max_iter: 100, damping: 1.0, filter, friction: DEFAULT_FRICTION }), ratio, 400);
                    assert!(e <= 1.0 + 1e-9, "{ratio} x the limit, tol {tol}, filter {filter}: energy {e} x the initial");
                }
            }
        }
        // the explicit law there creates energy (what the test would miss if the step did nothing)
        let explicit = largest_energy(None, 10.0, 400);
        assert!(explicit > 10.0, "{explicit}");
    }

    /// A free sphere between two frozen ones on the x axis, overlapping both (undamped hooke
    /// contacts, so it rings for ever), released at rest off centre, under velocity Verlet:
    /// its energy of oscillation (kinetic plus elastic, above the elastic energy at the centre)
    /// after `steps` steps over the initial one.
    fn ringing(implicit: Option<ImplicitSettings>, dt_over_limit: f64, steps: usize) -> f64 {
        let table = table_of(["hooke 1000 0.0 damping velocity tangential linear_nohistory 0.0 0.0"; 3]);
        let k = 1000.0;
        let mut a = two_spheres(0.99e-3, [0.0; 3], [0.0; 3]);
        a.x = vec![[0.5e-5, 0.0, 0.0], [0.99e-3, 0.0, 0.0], [-0.99e-3, 0.0, 0.0]];
        for field in [&mut a.v, &mut a.omega] {
            field.push([0.0; 3]);
        }
        a.radius.push(0.5e-3);
        a.rmass.push(a.rmass[0]);
        a.type_.push(1);
        a.tag.push(3);
        a.mask = vec![0, FROZEN, FROZEN];
        a.neigh = vec![vec![1, 2], vec![], vec![]];
        let m = a.rmass[0];
        // two contacts on one sphere: omega = sqrt(2 k / m), the explicit limit dt < 2 / omega
        let dt = dt_over_limit * 2.0 / (2.0 * k / m).sqrt();
        let energy = |a: &Scene| {
            let pe: f64 = [1, 2].iter().map(|&j| (1e-3 - (a.x[j][0] - a.x[0][0]).abs()).max(0.0).powi(2)).sum();
            // at rest at the centre: both overlaps 1e-5
            0.5 * m * a.v[0][0] * a.v[0][0] + 0.5 * k * (pe - 2.0 * 1e-10)
        };
        let e0 = energy(&a);
        let (mut h, mut s) = (ContactHistory::new(table.history_len()), ImplicitScratch::default());
        let (mut f, ..) = force_call(&table, &mut h, &mut s, &a, dt, implicit);
        for _ in 0..steps {
            a.v[0][0] += 0.5 * dt * f[0][0] / m;
            a.x[0][0] += dt * a.v[0][0];
            f = force_call(&table, &mut h, &mut s, &a, dt, implicit).0;
            a.v[0][0] += 0.5 * dt * f[0][0] / m;
        }
        energy(&a) / e0
    }

    #[test]
    fn the_filter_spares_the_resolved_modes_and_damps_the_stiff_ones() {
        // 400 steps at a tenth of the explicit limit (omega dt = 0.2, about 13 periods): the
        // damping term of (1') takes nearly all the energy, the filtered one of (3) little; at
        // 10 times the limit both take it all; the explicit law keeps it (no physical damping)
        let settings = |filter| Some(ImplicitSettings { tol: 1e-13, max_iter: 100, damping: 1.0, filter, friction: DEFAULT_FRICTION });
        let explicit = ringing(None, 0.1, 400);
        let plain = ringing(settings(0.0), 0.1, 400);
        assert!((explicit - 1.0).abs() < 0.02, "the explicit law kept {explicit} of the energy");
        assert!(plain < 0.01, "backward Euler kept {plain} of the energy");
        // per step the energy falls by about 1 - phi s, phi = s / (W^2 + s), s = (omega dt)^2
        for (filter, kept) in [(1.0, 0.5), (3.0, 0.9)] {
            let filtered = ringing(settings(filter), 0.1, 400);
            assert!(filtered > kept, "the step filtered at {filter} kept {filtered} of the energy");
        }
        for filter in [0.0, 1.0, 3.0] {
            let stiff = ringing(settings(filter), 10.0, 400);
            assert!(stiff < 1e-6, "filter {filter} at 10 x the limit kept {stiff}");
        }
    }

    #[test]
    fn every_build_of_the_step_gives_the_same_forces() {
        // the jittered lattice with friction, filtered and not: the step's forces, torques and
        // virial on each build of the wide loops (crate::wide), bit for bit
        let mut a = scene();
        let table = table_of(["hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5", "hooke 300 0.5 damping mass_velocity tangential linear_history 150 0.5 0.1", "hertz 2e5 0.3 tangential linear_history 150 0.5 0.6 damping tsuji"]);
        a.neigh = a.neigh.iter().map(|l| l.iter().map(|j| j & 0x1FFF_FFFF).collect()).collect();
        for filter in [0.0, 10.0] {
            let settings = ImplicitSettings { tol: 1e-10, max_iter: 10_000, damping: 1.0, filter, friction: DEFAULT_FRICTION };
            let runs: Vec<_> = crate::wide::Wide::ALL
                .iter()
                .map(|&w| {
                    let _cap = crate::wide::Wide::cap(w);
                    let (mut h, mut s) = (ContactHistory::new(table.history_len()), ImplicitScratch::default());
                    let (f, t, vir, stats) = force_call(&table, &mut h, &mut s, &a, 1e-4, Some(settings));
                    (f, t, vir, stats.iterations)
                })
                .collect();
            let explicit = force_call(&table, &mut ContactHistory::new(table.history_len()), &mut ImplicitScratch::default(), &a, 1e-4, None).0;
            assert!(runs[0].3 >= 10 && runs[0].0 != explicit, "filter {filter}: the step changed nothing ({} iterations)", runs[0].3);
            for (w, r) in crate::wide::Wide::ALL.iter().zip(&runs).skip(1) {
                let bits = |v: &[Vec3]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&r.0), bits(&runs[0].0), "filter {filter}: forces on {w:?}");
                assert_eq!(bits(&r.1), bits(&runs[0].1), "filter {filter}: torques on {w:?}");
                assert_eq!(r.2.map(f64::to_bits), runs[0].2.map(f64::to_bits), "filter {filter}: virial on {w:?}");
                assert_eq!(r.3, runs[0].3, "filter {filter}: iterations on {w:?}");
            }
        }
    }

    #[test]
    fn the_force_changes_conserve_momentum_and_leave_frozen_atoms_at_rest() {
        // the jittered lattice with friction (contacts stick and slide), spins and frozen atoms
        // (every 11th): the implicit step changes the forces by a sum of zero, at a tight and at
        // a loose tolerance (its residual forces included)
        let mut a = scene();
        let table = table_of(["hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5", "hooke 300 0.5 damping mass_velocity tangential linear_history 150 0.5 0.1", "hertz 2e5 0.3 tangential linear_history 150 0.5 0.6 damping tsuji"]);
        // no special bonds here: the neighbour entries without their bits
        a.neigh = a.neigh.iter().map(|l| l.iter().map(|j| j & 0x1FFF_FFFF).collect()).collect();
        let dt = 1e-4;
        for tol in [1e-12, 0.3] {
            let (mut h, mut s) = (ContactHistory::new(table.history_len()), ImplicitScratch::default());
            let mut hb = ContactHistory::new(table.history_len());
            let settings = ImplicitSettings { tol, max_iter: 10_000, damping: 1.0, filter: 0.0, friction: DEFAULT_FRICTION };
            let (f, t, _, stats) = force_call(&table, &mut h, &mut s, &a, dt, Some(settings));
            let (fe, te, _, _) = force_call(&table, &mut hb, &mut ImplicitScratch::default(), &a, dt, None);
            assert!(stats.links > 300 && stats.converged && stats.iterations >= if tol < 1e-6 { 10 } else { 1 }, "{stats:?}");
            let (mut sum, mut size) = ([0.0; 3], 0.0);
            for (p, (x, y)) in f.iter().zip(&fe).enumerate() {
                let d = sub3(x, y);
                size += len3(&d);
                for k in 0..3 {
                    sum[k] += d[k];
                }
                // a frozen atom's velocity change is 0: only contact forces act on it (fix freeze
                // zeroes them), no residual force
                if a.mask[p] & FROZEN != 0 {
                    assert!(s.x[p].iter().all(|&v| v == 0.0), "atom {p}: {:?}", s.x[p]);
                }
            }
            assert!(size > 0.0 && len3(&sum) <= 1e-12 * size, "tol {tol}: the changes sum to {sum:?} of {size:e}");
            // the step changed the torques too (friction)
            assert!(t.iter().zip(&te).any(|(x, y)| len3(&sub3(x, y)) > 1e-3 * len3(y)));
            // at the tight tolerance the residual is that small
            if tol < 1e-6 {
                assert!(stats.residual <= 1e-12, "{stats:?}");
            }
        }
    }

    #[test]
    fn models_the_step_cannot_linearise_are_refused_by_name() {
        for (line, why) in [
            ("hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5 rolling sds 1e3 1e3 0.1", "a rolling model"),
            ("hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5 twisting marshall", "a twisting model"),
            ("jkr 1e7 0.5 0.3 20.0 tangential mindlin NULL 1.0 0.5", "the jkr normal model"),
            ("classic/hooke 300 NULL 1e4 NULL 0.5 1", "a classic model"),
        ] {
            let table = table_of([HOOKE, line, line]);
            let e = check_table(&table).unwrap_err().to_string();
            assert!(e.contains(&format!("implicit yes: types 1 2 have {why}")), "{e}");
        }
        let ok = "hertz 2e5 0.5 tangential mindlin 3e6 1.0 0.5 damping tsuji";
        assert!(check_table(&table_of([HOOKE, ok, ok])).is_ok());
    }
}
