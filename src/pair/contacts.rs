//! The one walk over the half neighbour list that every force path shares: special-bond weight,
//! type pair and its analytic model, separation, history reset of a pair that no longer touches,
//! contact geometry and the analytic force (which advances the contact history). The analytic
//! force loop accumulates what it yields; the learned one collects it for the network.

use super::atoms::{assert_equal_lengths, neighbor_entry, pair_state, AtomArrays, ForceCall, StepOutputs};
use super::table::TypePairTable;
use crate::contact::{evaluate_pair, separation, ContactForces, ContactGeometry, ContactModel, Separation};
use crate::history::ContactHistory;

/// Counts of one walk.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Neighbour pairs examined.
    pub pairs: u64,
    /// Pairs in contact, each counted once: with `newton off` a contact between an owned atom
    /// and a ghost is listed by both owners (on one rank for a periodic image, or on two ranks),
    /// and counts for the one of lower atom ID.
    pub contacts: u64,
}

/// Where a contact sits in the neighbour list, and whether it is the one listing of it that
/// counts (see [`StepStats::contacts`]).
#[derive(Clone, Copy, Debug)]
pub struct ListSlot {
    /// Entry of i in the list (`ilist[ii] == i`) and index of j among its neighbours.
    pub ii: u32,
    pub jj: u32,
    pub counted: bool,
}

/// Whether the listing (i, j) of a contact is the one that counts: always with `newton on`
/// (each pair is listed once), else when j is owned or i has the lower atom ID (the position
/// decides between two images of one atom).
///
/// # Safety
/// As [`pair_model`].
#[inline(always)]
pub(crate) unsafe fn counted(atoms: &AtomArrays, newton_pair: bool, i: usize, j: usize) -> bool {
    if newton_pair || j < atoms.nlocal {
        return true;
    }
    let (ti, tj) = (*atoms.tag.get_unchecked(i), *atoms.tag.get_unchecked(j));
    ti < tj || (ti == tj && atoms.x.get_unchecked(i) < atoms.x.get_unchecked(j))
}

/// One touching pair of the list as its analytic model computes it.
#[derive(Clone, Copy, Debug)]
pub struct AnalyticContact<'m> {
    /// Atom indices (owned i, owned or ghost j).
    pub i: usize,
    pub j: usize,
    /// Special-bond weight of the pair (`special_lj`, never 0 here).
    pub factor_lj: f64,
    pub model: &'m ContactModel,
    pub g: ContactGeometry,
    /// The analytic force and torques, computed with the history as stored before this step.
    pub forces: ContactForces,
}

/// The analytic model of the type pair of atoms i and j; None when the pair has no model.
///
/// # Safety
/// `i` and `j` must be below the length of the per-atom arrays.
#[inline(always)]
pub(crate) unsafe fn type_pair_model<'m>(table: &'m TypePairTable, atoms: &AtomArrays, i: usize, j: usize) -> Option<&'m ContactModel> {
    table.model(*atoms.type_.get_unchecked(i) as usize, *atoms.type_.get_unchecked(j) as usize)
}

/// The separation of atoms i and j.
///
/// # Safety
/// As [`type_pair_model`].
#[inline(always)]
pub(crate) unsafe fn pair_separation(atoms: &AtomArrays, i: usize, j: usize) -> Separation {
    separation(atoms.x.get_unchecked(i), atoms.x.get_unchecked(j), *atoms.radius.get_unchecked(i), *atoms.radius.get_unchecked(j))
}

/// The analytic model of the type pair of atoms i and j and their separation; None when the
/// pair has no model.
///
/// # Safety
/// As [`type_pair_model`].
#[inline(always)]
pub(crate) unsafe fn pair_model<'m>(table: &'m TypePairTable, atoms: &AtomArrays, i: usize, j: usize) -> Option<(&'m ContactModel, Separation)> {
    let model = type_pair_model(table, atoms, i, j)?;
    Some((model, pair_separation(atoms, i, j)))
}

/// The atom index j and special-bond weight of the list entry `jraw`; None when special bonds
/// exclude the pair. `nall` is the length of the per-atom arrays (checked equal); j is checked
/// to be below it.
#[inline(always)]
pub(crate) fn listed_neighbor(special_lj: &[f64; 4], nall: usize, jraw: i32) -> Option<(usize, f64)> {
    let (j, factor_lj) = neighbor_entry(jraw, special_lj);
    if factor_lj == 0.0 {
        return None;
    }
    // One range check for all per-atom arrays of j (checked equal in length by the caller).
    assert!(j < nall, "neighbour index {j} beyond nall {nall}");
    Some((j, factor_lj))
}

