//! Geometry and kinematics of one sphere-sphere contact, computed as LAMMPS `pair granular`
//! does (`GranularModel::check_contact` and the first half of `calculate_forces`).

use super::vec3::*;

/// The state of the two particles of a candidate contact, as LAMMPS holds it at force time
/// (velocities at the half step under velocity Verlet).
#[derive(Clone, Copy, Debug)]
pub struct PairState {
    /// Positions [length], shape (3,).
    pub xi: Vec3,
    pub xj: Vec3,
    /// Velocities [length/time].
    pub vi: Vec3,
    pub vj: Vec3,
    /// Angular velocities [1/time].
    pub omegai: Vec3,
    pub omegaj: Vec3,
    /// Radii [length].
    pub radi: f64,
    pub radj: f64,
    /// Effective mass m_i m_j/(m_i + m_j) [mass] (or the other mass if one particle is frozen).
    pub meff: f64,
}

impl PairState {
    /// The state of a pair from its branch vector `dx` = x_i - x_j (periodic image applied)
    /// [length], the velocities, angular velocities, radii and masses of i and j; m_eff is
    /// m_i m_j/(m_i + m_j). How the data sets and their windows see a pair.
    pub fn from_branch(dx: Vec3, v: [Vec3; 2], omega: [Vec3; 2], radius: [f64; 2], mass: [f64; 2]) -> PairState {
        let [mi, mj] = mass;
        PairState { xi: dx, xj: [0.0; 3], vi: v[0], vj: v[1], omegai: omega[0], omegaj: omega[1], radi: radius[0], radj: radius[1], meff: mi * mj / (mi + mj) }
    }
}

/// Separation of two spheres before the contact test.
#[derive(Clone, Copy, Debug)]
pub struct Separation {
    /// `x_i - x_j` (points from j to i).
    pub dx: Vec3,
    /// `|dx|^2`.
    pub rsq: f64,
    /// `R_i + R_j`.
    pub radsum: f64,
    /// `R_i` and `R_j` (a JKR contact's test beyond touching reads R_eff).
    pub radi: f64,
    pub radj: f64,
}

/// `x_i - x_j` and the squared distance; the spheres touch when `rsq < radsum^2` (strict).
#[inline(always)]
pub fn separation(xi: &Vec3, xj: &Vec3, radi: f64, radj: f64) -> Separation {
    let dx = sub3(xi, xj);
    Separation { dx, rsq: lensq3(&dx), radsum: radi + radj, radi, radj }
}

impl Separation {
    /// True when the spheres overlap (`rsq < radsum^2`, as `GranSubModNormal::touch`).
    #[inline(always)]
    pub fn touching(&self) -> bool {
        self.rsq < self.radsum * self.radsum
    }
}

/// Everything the sub-models read about a touching contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// `x_i - x_j`.
    pub dx: Vec3,
    /// Centre distance r [length] and its reciprocal.
    pub r: f64,
    pub rinv: f64,
    /// Overlap delta = R_i + R_j - r [length].
    pub delta: f64,
    /// Effective radius R_eff = R_i R_j/(R_i + R_j) [length].
    pub reff: f64,
    /// delta R_eff [length^2].
    pub dr: f64,
    /// Unit normal from j to i: that of the positions, or of the half step (x_i - x_j -
    /// dt/2 (v_i - v_j), normalised) with [`GeometryNeeds::half_step_normal`].
    pub nx: Vec3,
    /// The unit normal of the positions, dx/r (LAMMPS's `nx_unrotated`; equal to `nx` unless
    /// synchronized): the history models' second projection.
    pub nx_full: Vec3,
    /// Normal relative velocity (v_i - v_j) . n [length/time]; negative while approaching.
    pub vnnr: f64,
    /// Relative tangential velocity at the contact, v_t - (R_i w_i + R_j w_j) x n (LAMMPS's
    /// full radii as levers), or with the levers R - delta/2 (LIGGGHTS's contact point) when
    /// [`GeometryNeeds::contact_point_lever`] is set.
    pub vtr: Vec3,
    /// Contact radius a = sqrt(delta R_eff) [length], or 0 when no sub-model needs it.
    pub contact_radius: f64,
    /// Relative angular velocity omega_i - omega_j [1/time], or 0 when no sub-model needs it
    /// (the rolling and twisting models: [`GeometryNeeds::relative_rotation`]).
    pub relrot: Vec3,
    /// Effective mass [mass].
    pub meff: f64,
    /// Radii of i and j [length] (lever arms of the torques).
    pub radi: f64,
    pub radj: f64,
}

