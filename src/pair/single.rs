//! One pair evaluated on its own, for LAMMPS `Pair::single()` and so for `compute pair/local`.
//!
//! The extra values ("p1", "p2", ... of compute pair/local) follow pair granular's layout, so a
//! deck reads them the same way with either pair style, and then add the contact history:
//!
//! | p     | value                                                        |
//! |-------|--------------------------------------------------------------|
//! | 1-3   | tangential force on i, F_t [force]                            |
//! | 4     | \|F_t\|                                                      |
//! | 5-8   | rolling pseudo-force F_r and its norm (0: no rolling model)   |
//! | 9     | twisting torque M_t (0: no twisting model)                    |
//! | 10-12 | branch vector x_i - x_j [length]                              |
//! | 13-15 | tangential history xi (spring displacement [length], 0 if none) |
//! | 16    | 1: the force is the learned model's, 0: the analytic model's   |
//!
//! With a learned model the values are those of the force that the last force call applied
//! to the pair (the network's where it was trusted, the analytic fallback where not), recorded
//! by the force loop ([`crate::pair::learned::LearnedScratch::applied`]); compute pair/local
//! calls single() after the force call of its step, with the neighbour list of that call. The
//! history is the stored value, left as it is.
//! pair granular's `force` output is F_ntot (elastic plus damping normal force, positive when
//! repulsive) and `fx fy fz` its vector F_ntot n on i. The history is the stored value that the
//! force was computed with (no increment: single() never advances time). As in pair granular,
//! a contact found sliding has its history reset onto the Coulomb limit by single() too (the
//! tangential models do that even without a history update), so that a deck with
//! `compute pair/local` follows the same trajectory with either pair style. (pair granular's
//! single() computes the force again from the velocities of the moment, which after the
//! integrator's second half-step are not those of the force call: with `pair_style gnn none`
//! pair gnn does the same, to agree with it bit for bit.)

use super::atoms::{AtomArrays, NeighborList, NEIGHMASK};
use super::contacts::{analytic_contact, pair_model, AnalyticContact};
use super::learned::LearnedScratch;
use super::table::TypePairTable;
use crate::contact::spec::Slot;
use crate::error::{GnnError, Result};
use crate::history::ContactHistory;

/// Number of extra values of [`single_pair`].
pub const SINGLE_EXTRA: usize = 16;
/// Index (0-based) of the first history value among the extra values.
pub const SINGLE_HISTORY_AT: usize = 12;
/// Index (0-based) of the learned-or-analytic flag among the extra values.
pub const SINGLE_LEARNED_AT: usize = 15;
/// Most history values reported (the tangential slot's first ones).
const SINGLE_HISTORY_MAX: usize = SINGLE_LEARNED_AT - SINGLE_HISTORY_AT;
/// Most history values of one contact (the longest of every slot: 1 normal (JKR's flag), 4
/// tangential, 3 rolling and 1 twisting today).
const HISTORY_MAX: usize = 16;

/// Result of one pair: `fforce` = F_ntot / r (LAMMPS convention) and the extra values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SinglePair {
    pub fforce: f64,
    pub extra: [f64; SINGLE_EXTRA],
}

/// Evaluates the pair (i, j) as the force loop would during a setup call (no history
/// increment; the slip reset of a sliding contact is kept, as pair granular's single() does).
///
/// `hint` remembers the list entry of the last i, so that a caller walking the list in order
/// (as compute pair/local does) finds each i at once.
///
/// # Safety
/// As [`super::compute_analytic`]; `i` and `j` must be below the length of the atom arrays.
#[allow(clippy::too_many_arguments)]
pub unsafe fn single_pair(
    table: &TypePairTable,
    history: &mut ContactHistory,
    atoms: &AtomArrays,
    list: &NeighborList,
    i: usize,
    j: usize,
    factor_lj: f64,
    dt: f64,
    hint: &mut usize,
) -> SinglePair {
    let zero = SinglePair { fforce: 0.0, extra: [0.0; SINGLE_EXTRA] };
    let nall = atoms.x.len();
    assert!(i < nall && j < nall, "single: atom index beyond nall");
    if factor_lj == 0.0 {
        return zero;
    }
    let Some((model, sep)) = pair_model(table, atoms, i, j) else { return zero };
    // only a model in contact beyond touching needs the stored history to tell
    if !model.normal.beyond_contact() && !sep.touching() {
        return zero;
    }

    // Stored history of the pair, found through the list entry of i.
    let hlen = model.history_len();
    assert!(hlen <= HISTORY_MAX, "single: {hlen} history values per contact, at most {HISTORY_MAX} supported");
    let mut hist = [0.0f64; HISTORY_MAX];
    let mut slot = None;
    if hlen > 0 {
        // the force call of this step has normally synced the slots already; sync() itself
        // costs O(list) even then, which per pair would make compute pair/local quadratic
        if history.synced_build() != Some(list.build) {
            history.sync(list.build, &list.shape(), atoms.tag);
        }
        if let Some(ii) = find_entry(list.ilist, i, hint) {
            if let Some(jj) = list.neighbors(i).iter().position(|&jr| (jr & NEIGHMASK) as usize == j) {
                let stride = history.len_per_contact();
                hist[..hlen].copy_from_slice(&history.row(ii)[jj * stride..jj * stride + hlen]);
                slot = Some((ii, jj * stride));
            }
        }
    }
    if !model.in_contact(&sep, &hist[..hlen]) {
        return zero;
    }

    let mut work = hist;
    let AnalyticContact { g, forces: c, .. } = analytic_contact(model, &sep, atoms, i, j, factor_lj, &mut work[..hlen], false, dt);
    // the classic styles' single() leaves the history as it is
    if let (Some((ii, at)), None) = (slot, &model.classic) {
        history.row_mut(ii)[at..at + hlen].copy_from_slice(&work[..hlen]);
    }

    let mut extra = [0.0; SINGLE_EXTRA];
    extra[..3].copy_from_slice(&c.ft);
    extra[3] = (c.ft[0] * c.ft[0] + c.ft[1] * c.ft[1] + c.ft[2] * c.ft[2]).sqrt();
    extra[4..7].copy_from_slice(&c.fr);
    extra[7] = (c.fr[0] * c.fr[0] + c.fr[1] * c.fr[1] + c.fr[2] * c.fr[2]).sqrt();
    extra[8] = c.twist;
    extra[9..12].copy_from_slice(&g.dx);
    let xi = model.slot_history_ref(Slot::Tangential, &hist[..hlen]);
    let nxi = xi.len().min(SINGLE_HISTORY_MAX);
    extra[SINGLE_HISTORY_AT..SINGLE_HISTORY_AT + nxi].copy_from_slice(&xi[..nxi]);
    SinglePair { fforce: c.fn_total * g.rinv, extra }
}

