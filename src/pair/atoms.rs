//! What LAMMPS hands the pair style for one force call, borrowed: the per-atom arrays, the half
//! neighbour list, the call's settings and the arrays the results are accumulated into; and the
//! pair state (positions, velocities, radii, effective mass) that the contact models read.

use crate::contact::vec3::Vec3;
use crate::contact::PairState;
use crate::history::ListShape;

/// Per-atom arrays of LAMMPS (owned atoms first, then ghosts), borrowed for one force call.
pub struct AtomArrays<'a> {
    pub nlocal: usize,
    /// Positions [length], velocities [length/time], angular velocities [1/time]: `nall` rows of 3.
    pub x: &'a [Vec3],
    pub v: &'a [Vec3],
    pub omega: &'a [Vec3],
    /// Radius [length] and per-atom mass [mass], `nall`.
    pub radius: &'a [f64],
    pub rmass: &'a [f64],
    /// Atom type (1-based) and ID, `nall`.
    pub type_: &'a [i32],
    pub tag: &'a [i32],
    /// Group mask and the bit of the `fix freeze` group (0 if none), `nall`.
    pub mask: &'a [i32],
    pub freeze_groupbit: i32,
    /// Rigid-body masses (0 for atoms not in a body), `nall`, if a rigid fix exists.
    pub mass_rigid: Option<&'a [f64]>,
    /// Temperature [temperature], `nall` (ghosts hold their owners' values, which `fix
    /// heat/flow` communicates), when some type pair's model conducts heat.
    pub temperature: Option<&'a [f64]>,
}

/// The half neighbour list of the pair style.
pub struct NeighborList<'a> {
    pub ilist: &'a [i32],
    pub numneigh: &'a [i32],
    pub firstneigh: &'a [*const i32],
    /// Neighbour build counter (changes when the list is rebuilt).
    pub build: i64,
}

impl NeighborList<'_> {
    /// The shape the contact history is aligned with.
    pub fn shape(&self) -> ListShape<'_> {
        ListShape { ilist: self.ilist, numneigh: self.numneigh, firstneigh: self.firstneigh }
    }

    /// The neighbours of atom `i` (raw entries, special bits included).
    ///
    /// # Safety
    /// `firstneigh[i]` must point to `numneigh[i]` valid entries.
    #[inline(always)]
    pub unsafe fn neighbors(&self, i: usize) -> &[i32] {
        std::slice::from_raw_parts(self.firstneigh[i], self.numneigh[i] as usize)
    }
}

/// Bits of a neighbour entry that hold its special-bond kind, and the mask of its atom index
/// (LAMMPS `SBBITS`, `NEIGHMASK`).
pub(crate) const SBBITS: i32 = 30;
pub(crate) const NEIGHMASK: i32 = 0x1FFF_FFFF;

/// Atom index and special-bond weight of a raw neighbour entry.
#[inline(always)]
pub(crate) fn neighbor_entry(jraw: i32, special_lj: &[f64; 4]) -> (usize, f64) {
    ((jraw & NEIGHMASK) as usize, special_lj[((jraw >> SBBITS) & 3) as usize])
}

/// Everything LAMMPS hands over for one force call, besides where the results go.
pub struct ForceCall<'a> {
    pub atoms: AtomArrays<'a>,
    pub list: NeighborList<'a>,
    pub step: StepSettings,
}

/// Settings of this force call.
pub struct StepSettings {
    /// Timestep [time].
    pub dt: f64,
    /// False during the setup force call of a run.
    pub history_update: bool,
    pub newton_pair: bool,
    /// `force->special_lj`.
    pub special_lj: [f64; 4],
    pub vflag_global: bool,
    pub vflag_atom: bool,
}

/// Where the results go (LAMMPS's arrays; accumulated into).
pub struct StepOutputs<'a> {
    /// Force [force] and torque [force length], `nall` rows of 3.
    pub f: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    /// Global virial (xx, yy, zz, xy, xz, yz) [energy].
    pub virial: &'a mut [f64; 6],
    /// Per-atom virial, `nall` rows of 6, when `vflag_atom`.
    pub vatom: Option<&'a mut [[f64; 6]]>,
    /// Heat flow into each atom [power], `nall`, when some type pair's model conducts heat
    /// (LAMMPS's `heatflow`, which `fix heat/flow` zeroes before the force call and sums over
    /// ghosts after it).
    pub heatflow: Option<&'a mut [f64]>,
}

/// Panics (caught at the C ABI) unless every per-atom input and output array has `nall` rows;
/// the force loops then index j once against `nall` and read the arrays unchecked.
pub(crate) fn assert_equal_lengths(atoms: &AtomArrays, out: &StepOutputs) {
    let nall = atoms.x.len();
    assert!(
        atoms.v.len() == nall && atoms.omega.len() == nall && atoms.radius.len() == nall && atoms.rmass.len() == nall
            && atoms.type_.len() == nall && atoms.mask.len() == nall && atoms.tag.len() == nall
            && out.f.len() == nall && out.torque.len() == nall && atoms.mass_rigid.map_or(true, |m| m.len() == nall)
            && out.vatom.as_deref().map_or(true, |v| v.len() == nall)
            && atoms.temperature.map_or(true, |t| t.len() == nall) && out.heatflow.as_deref().map_or(true, |h| h.len() == nall),
        "per-atom arrays of unequal length"
    );
}

