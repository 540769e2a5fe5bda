//! The force loop of `pair_style gnn none`: every contact of the half neighbour list computed by
//! the analytic model of its type pair, accumulated into LAMMPS's force, torque and virial arrays
//! in the same order as `PairGranular::compute`, so that results agree to the last bit.

use super::accumulate::accumulate;
use super::atoms::{ForceCall, StepOutputs};
use super::contacts::{for_each_contact, StepStats};
use super::table::TypePairTable;
use crate::history::ContactHistory;

/// Computes all contacts with the analytic models of their type pairs.
///
/// # Safety
/// `list.firstneigh[i]` must point to `list.numneigh[i]` valid neighbour indices below the
/// length of the atom arrays, for every `i` in `list.ilist`.
pub unsafe fn compute_analytic(table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> StepStats {
    let (nlocal, step) = (call.atoms.nlocal, &call.step);
    for_each_contact(table, history, call, out, |c, _, _, out| {
        accumulate(c.i, c.j, nlocal, c.factor_lj, &c.forces, &c.g.dx, step, out);
    })
}
