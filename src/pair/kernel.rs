//! The force loop of `pair_style gnn none`: every contact of the half neighbour list computed by
//! the analytic model of its type pair, accumulated into LAMMPS's force, torque and virial arrays
//! in the same order as `PairGranular::compute`, so that results agree to the last bit.

use super::accumulate::accumulate;
use super::atoms::{AtomArrays, NeighborList, StepOutputs, StepSettings};
use super::contacts::{for_each_contact, StepStats};
use crate::contact::ContactModel;
use crate::history::ContactHistory;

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
    let nlocal = atoms.nlocal;
    for_each_contact(models, ntypes, history, atoms, list, step, out, |c, _, out| {
        accumulate(c.i, c.j, nlocal, c.factor_lj, &c.forces, &c.g.dx, step, out);
    })
}
