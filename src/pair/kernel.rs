//! The force loop of `pair_style gnn none`: every contact of the half neighbour list computed by
//! the analytic model of its type pair, accumulated into LAMMPS's force, torque and virial arrays
//! in the same order as `PairGranular::compute`, so that results agree to the last bit.

use crate::contact::{contact_geometry, evaluate, separation, ContactModel, PairState};
use crate::contact::vec3::Vec3;
use crate::history::{ContactHistory, ListShape};

/// Per-atom arrays of LAMMPS (owned atoms first, then ghosts), borrowed for one force call.
pub struct AtomArrays<'a> {
    pub nlocal: usize,
    /// Positions, velocities, angular velocities: `nall` rows of 3.
    pub x: &'a [Vec3],
    pub v: &'a [Vec3],
    pub omega: &'a [Vec3],
    /// Radius and per-atom mass, `nall`.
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
}

/// The half neighbour list of the pair style.
pub struct NeighborList<'a> {
    pub ilist: &'a [i32],
    pub numneigh: &'a [i32],
    pub firstneigh: &'a [*const i32],
    /// Neighbour build counter (changes when the list is rebuilt).
    pub build: i64,
}

/// Settings of this force call.
pub struct StepSettings {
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
    pub f: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub virial: &'a mut [f64; 6],
    /// Per-atom virial, `nall` rows of 6, when `vflag_atom`.
    pub vatom: Option<&'a mut [[f64; 6]]>,
}

/// Counts of one force call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Neighbour pairs examined.
    pub pairs: u64,
    /// Pairs in contact.
    pub contacts: u64,
}

pub(crate) const SBBITS: i32 = 30;
pub(crate) const NEIGHMASK: i32 = 0x1FFF_FFFF;

/// Computes all contacts with the analytic models of `models` (dense, index
/// `itype * (ntypes + 1) + jtype`).
///
/// # Safety
/// `list.firstneigh[i]` must point to `list.numneigh[i]` valid neighbour indices below the
/// length of the atom arrays, for every `i` in `list.ilist`.
pub unsafe fn compute_analytic(
    models: &[Option<ContactModel>],
    ntypes: usize,
    history: &mut ContactHistory,
    atoms: &AtomArrays,
    list: &NeighborList,
    step: &StepSettings,
    out: &mut StepOutputs,
) -> StepStats {
    let hlen = history.len_per_contact();
    let shape = ListShape { ilist: list.ilist, numneigh: list.numneigh, firstneigh: list.firstneigh };
    history.sync(list.build, &shape, atoms.tag);

    let nlocal = atoms.nlocal;
    let nall = atoms.x.len();
    assert_equal_lengths(atoms, out);
    let mut stats = StepStats::default();
    let stride = ntypes + 1;
    let evflag = step.vflag_global || step.vflag_atom;

    for (ii, &i) in list.ilist.iter().enumerate() {
        let i = i as usize;
        let itype = atoms.type_[i] as usize;
        let jnum = list.numneigh[i] as usize;
        let jlist = std::slice::from_raw_parts(list.firstneigh[i], jnum);
        let hrow = history.row_mut(ii);
        let (xi, radi) = (atoms.x[i], atoms.radius[i]);

        for (jj, &jraw) in jlist.iter().enumerate() {
            stats.pairs += 1;
            let factor_lj = step.special_lj[((jraw >> SBBITS) & 3) as usize];
            let j = (jraw & NEIGHMASK) as usize;
            if factor_lj == 0.0 {
                continue;
            }
            // One range check for all per-atom arrays of j (checked equal in length above).
            assert!(j < nall, "neighbour index {j} beyond nall {nall}");
            let jtype = *atoms.type_.get_unchecked(j) as usize;
            let model = match &models[itype * stride + jtype] {
                Some(m) => m,
                None => continue,
            };
            let radj = *atoms.radius.get_unchecked(j);
            let xj = *atoms.x.get_unchecked(j);
            let sep = separation(&xi, &xj, radi, radj);
            let hist = &mut hrow[jj * hlen..(jj + 1) * hlen];
            if !sep.touching() {
                for h in hist.iter_mut() {
                    if *h != 0.0 {
                        *h = 0.0;
                    }
                }
                continue;
            }
            stats.contacts += 1;

            let meff = effective_mass(atoms, i, j);

            let state = PairState {
                xi,
                xj,
                vi: atoms.v[i],
                vj: *atoms.v.get_unchecked(j),
                omegai: atoms.omega[i],
                omegaj: *atoms.omega.get_unchecked(j),
                radi,
                radj,
                meff,
            };
            let g = contact_geometry(&state, &sep, model.geometry);
            let c = evaluate(model, &g, &mut hist[..model.history_len()], step.history_update, step.dt);

            let fx = factor_lj * c.force[0];
            let fy = factor_lj * c.force[1];
            let fz = factor_lj * c.force[2];
            let fi = &mut out.f[i];
            fi[0] += fx;
            fi[1] += fy;
            fi[2] += fz;
            let ti = &mut out.torque[i];
            ti[0] += factor_lj * c.torque_i[0];
            ti[1] += factor_lj * c.torque_i[1];
            ti[2] += factor_lj * c.torque_i[2];
            if step.newton_pair || j < nlocal {
                let fj = out.f.get_unchecked_mut(j);
                fj[0] -= fx;
                fj[1] -= fy;
                fj[2] -= fz;
                let tj = out.torque.get_unchecked_mut(j);
                tj[0] += factor_lj * c.torque_j[0];
                tj[1] += factor_lj * c.torque_j[1];
                tj[2] += factor_lj * c.torque_j[2];
            }
            if evflag {
                tally_virial(i, j, nlocal, step, [fx, fy, fz], &g.dx, out);
            }
        }
    }
    stats
}