/// The list entry `ii` with `ilist[ii] == i`, trying `hint` and `hint + 1` before a scan.
fn find_entry(ilist: &[i32], i: usize, hint: &mut usize) -> Option<usize> {
    for cand in [*hint, *hint + 1] {
        if ilist.get(cand).is_some_and(|&v| v as usize == i) {
            *hint = cand;
            return Some(cand);
        }
    }
    let ii = ilist.iter().position(|&v| v as usize == i)?;
    *hint = ii;
    Some(ii)
}

/// The pair (i, j) as the last force call of a learned model applied it (see the module
/// documentation): the recorded F_ntot / r, F_t, branch vector and learned flag, the stored
/// history. A pair that call found not touching gives zeros, as [`single_pair`] does; a record
/// of another neighbour list or other atoms is refused.
///
/// # Safety
/// As [`single_pair`].
#[allow(clippy::too_many_arguments)]
pub unsafe fn single_applied(
    table: &TypePairTable,
    history: &ContactHistory,
    record: &LearnedScratch,
    atoms: &AtomArrays,
    list: &NeighborList,
    i: usize,
    j: usize,
    factor_lj: f64,
    hint: &mut usize,
) -> Result<SinglePair> {
    let mut out = SinglePair { fforce: 0.0, extra: [0.0; SINGLE_EXTRA] };
    let nall = atoms.x.len();
    assert!(i < nall && j < nall, "single: atom index beyond nall");
    if factor_lj == 0.0 {
        return Ok(out);
    }
    let Some((model, _)) = pair_model(table, atoms, i, j) else { return Ok(out) };
    let refuse = |why: String| Err(GnnError::State(format!("compute pair/local with a learned model: {why}")));
    let Some(ii) = find_entry(list.ilist, i, hint) else { return refuse(format!("atom {i} is not in the neighbour list")) };
    let Some(jj) = list.neighbors(i).iter().position(|&jr| (jr & NEIGHMASK) as usize == j) else {
        return refuse(format!("the pair ({i}, {j}) is not in the neighbour list"));
    };
    let a = match record.applied(list.build, atoms.nlocal, nall, ii, jj, i, j) {
        Ok(Some(a)) => a,
        Ok(None) => return Ok(out),
        Err(why) => return refuse(why),
    };
    out.fforce = a.fn_total * a.rinv;
    out.extra[..3].copy_from_slice(&a.ft);
    out.extra[3] = (a.ft[0] * a.ft[0] + a.ft[1] * a.ft[1] + a.ft[2] * a.ft[2]).sqrt();
    out.extra[4..7].copy_from_slice(&a.fr);
    out.extra[7] = (a.fr[0] * a.fr[0] + a.fr[1] * a.fr[1] + a.fr[2] * a.fr[2]).sqrt();
    out.extra[8] = a.twist;
    out.extra[9..12].copy_from_slice(&a.dx);
    let hlen = model.history_len();
    if hlen > 0 && history.synced_build() == Some(list.build) {
        let stride = history.len_per_contact();
        let xi = model.slot_history_ref(Slot::Tangential, &history.row(ii)[jj * stride..jj * stride + hlen]);
        let nxi = xi.len().min(SINGLE_HISTORY_MAX);
        out.extra[SINGLE_HISTORY_AT..SINGLE_HISTORY_AT + nxi].copy_from_slice(&xi[..nxi]);
    }
    out.extra[SINGLE_LEARNED_AT] = a.learned as u8 as f64;
    Ok(out)
}