impl ContactGeometry {
    /// |vtr|, computed where a sub-model reads it (linear_nohistory alone: the history models
    /// never do, so their contacts skip its square root).
    #[inline(always)]
    pub fn vrel(&self) -> f64 {
        len3(&self.vtr)
    }
}

/// What the sub-models of a contact model need from the geometry beyond LAMMPS's minimum
/// (`GeometryNeeds::default()`: no contact radius, full-radius levers, no relative rotation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct GeometryNeeds {
    /// Some sub-model reads the contact radius `a` (hertz, viscoelastic damping, mindlin);
    /// otherwise its square root is skipped, as LAMMPS does.
    pub contact_radius: bool,
    /// The tangential model takes the rotational velocity at the contact point, with levers
    /// R_i - delta/2 and R_j - delta/2 (LIGGGHTS 3.8, `mindlin/liggghts`), instead of LAMMPS's
    /// full radii.
    pub contact_point_lever: bool,
    /// A rolling or twisting model reads the relative angular velocity omega_i - omega_j.
    pub relative_rotation: bool,
    /// `synchronized_verlet` (Vyas et al. 2025, Comput. Phys. Commun. 109524): the normal is that
    /// of the half step, x_i - x_j - dt/2 (v_i - v_j) normalised, for the normal force, the
    /// relative velocities, the torques and the first history projection; the history models
    /// project a second time onto the normal of the positions (`ContactGeometry::nx_full`).
    pub half_step_normal: bool,
}

/// Computes the contact geometry of two touching spheres, with what `needs` asks for, outside a
/// force call (no timestep: a half-step normal is the full-step one).
#[inline(always)]
pub fn contact_geometry(s: &PairState, sep: &Separation, needs: GeometryNeeds) -> ContactGeometry {
    contact_geometry_step(s, sep, GeometryNeeds { half_step_normal: false, ..needs }, 0.0)
}

/// Computes the contact geometry of two touching spheres in a force call of timestep `dt`, with
/// what `needs` asks for.
#[inline(always)]
pub fn contact_geometry_step(s: &PairState, sep: &Separation, needs: GeometryNeeds, dt: f64) -> ContactGeometry {
    let reff = s.radi * s.radj / sep.radsum;
    let r = sep.rsq.sqrt();
    let rinv = 1.0 / r;
    let delta = sep.radsum - r;
    let dr = delta * reff;
    let nx_full = scale3(rinv, &sep.dx);

    let vr = sub3(&s.vi, &s.vj);
    let nx = if needs.half_step_normal { half_step_normal(&sep.dx, &vr, dt) } else { nx_full };
    let vnnr = dot3(&vr, &nx);
    let vn = scale3(vnnr, &nx);
    let vt = sub3(&vr, &vn);

    let (li, lj) = if needs.contact_point_lever { (super::torque_lever(s.radi, delta), super::torque_lever(s.radj, delta)) } else { (s.radi, s.radj) };
    let wr = add3(&scale3(li, &s.omegai), &scale3(lj, &s.omegaj));
    let vtr = sub3(&vt, &cross3(&wr, &nx));

    let contact_radius = if needs.contact_radius { dr.sqrt() } else { 0.0 };
    let relrot = if needs.relative_rotation { sub3(&s.omegai, &s.omegaj) } else { [0.0; 3] };
    ContactGeometry { dx: sep.dx, r, rinv, delta, reff, dr, nx, nx_full, vnnr, vtr, contact_radius, relrot, meff: s.meff, radi: s.radi, radj: s.radj }
}

/// The unit normal of the half step, x_i - x_j - (dt/2)(v_i - v_j) normalised (LAMMPS's
/// `norm3`: times the reciprocal of the length), for branch vector `dx` and relative velocity
/// `vr` (Vyas et al. 2025).
#[inline(always)]
pub fn half_step_normal(dx: &Vec3, vr: &Vec3, dt: f64) -> Vec3 {
    let h = sub3(dx, &scale3(0.5 * dt, vr));
    scale3(1.0 / len3(&h), &h)
}