/// Panics (caught at the C ABI) unless every per-atom input and output array has `nall` rows;
/// the force loops then index j once against `nall` and read the arrays unchecked.
pub(crate) fn assert_equal_lengths(atoms: &AtomArrays, out: &StepOutputs) {
    let nall = atoms.x.len();
    assert!(
        atoms.v.len() == nall && atoms.omega.len() == nall && atoms.radius.len() == nall && atoms.rmass.len() == nall
            && atoms.type_.len() == nall && atoms.mask.len() == nall && out.f.len() == nall && out.torque.len() == nall,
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
        xi: atoms.x[i],
        xj: atoms.x[j],
        vi: atoms.v[i],
        vj: atoms.v[j],
        omegai: atoms.omega[i],
        omegaj: atoms.omega[j],
        radi: atoms.radius[i],
        radj: atoms.radius[j],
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
    let (mut mi, mut mj) = (*atoms.rmass.get_unchecked(i), *atoms.rmass.get_unchecked(j));
    if let Some(mr) = atoms.mass_rigid {
        if *mr.get_unchecked(i) > 0.0 {
            mi = *mr.get_unchecked(i);
        }
        if *mr.get_unchecked(j) > 0.0 {
            mj = *mr.get_unchecked(j);
        }
    }
    let mut meff = mi * mj / (mi + mj);
    if *atoms.mask.get_unchecked(i) & atoms.freeze_groupbit != 0 {
        meff = mj;
    }
    if *atoms.mask.get_unchecked(j) & atoms.freeze_groupbit != 0 {
        meff = mi;
    }
    meff
}

/// Virial of one pair force, as LAMMPS `Pair::ev_tally_xyz`: v = [dx fx, dy fy, dz fz,
/// dx fy, dx fz, dy fz] with dx = x_i - x_j; halves go to owned atoms without newton.
#[inline(always)]
pub(crate) fn tally_virial(i: usize, j: usize, nlocal: usize, step: &StepSettings, f: Vec3, dx: &Vec3, out: &mut StepOutputs) {
    let v = [dx[0] * f[0], dx[1] * f[1], dx[2] * f[2], dx[0] * f[1], dx[0] * f[2], dx[1] * f[2]];
    if step.vflag_global {
        if step.newton_pair {
            for k in 0..6 {
                out.virial[k] += v[k];
            }
        } else {
            if i < nlocal {
                for k in 0..6 {
                    out.virial[k] += 0.5 * v[k];
                }
            }
            if j < nlocal {
                for k in 0..6 {
                    out.virial[k] += 0.5 * v[k];
                }
            }
        }
    }
    if step.vflag_atom {
        if let Some(vatom) = out.vatom.as_deref_mut() {
            if step.newton_pair || i < nlocal {
                for k in 0..6 {
                    vatom[i][k] += 0.5 * v[k];
                }
            }
            if step.newton_pair || j < nlocal {
                for k in 0..6 {
                    vatom[j][k] += 0.5 * v[k];
                }
            }
        }
    }
}