/// The list entry `jraw` of atom i, as both force loops read it: j, its special-bond weight,
/// the analytic model of the pair and the separation; None when special bonds exclude the pair
/// or its type pair has no model. `nall` is the length of the per-atom arrays (checked equal).
///
/// # Safety
/// As [`pair_model`] for `i`.
#[inline(always)]
pub(crate) unsafe fn listed_pair<'m>(table: &'m TypePairTable, atoms: &AtomArrays, special_lj: &[f64; 4], nall: usize, i: usize, jraw: i32) -> Option<(usize, f64, &'m ContactModel, Separation)> {
    let (j, factor_lj) = listed_neighbor(special_lj, nall, jraw)?;
    let (model, sep) = pair_model(table, atoms, i, j)?;
    Some((j, factor_lj, model, sep))
}

/// The start of a walk over the list of `call`: `history` synced with the list, the per-atom
/// arrays and the outputs checked to have one row per atom; gives the history values per
/// contact, the length of the per-atom arrays (nall), and the store's row offsets and values.
///
/// # Safety
/// As [`for_each_contact`].
#[inline(always)]
pub(crate) unsafe fn begin_walk<'h>(history: &'h mut ContactHistory, call: &ForceCall, out: &StepOutputs) -> (usize, usize, &'h [usize], &'h mut [f64]) {
    let hlen = history.len_per_contact();
    history.sync(call.list.build, &call.list.shape(), call.atoms.tag);
    assert_equal_lengths(&call.atoms, out);
    let (offsets, values) = history.slots_mut();
    (hlen, call.atoms.x.len(), offsets, values)
}

/// Whether some value of `hist` is not zero (the sign bit left out: -0.0 is zero; NaN is not),
/// without a branch per value.
#[inline(always)]
pub(crate) fn history_held(hist: &[f64]) -> bool {
    hist.iter().fold(0u64, |any, h| any | (h.to_bits() << 1)) != 0
}

/// Forgets the history of a pair that does not touch (writing only where it is not zero, so
/// that the storage of pairs that never touched stays untouched).
#[inline(always)]
pub(crate) fn clear_history(hist: &mut [f64]) {
    // one test for the common case, a history all zero
    if !history_held(hist) {
        return;
    }
    for h in hist.iter_mut() {
        if *h != 0.0 {
            *h = 0.0;
        }
    }
}

/// The analytic force of the touching pair (i, j) with separation `sep`, advancing `history` (the
/// model's [`ContactModel::history_len`] values) when `step.history_update`.
///
/// # Safety
/// As [`pair_model`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn analytic_contact<'m>(model: &'m ContactModel, sep: &Separation, atoms: &AtomArrays, i: usize, j: usize, factor_lj: f64, history: &mut [f64], history_update: bool, dt: f64) -> AnalyticContact<'m> {
    let state = pair_state(atoms, i, j);
    let g = model.contact_geometry_step(&state, sep, dt);
    let forces = evaluate_pair(model, &state, sep, &g, history, history_update, dt);
    AnalyticContact { i, j, factor_lj, model, g, forces }
}

/// Walks every pair of the half list of `call` (after syncing `history` with it): pairs excluded by
/// special bonds or without a model are skipped, pairs not in contact (not touching, or for JKR
/// stretched beyond the pull-off distance) have their history zeroed, and every touching pair is evaluated by its analytic model and handed to `visit`
/// with its history as stored after this step's update, its place in the list and the output
/// arrays (checked to have one row per atom).
///
/// # Safety
/// `list.firstneigh[i]` must point to `list.numneigh[i]` valid neighbour indices below the
/// length of the atom arrays, for every `i` in `list.ilist`.
#[inline(always)]
pub unsafe fn for_each_contact<'m>(table: &'m TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs, mut visit: impl FnMut(&AnalyticContact<'m>, &[f64], ListSlot, &mut StepOutputs)) -> StepStats {
    let ForceCall { atoms, list, step } = call;
    let hlen = history.len_per_contact();
    history.sync(list.build, &list.shape(), atoms.tag);
    let nall = atoms.x.len();
    assert_equal_lengths(atoms, out);
    let mut stats = StepStats::default();
    for (ii, &i) in list.ilist.iter().enumerate() {
        let i = i as usize;
        assert!(i < nall, "list atom {i} beyond nall {nall}");
        let hrow = history.row_mut(ii);
        for (jj, &jraw) in list.neighbors(i).iter().enumerate() {
            stats.pairs += 1;
            let Some((j, factor_lj, model, sep)) = listed_pair(table, atoms, &step.special_lj, nall, i, jraw) else { continue };
            let hist = &mut hrow[jj * hlen..(jj + 1) * hlen];
            if !model.in_contact(&sep, hist) {
                clear_history(hist);
                continue;
            }
            model.mark_in_contact(hist);
            let counted = counted(atoms, step.newton_pair, i, j);
            stats.contacts += counted as u64;
            let c = analytic_contact(model, &sep, atoms, i, j, factor_lj, &mut hist[..model.history_len()], step.history_update, step.dt);
            visit(&c, hist, ListSlot { ii: ii as u32, jj: jj as u32, counted }, out);
        }
    }
    stats
}
