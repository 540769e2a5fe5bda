//! Accumulation of one contact's force, torques and virial into LAMMPS's arrays, in the order
//! and with the arithmetic of `PairGranular::compute` (so that pair gnn none agrees to the bit).

use super::atoms::{StepOutputs, StepSettings};
use crate::contact::vec3::Vec3;
use crate::contact::ContactForces;

/// Adds `factor_lj` times the force (on i; its negative on j) and torques of `load` to atoms i
/// and j (j only with newton or when j is owned), and
/// its virial with branch vector `dx` = x_i - x_j.
///
/// # Safety
/// `i` and `j` must be below the length of the output arrays.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn accumulate(i: usize, j: usize, nlocal: usize, factor_lj: f64, load: &ContactForces, dx: &Vec3, step: &StepSettings, out: &mut StepOutputs) {
    let f = [factor_lj * load.force[0], factor_lj * load.force[1], factor_lj * load.force[2]];
    let fi = out.f.get_unchecked_mut(i);
    fi[0] += f[0];
    fi[1] += f[1];
    fi[2] += f[2];
    let ti = out.torque.get_unchecked_mut(i);
    ti[0] += factor_lj * load.torque_i[0];
    ti[1] += factor_lj * load.torque_i[1];
    ti[2] += factor_lj * load.torque_i[2];
    if step.newton_pair || j < nlocal {
        let fj = out.f.get_unchecked_mut(j);
        fj[0] -= f[0];
        fj[1] -= f[1];
        fj[2] -= f[2];
        let tj = out.torque.get_unchecked_mut(j);
        tj[0] += factor_lj * load.torque_j[0];
        tj[1] += factor_lj * load.torque_j[1];
        tj[2] += factor_lj * load.torque_j[2];
    }
    if step.vflag_global || step.vflag_atom {
        tally_virial(i, j, nlocal, step, f, dx, out);
    }
}

/// Virial of one pair force, as LAMMPS `Pair::ev_tally_xyz`: v = [dx fx, dy fy, dz fz,
/// dx fy, dx fz, dy fz] with dx = x_i - x_j; halves go to owned atoms without newton.
#[inline(always)]
fn tally_virial(i: usize, j: usize, nlocal: usize, step: &StepSettings, f: Vec3, dx: &Vec3, out: &mut StepOutputs) {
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

/// Adds the heat flow `dq` [power] of contact (i, j) into i to i's heatflow and subtracts it from
/// j's (j only with newton or when j is owned), as `PairGranular::compute` does: without the
/// special-bond weight, which pair granular does not apply to heat.
///
/// # Safety
/// `i` and `j` must be below the length of `heatflow`.
#[inline(always)]
pub(crate) unsafe fn accumulate_heat(i: usize, j: usize, nlocal: usize, dq: f64, newton_pair: bool, heatflow: &mut [f64]) {
    *heatflow.get_unchecked_mut(i) += dq;
    if newton_pair || j < nlocal {
        *heatflow.get_unchecked_mut(j) -= dq;
    }
}