/// The state of pair (i, j) as the sub-models read it (positions, velocities, radii, m_eff).
///
/// # Safety
/// `i` and `j` must be below the length of the per-atom arrays.
#[inline(always)]
pub(crate) unsafe fn pair_state(atoms: &AtomArrays, i: usize, j: usize) -> PairState {
    PairState {
        xi: *atoms.x.get_unchecked(i),
        xj: *atoms.x.get_unchecked(j),
        vi: *atoms.v.get_unchecked(i),
        vj: *atoms.v.get_unchecked(j),
        omegai: *atoms.omega.get_unchecked(i),
        omegaj: *atoms.omega.get_unchecked(j),
        radi: *atoms.radius.get_unchecked(i),
        radj: *atoms.radius.get_unchecked(j),
        meff: effective_mass(atoms, i, j),
    }
}

/// Effective mass m_i m_j/(m_i + m_j) of a pair, with rigid-body masses and `fix freeze` as in
/// pair granular (a frozen i gives m_j, then a frozen j gives m_i).
///
/// # Safety
/// `i` and `j` must be below the length of the per-atom arrays.
#[inline(always)]
pub(crate) unsafe fn effective_mass(atoms: &AtomArrays, i: usize, j: usize) -> f64 {
    let ([mi, mj], [frozen_i, frozen_j]) = pair_masses(atoms, i, j);
    let mut meff = mi * mj / (mi + mj);
    if frozen_i {
        meff = mj;
    }
    if frozen_j {
        meff = mi;
    }
    meff
}

/// The masses of i and j that [`effective_mass`] combines (a rigid body's mass where it has
/// one) and whether each is frozen by `fix freeze`.
///
/// # Safety
/// `i` and `j` must be below the length of the per-atom arrays.
#[inline(always)]
pub(crate) unsafe fn pair_masses(atoms: &AtomArrays, i: usize, j: usize) -> ([f64; 2], [bool; 2]) {
    let (mut mi, mut mj) = (*atoms.rmass.get_unchecked(i), *atoms.rmass.get_unchecked(j));
    if let Some(mr) = atoms.mass_rigid {
        if *mr.get_unchecked(i) > 0.0 {
            mi = *mr.get_unchecked(i);
        }
        if *mr.get_unchecked(j) > 0.0 {
            mj = *mr.get_unchecked(j);
        }
    }
    let frozen = |a: usize| *atoms.mask.get_unchecked(a) & atoms.freeze_groupbit != 0;
    ([mi, mj], [frozen(i), frozen(j)])
}

/// The first owned atom whose position, velocity or angular velocity has a non-finite
/// component: (atom ID, which quantity, its value). LAMMPS itself runs on with NaN thermo.
pub fn first_non_finite(atoms: &AtomArrays) -> Option<(i32, &'static str, Vec3)> {
    let n = atoms.nlocal;
    // every call checks every owned atom: first a branch-free pass (it vectorises), the search
    // for the atom only when it finds something
    if !any_non_finite(&atoms.x[..n]) && !any_non_finite(&atoms.v[..n]) && !any_non_finite(&atoms.omega[..n]) {
        return None;
    }
    let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
    (0..atoms.nlocal).find_map(|a| {
        [("position", &atoms.x[a]), ("velocity", &atoms.v[a]), ("angular velocity", &atoms.omega[a])]
            .into_iter()
            .find(|(_, v)| !finite(v))
            .map(|(what, v)| (atoms.tag[a], what, *v))
    })
}

/// Whether some component is NaN or infinite, that is has every exponent bit set: the masked
/// exponent plus one exponent unit carries into the sign bit exactly then. OR-ed over all
/// values, without a branch.
fn any_non_finite(v: &[Vec3]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    const ONE: u64 = 0x0010_0000_0000_0000;
    let carry = v.as_flattened().iter().fold(0u64, |acc, x| acc | ((x.to_bits() & EXP) + ONE));
    carry >> 63 != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_non_finite_quantity_is_named_by_atom_id() {
        let x = vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let mut v = vec![[0.0; 3]; 3];
        let mut w = vec![[0.0; 3]; 3];
        let (radius, rmass, type_, tag, mask) = (vec![0.5; 3], vec![1.0; 3], vec![1; 3], vec![10, 20, 30], vec![0; 3]);
        let check = |v: &[Vec3], w: &[Vec3], nlocal| {
            let atoms = AtomArrays { nlocal, x: &x, v, omega: w, radius: &radius, rmass: &rmass, type_: &type_, tag: &tag, mask: &mask, freeze_groupbit: 0, mass_rigid: None, temperature: None };
            first_non_finite(&atoms)
        };
        assert_eq!(check(&v, &w, 3), None);
        w[2][1] = f64::INFINITY;
        assert_eq!(check(&v, &w, 3), Some((30, "angular velocity", [0.0, f64::INFINITY, 0.0])));
        // a ghost is not checked: its owner is
        assert_eq!(check(&v, &w, 2), None);
        v[1][0] = f64::NAN;
        let (id, what, value) = check(&v, &w, 3).unwrap();
        assert!(id == 20 && what == "velocity" && value[0].is_nan());
        // every kind of non-finite value and none of the finite extremes
        for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(any_non_finite(&[[0.0, 1.0, 2.0], [3.0, bad, 4.0]]), "{bad}");
        }
        for good in [f64::MAX, f64::MIN, f64::MIN_POSITIVE, 1e-310, -0.0, 0.0, 1.0] {
            assert!(!any_non_finite(&[[good; 3], [1.0; 3]]), "{good}");
        }
        assert!(!any_non_finite(&[]));
    }
}
