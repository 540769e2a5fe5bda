//! The force loop of `pair_style gnn none`: every contact of the half neighbour list computed by
//! the analytic model of its type pair, accumulated into LAMMPS's force, torque and virial arrays
//! in the same order as `PairGranular::compute`, so that results agree to the last bit.
//!
//! The loop runs in blocks of [`BLOCK`] touching contacts and in stages: the walk over the list
//! (which pairs touch), then the block's contact geometries, then its normal forces, then the
//! tangential forces (which advance the history) and the accumulation, contact by contact in
//! list order. Each contact's arithmetic is that of [`crate::contact::evaluate`] and the forces
//! are added in the same order, so the numbers are those of one contact after the other; but
//! each stage is a short loop over independent contacts without the walk's unpredictable
//! branches (touching or not), so that the CPU overlaps the chains of square roots and
//! divisions of several contacts instead of waiting for each in turn (and losing the work in
//! flight at every mispredicted branch).
//!
//! A table whose type pairs all have one of the common models (hooke, hertz or hertz/material,
//! any damping, linear_history or mindlin, no rolling, twisting, heat or synchronized_verlet:
//! [`crate::contact::lanes`]) runs the vectorised law instead: the walk writes each touching
//! contact into a block of 32 as structure of arrays, the law computes the block on f64 vectors
//! (AVX-512 where the CPU has it), and the forces are accumulated in list order, with the same
//! numbers (tested bit for bit against the contact-by-contact loop).
//!
//! When some type pair conducts heat (`heat radius` or `heat area`), the loop is compiled a
//! second time with the heat flow of every contact added to LAMMPS's `heatflow`; a scene without
//! heat runs the loop without any heat work.

use super::accumulate::{accumulate, accumulate_heat};
use super::atoms::{pair_masses, pair_state, AtomArrays, ForceCall, StepOutputs, StepSettings};
use super::contacts::{begin_walk, clear_history, counted, history_held, listed_neighbor, listed_pair, pair_separation, type_pair_model, AnalyticContact, ListSlot, StepStats};
use super::table::TypePairTable;
use crate::contact::lanes::{self, LaneBlock, LaneKind, LaneTwisting, LANE_BLOCK};
use crate::contact::spec::Slot;
use crate::contact::vec3::sub3;
use crate::contact::{normal_part, tangential_part, ContactForces, ContactGeometry, ContactModel, NormalPart, Separation};
use crate::history::ContactHistory;
use std::mem::MaybeUninit;

/// Touching contacts per block.
pub const BLOCK: usize = 32;

/// A touching contact found by the walk.
#[derive(Clone, Copy)]
struct Found<'m> {
    i: usize,
    j: usize,
    factor_lj: f64,
    model: &'m ContactModel,
    sep: Separation,
    /// Start of its history values in the store (0 without history).
    hist: usize,
}

/// The stages of `found[..n]`: geometry, normal forces, then tangential forces and
/// accumulation (and with `HEAT` the heat flows, from the temperatures `temperature`).
///
/// # Safety
/// The first `n` entries of `found` must have been written; as [`compute_analytic`]; with
/// `HEAT`, `temperature` and `out.heatflow` hold `nall` values.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn flush<const HEAT: bool>(found: &[MaybeUninit<Found>; BLOCK], geom: &mut [MaybeUninit<ContactGeometry>; BLOCK], normal: &mut [NormalPart; BLOCK], n: usize, values: &mut [f64], atoms: &AtomArrays, temperature: &[f64], step: &StepSettings, out: &mut StepOutputs) {
    // SAFETY (all three loops): the first n entries of `found` were written by the walk, those
    // of `geom` by the first loop.
    for (f, g) in found[..n].iter().zip(&mut geom[..n]) {
        let f = f.assume_init_ref();
        g.write(f.model.contact_geometry_step(&pair_state(atoms, f.i, f.j), &f.sep, step.dt));
    }
    for ((f, g), nf) in found[..n].iter().zip(&geom[..n]).zip(&mut normal[..n]) {
        *nf = normal_part(f.assume_init_ref().model, g.assume_init_ref());
    }
    for ((f, g), nf) in found[..n].iter().zip(&geom[..n]).zip(&normal[..n]) {
        let (f, g) = (f.assume_init_ref(), g.assume_init_ref());
        let hist = &mut values[f.hist..f.hist + f.model.history_len()];
        match &f.model.classic {
            // a classic law computes the whole contact in its own arithmetic, special-bond
            // weight included
            Some(law) => {
                let forces = law.contact(&pair_state(atoms, f.i, f.j), &f.sep, f.factor_lj, hist, step.history_update, step.dt);
                accumulate(f.i, f.j, atoms.nlocal, 1.0, &forces, &g.dx, step, out);
            }
            None => {
                let forces = tangential_part(f.model, g, nf, hist, step.history_update, step.dt);
                accumulate(f.i, f.j, atoms.nlocal, f.factor_lj, &forces, &g.dx, step, out);
                if HEAT {
                    let dq = f.model.heat.flow(g.contact_radius, *temperature.get_unchecked(f.i), *temperature.get_unchecked(f.j));
                    if let Some(heatflow) = out.heatflow.as_deref_mut() {
                        accumulate_heat(f.i, f.j, atoms.nlocal, dq, step.newton_pair, heatflow);
                    }
                }
            }
        }
    }
}

/// Computes all contacts with the analytic models of their type pairs (and their heat flows when
/// some type pair conducts heat: the atoms must then carry the temperature and the outputs the
/// heatflow).
///
/// # Safety
/// `list.firstneigh[i]` must point to `list.numneigh[i]` valid neighbour indices below the
/// length of the atom arrays, for every `i` in `list.ilist`.
pub unsafe fn compute_analytic(table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> StepStats {
    if let Some(kind) = table.lane_kind() {
        // no type pair conducts heat (LaneLaw::of); the walk of a kind without rolling and
        // twisting resistance does not read or write their histories
        return if kind.has_resistance() { compute_lanes::<true>(kind, table, history, call, out) } else { compute_lanes::<false>(kind, table, history, call, out) };
    }
    if table.conducts_heat() {
        assert!(call.atoms.temperature.is_some() && out.heatflow.is_some(), "a heat model needs the per-atom temperature and heatflow");
        compute_blocks::<true>(table, history, call, out)
    } else {
        compute_blocks::<false>(table, history, call, out)
    }
}

/// [`compute_analytic`] with (`HEAT`) or without heat flows.
///
/// # Safety
/// As [`compute_analytic`].
unsafe fn compute_blocks<const HEAT: bool>(table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> StepStats {
    let ForceCall { atoms, list, step } = call;
    let temperature = if HEAT { atoms.temperature.unwrap_or(&[]) } else { &[] };
    let (hlen, nall, offsets, values) = begin_walk(history, call, out);
    let mut stats = StepStats::default();
    let mut found: [MaybeUninit<Found>; BLOCK] = [const { MaybeUninit::uninit() }; BLOCK];
    let mut geom: [MaybeUninit<ContactGeometry>; BLOCK] = [const { MaybeUninit::uninit() }; BLOCK];
    let mut normal = [NormalPart::default(); BLOCK];
    let mut n = 0;
    for (ii, &i) in list.ilist.iter().enumerate() {
        let i = i as usize;
        assert!(i < nall, "list atom {i} beyond nall {nall}");
        // the history of entry ii: slots offsets[ii].. (none stored when hlen == 0)
        let neighbors = list.neighbors(i);
        let h0 = if hlen > 0 {
            assert!(offsets[ii + 1] - offsets[ii] == neighbors.len(), "history row {ii} matches the list");
            offsets[ii] * hlen
        } else {
            0
        };
        for (jj, &jraw) in neighbors.iter().enumerate() {
            stats.pairs += 1;
            let Some((j, factor_lj, model, sep)) = listed_pair(table, atoms, &step.special_lj, nall, i, jraw) else { continue };
            let hist = h0 + jj * hlen;
            let h = &mut values[hist..hist + hlen];
            if !model.in_contact(&sep, h) {
                clear_history(h);
                continue;
            }
            model.mark_in_contact(h);
            stats.contacts += counted(atoms, step.newton_pair, i, j) as u64;
            found[n].write(Found { i, j, factor_lj, model, sep, hist });
            n += 1;
            if n == BLOCK {
                flush::<HEAT>(&found, &mut geom, &mut normal, n, values, atoms, temperature, step, out);
                n = 0;
            }
        }
    }
    flush::<HEAT>(&found, &mut geom, &mut normal, n, values, atoms, temperature, step, out);
    stats
}

/// A touching contact waiting in a lane block for the law and its sink.
#[derive(Clone, Copy)]
pub(crate) struct Waiting<'m> {
    pub i: usize,
    pub j: usize,
    pub factor_lj: f64,
    /// The start of its history in the values of the walk's span ([`LaneSpan`]), and there its
    /// tangential history and (for a kind with the resistance) its rolling and twisting
    /// histories (set once the block is full).
    pub hist: usize,
    xi: usize,
    xr: usize,
    phi: usize,
    /// Its model (set once the block is full).
    pub model: Option<&'m ContactModel>,
    /// Its place in the list.
    pub slot: ListSlot,
}

// not inlined into compute_analytic: inlined, it changed how the compiler laid out the
// contact-by-contact loop beside it, which ran 10-20% slower (bench_pair.sh, hertz_roll)
crate::wide::wide_dispatch! {
    /// [`compute_analytic`] for a table whose models all have the lane kind `kind`: every touching
    /// contact's inputs go into a [`LaneBlock`]; when it is full (and at the end) the vectorised
    /// law computes the block, and each contact's tangential history is stored and its forces
    /// accumulated, contact by contact in list order (the numbers of the contact-by-contact loop,
    /// tested bit for bit).
    ///
    /// # Safety
    /// As [`compute_analytic`]; every model of `table` has a lane law of kind `kind`.
    ///
    /// The walk and the accumulation are compiled for AVX-512 and AVX2 too, picked at run time:
    /// the same values (IEEE operations, and Rust fuses no multiply-add on its own).
    #[inline(never)]
    unsafe fn compute_lanes / compute_lanes_avx512 / compute_lanes_avx2 => compute_lanes_any <const RESIST: bool> (kind: LaneKind, table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> StepStats
}

#[inline(always)]
unsafe fn compute_lanes_any<const RESIST: bool>(kind: LaneKind, table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> StepStats {
    let (nlocal, step) = (call.atoms.nlocal, &call.step);
    let span = LaneSpan::whole(history, call, out);
    walk_lanes::<RESIST, false, StepOutputs>(kind, table, span, call, out, |b, waiting, _, out| {
        for (k, w) in waiting.iter().enumerate() {
            let v3 = |a: &[[f64; LANE_BLOCK]; 3]| [a[0][k], a[1][k], a[2][k]];
            // accumulate reads the force and the torques only
            let forces = ContactForces { force: v3(&b.force), torque_i: v3(&b.torque_i), torque_j: v3(&b.torque_j), fn_total: 0.0, ft: [0.0; 3], fr: [0.0; 3], twist: 0.0 };
            accumulate(w.i, w.j, nlocal, w.factor_lj, &forces, &v3(&b.input.dx), step, out);
        }
    })
}

/// [`for_each_contact`](super::contacts::for_each_contact) on the lane law when every type pair
/// has one of one kind (the same contacts, geometries, forces and histories, bit for bit, handed
/// to `visit` in list order, a block of contacts at a time); the contact-by-contact walk
/// otherwise.
///
/// # Safety
/// As [`compute_analytic`].
#[inline(always)]
pub(crate) unsafe fn for_each_analytic_contact<'m>(table: &'m TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs, visit: impl FnMut(&AnalyticContact<'m>, &[f64], ListSlot, &mut StepOutputs)) -> StepStats {
    match table.lane_kind() {
        Some(kind) if kind.has_resistance() => visit_lanes::<true>(kind, table, history, call, out, visit),
        Some(kind) => visit_lanes::<false>(kind, table, history, call, out, visit),
        None => super::contacts::for_each_contact(table, history, call, out, visit),
    }
}

/// [`for_each_analytic_contact`] on the lane law of kind `kind` (`RESIST`: it has the rolling or
/// twisting resistance).
#[inline(always)]
unsafe fn visit_lanes<'m, const RESIST: bool>(kind: LaneKind, table: &'m TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs, mut visit: impl FnMut(&AnalyticContact<'m>, &[f64], ListSlot, &mut StepOutputs)) -> StepStats {
    let span = LaneSpan::whole(history, call, out);
    walk_lanes::<RESIST, true, StepOutputs>(kind, table, span, call, out, |b, waiting, stored, out| {
        for (k, w) in waiting.iter().enumerate() {
            let v3 = |a: &[[f64; LANE_BLOCK]; 3]| [a[0][k], a[1][k], a[2][k]];
            let (x, d) = (&b.input, &b.detail);
            // SAFETY: the walk sets the model of every waiting contact.
            let model = w.model.unwrap_unchecked();
            // contact_geometry_step's relative rotation, computed where the model reads it
            let relrot = if model.geometry.relative_rotation { sub3(&v3(&x.wi), &v3(&x.wj)) } else { [0.0; 3] };
            let nx = v3(&d.nx);
            let g = ContactGeometry {
                dx: v3(&x.dx),
                r: d.r[k],
                rinv: d.rinv[k],
                delta: d.delta[k],
                reff: d.reff[k],
                dr: d.dr[k],
                nx,
                nx_full: nx,
                vnnr: d.vnnr[k],
                vtr: v3(&d.vtr),
                contact_radius: d.contact_radius[k],
                relrot,
                meff: d.meff[k],
                radi: x.radi[k],
                radj: x.radj[k],
            };
            let forces = ContactForces { force: v3(&b.force), torque_i: v3(&b.torque_i), torque_j: v3(&b.torque_j), fn_total: d.fn_total[k], ft: v3(&d.ft), fr: v3(&d.fr), twist: d.twist[k] };
            let c = AnalyticContact { i: w.i, j: w.j, factor_lj: w.factor_lj, model, g, forces };
            visit(&c, stored.of(w), w.slot, out);
        }
    })
}

/// The lane walk for a table whose models all have a lane law of one kind: `sink` gets each
/// block of touching contacts after the law (the block with its [`lanes::LaneDetail`], its
/// contacts in list order, their histories as stored, the outputs), as
/// [`for_each_analytic_contact`] hands them one by one. None (and nothing done) for a table
/// without a lane kind.
///
/// # Safety
/// As [`compute_analytic`].
#[inline(always)]
pub(crate) unsafe fn for_each_lane_block<'m>(table: &'m TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs, sink: impl FnMut(&LaneBlock, &[Waiting<'m>], Stored, &mut StepOutputs)) -> Option<StepStats> {
    table.lane_kind()?;
    let span = LaneSpan::whole(history, call, out);
    for_each_lane_block_in(table, span, call, out, sink)
}

/// [`for_each_lane_block`] over a span of the list's entries ([`LaneSpan`]), with `ctx` handed
/// to `sink` (the outputs, or a thread's own buffers when spans run on several threads: the
/// walk writes only the span's histories).
///
/// # Safety
/// As [`compute_analytic`]; `span` is of `call`'s list.
#[inline(always)]
pub(crate) unsafe fn for_each_lane_block_in<'m, C>(table: &'m TypePairTable, span: LaneSpan, call: &ForceCall, ctx: &mut C, sink: impl FnMut(&LaneBlock, &[Waiting<'m>], Stored, &mut C)) -> Option<StepStats> {
    match table.lane_kind() {
        Some(kind) if kind.has_resistance() => Some(walk_lanes::<true, true, C>(kind, table, span, call, ctx, sink)),
        Some(kind) => Some(walk_lanes::<false, true, C>(kind, table, span, call, ctx, sink)),
        None => None,
    }
}

/// A span of the neighbour list's entries (`ii` in `entries`) with the contact histories of
/// their pairs, which the store holds from value `offsets[entries.start] * hlen` to
/// `offsets[entries.end] * hlen`: spans that do not overlap can be walked on different threads.
pub(crate) struct LaneSpan<'h> {
    hlen: usize,
    nall: usize,
    offsets: &'h [usize],
    entries: std::ops::Range<usize>,
    values: &'h mut [f64],
}

impl<'h> LaneSpan<'h> {
    /// The whole list of `call`, with the history aligned with it first.
    ///
    /// # Safety
    /// As [`compute_analytic`].
    pub unsafe fn whole(history: &'h mut ContactHistory, call: &ForceCall, out: &StepOutputs) -> Self {
        let (hlen, nall, offsets, values) = begin_walk(history, call, out);
        LaneSpan { hlen, nall, offsets, entries: 0..call.list.ilist.len(), values }
    }

    /// Whether the span has no entry.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Neighbour pairs listed in the span.
    pub fn pairs(&self) -> usize {
        self.offsets[self.entries.end] - self.offsets[self.entries.start]
    }

    /// The span cut at the first entry from which at least `pairs` pairs are listed before it
    /// (the whole span and an empty one when it lists fewer).
    pub fn split_after_pairs(self, pairs: usize) -> (Self, Self) {
        let (a, b) = (self.entries.start, self.entries.end);
        let target = self.offsets[a] + pairs;
        let mid = a + self.offsets[a..b].partition_point(|&o| o < target);
        let (head, tail) = self.values.split_at_mut((self.offsets[mid] - self.offsets[a]) * self.hlen);
        (LaneSpan { values: head, entries: a..mid, ..self }, LaneSpan { values: tail, entries: mid..b, ..self })
    }
}

/// The walk of the lane law over the list of `call` (kind `kind`; `RESIST`: it has the rolling
/// or twisting resistance; `DETAIL`: the law also gives each contact's [`lanes::LaneDetail`]):
/// pairs excluded by special bonds or without a model are skipped, pairs that do not touch have
/// their history cleared, and the touching ones go into a [`LaneBlock`]. When it is full (and
/// at the end) the law computes the block, each contact's histories are stored and `sink` gets
/// the block (the block, its contacts in list order, their histories as stored, the outputs).
///
/// # Safety
/// As [`compute_analytic`]; every model of `table` has a lane law of kind `kind`.
#[inline(always)]
unsafe fn walk_lanes<'m, const RESIST: bool, const DETAIL: bool, C>(
    kind: LaneKind,
    table: &'m TypePairTable,
    span: LaneSpan,
    call: &ForceCall,
    ctx: &mut C,
    mut sink: impl FnMut(&LaneBlock, &[Waiting<'m>], Stored, &mut C),
) -> StepStats {
    let ForceCall { atoms, list, step } = call;
    let LaneSpan { hlen, nall, offsets, entries, values } = span;
    // the span's histories start at this value of the store (Waiting::hist counts from there)
    let base = offsets[entries.start] * hlen;
    let complete = table.is_complete();
    let mut stats = StepStats::default();
    let mut block = LaneBlock::default();
    let slot = ListSlot { ii: 0, jj: 0, counted: false };
    let mut waiting = [Waiting { i: 0, j: 0, factor_lj: 0.0, hist: 0, xi: 0, xr: 0, phi: 0, model: None, slot }; LANE_BLOCK];
    let (rolling, twisting) = (RESIST && kind.rolling, RESIST && kind.twisting != LaneTwisting::None);
    // The walk resumes where the last block ended (entry ii of the list, neighbour jj), so that
    // the law and the sink have one call site each.
    let (mut ii, mut jj) = (entries.start, 0);
    loop {
        let mut n = 0;
        while ii < entries.end && n < LANE_BLOCK {
            let i = list.ilist[ii] as usize;
            assert!(i < nall, "list atom {i} beyond nall {nall}");
            let neighbors = list.neighbors(i);
            // every lane model has the tangential history (3 values at least)
            assert!(offsets[ii + 1] - offsets[ii] == neighbors.len(), "history row {ii} matches the list");
            let h0 = offsets[ii] * hlen - base;
            while jj < neighbors.len() && n < LANE_BLOCK {
                let (k, jraw) = (jj, neighbors[jj]);
                jj += 1;
                stats.pairs += 1;
                let Some((j, factor_lj)) = listed_neighbor(&step.special_lj, nall, jraw) else { continue };
                let sep = pair_separation(atoms, i, j);
                let hist = h0 + k * hlen;
                let h = &mut values[hist..hist + hlen];
                // Every listed pair's separation goes into entry n, which the next pair takes
                // unless this one touches: no branch on touching, which on a dense packing
                // holds for 51-66% of the listed pairs (the parity deck: a branch mispredicted
                // often). The rest of a contact's inputs are gathered below, for touching pairs
                // only. A pair whose type pair has no model (a sub-style of hybrid) is neither a
                // contact nor cleared, as in `listed_pair`.
                let has_model = complete || type_pair_model(table, atoms, i, j).is_some();
                let touching = sep.touching() & has_model;
                if !touching & history_held(h) && has_model {
                    clear_history(h);
                }
                block.set_separation(n, &sep);
                waiting[n] = Waiting { i, j, factor_lj, hist, xi: 0, xr: 0, phi: 0, model: None, slot: ListSlot { ii: ii as u32, jj: k as u32, counted: false } };
                n += touching as usize;
            }
            if jj == neighbors.len() {
                (ii, jj) = (ii + 1, 0);
            }
        }
        if n == 0 {
            break;
        }
        for (c, w) in waiting[..n].iter_mut().enumerate() {
            let (i, j, hist) = (w.i, w.j, w.hist);
            w.slot.counted = counted(atoms, step.newton_pair, i, j);
            stats.contacts += w.slot.counted as u64;
            // SAFETY: a waiting pair has a model (above), and the table's lane kind is that of
            // every model, which thus has a lane law.
            let model = type_pair_model(table, atoms, i, j).unwrap_unchecked();
            let law = model.lane.as_ref().unwrap_unchecked();
            let layout = model.history_layout();
            let xi = hist + layout.start(Slot::Tangential);
            let vr = sub3(atoms.v.get_unchecked(i), atoms.v.get_unchecked(j));
            let (masses, frozen) = pair_masses(atoms, i, j);
            block.set_motion(c, &vr, atoms.omega.get_unchecked(i), atoms.omega.get_unchecked(j), masses, frozen, law, &values[xi..xi + 3]);
            (w.model, w.xi) = (Some(model), xi);
            if RESIST {
                // every model of the table has the kind's rolling and twisting slots
                let (r, t) = (hist + layout.start(Slot::Rolling), hist + layout.start(Slot::Twisting));
                let hr = if rolling { [values[r], values[r + 1], values[r + 2]] } else { [0.0; 3] };
                block.set_resistance(c, law, hr, if twisting { values[t] } else { 0.0 });
                (w.xr, w.phi) = (r, t);
            }
        }
        lanes::law(kind, &mut block, n, step.history_update, step.dt, DETAIL);
        for (k, w) in waiting[..n].iter().enumerate() {
            let v3 = |a: &[[f64; LANE_BLOCK]; 3]| [a[0][k], a[1][k], a[2][k]];
            values[w.xi..w.xi + 3].copy_from_slice(&v3(&block.xi));
            if rolling {
                values[w.xr..w.xr + 3].copy_from_slice(&v3(&block.resistance.xr));
            }
            if twisting {
                values[w.phi] = block.resistance.phi[k];
            }
        }
        sink(&block, &waiting[..n], Stored { values, hlen }, ctx);
    }
    stats
}

/// The histories of a block's contacts as stored after the law (the values of the walk's span
/// and the history length of a contact).
#[derive(Clone, Copy)]
pub(crate) struct Stored<'a> {
    values: &'a [f64],
    hlen: usize,
}

impl<'a> Stored<'a> {
    /// The history of waiting contact `w`.
    #[inline(always)]
    pub fn of(&self, w: &Waiting) -> &'a [f64] {
        &self.values[w.hist..w.hist + self.hlen]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pair::accumulate::accumulate;
    use crate::pair::contacts::for_each_contact;
    use crate::pair::test_scene::{scene, table_of, Scene};
    use crate::pair::{NeighborList, StepSettings};

    /// The loop of one contact after the other (what the blocks and stages must reproduce).
    unsafe fn one_by_one(table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> StepStats {
        let (nlocal, step) = (call.atoms.nlocal, &call.step);
        for_each_contact(table, history, call, out, |c, _, _, out| accumulate(c.i, c.j, nlocal, c.factor_lj, &c.forces, &c.g.dx, step, out))
    }

    /// Runs `compute_analytic` and the contact-by-contact loop on `scene` with `table` over
    /// several calls (the history advances, contacts open, close and slide), newton on and
    /// off, and asserts the same forces, torques, virials and histories, bit for bit.
    fn same_as_one_by_one(table: &TypePairTable, sc: &Scene) {
        let na = sc.x.len();
        let ilist: Vec<i32> = (0..na as i32).collect();
        let numneigh: Vec<i32> = sc.neigh.iter().map(|l| l.len() as i32).collect();
        let firstneigh: Vec<*const i32> = sc.neigh.iter().map(|l| l.as_ptr()).collect();
        for newton_pair in [true, false] {
            let (mut ha, mut hb) = (ContactHistory::new(table.history_len()), ContactHistory::new(table.history_len()));
            let (mut hc, mut hd) = (ContactHistory::new(table.history_len()), ContactHistory::new(table.history_len()));
            let mut xs = sc.x.clone();
            let (mut contacts, mut pairs) = (0, 0);
            for call in 0..6 {
                let atoms = AtomArrays { nlocal: na, x: &xs, v: &sc.v, omega: &sc.omega, radius: &sc.radius, rmass: &sc.rmass, type_: &sc.type_, tag: &sc.tag, mask: &sc.mask, freeze_groupbit: 4, mass_rigid: None, temperature: None };
                let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
                let step = StepSettings { dt: 2e-6, history_update: call > 0, newton_pair, special_lj: [1.0, 0.5, 0.0, 1.0], vflag_global: true, vflag_atom: true };
                let fc = ForceCall { atoms, list, step };
                let run = |f: unsafe fn(&TypePairTable, &mut ContactHistory, &ForceCall, &mut StepOutputs) -> StepStats, h: &mut ContactHistory| {
                    let (mut fo, mut t, mut vir, mut va) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6], vec![[0.0; 6]; na]);
                    let mut out = StepOutputs { f: &mut fo, torque: &mut t, virial: &mut vir, vatom: Some(&mut va), heatflow: None };
                    // SAFETY: firstneigh points to numneigh valid indices below na.
                    let s = unsafe { f(table, h, &fc, &mut out) };
                    (s, fo, t, vir, va)
                };
                // each build of the lane walk in turn (crate::wide)
                let cap = crate::wide::Wide::cap(crate::wide::Wide::ALL[call % 3]);
                let (sa, fa, ta, va, vaa) = run(compute_analytic, &mut ha);
                drop(cap);
                let (sb, fb, tb, vb, vab) = run(one_by_one, &mut hb);
                assert_eq!(sa, sb, "call {call}: counts");
                // bit for bit, naming the first value that differs
                let same = |a: &[f64], b: &[f64], what: &str| {
                    assert_eq!(a.len(), b.len());
                    if let Some(k) = (0..a.len()).find(|&k| a[k].to_bits() != b[k].to_bits()) {
                        panic!("newton {newton_pair}, call {call}: {what} value {k}: {:e} against {:e} one contact after the other", a[k], b[k]);
                    }
                };
                same(fa.as_flattened(), fb.as_flattened(), "force");
                same(ta.as_flattened(), tb.as_flattened(), "torque");
                same(&va, &vb, "virial");
                same(vaa.as_flattened(), vab.as_flattened(), "per-atom virial");
                for ii in 0..na {
                    same(ha.row(ii), hb.row(ii), &format!("history of list entry {ii}"));
                }
                // the learned pair style's walk: the same contacts, geometries, forces, histories
                // and list slots as the contact-by-contact walk, in the same order (Debug prints
                // each f64 so that it reads back to the same bits)
                let visits = |h: &mut ContactHistory, lanes: bool| {
                    let (mut fo, mut t, mut vir) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6]);
                    let mut out = StepOutputs { f: &mut fo, torque: &mut t, virial: &mut vir, vatom: None, heatflow: None };
                    let mut seen = Vec::new();
                    let visit = |c: &AnalyticContact, hist: &[f64], slot: ListSlot, _: &mut StepOutputs| seen.push(format!("{:?}", (c.i, c.j, c.factor_lj, c.g, c.forces, hist, slot)));
                    // SAFETY: as above.
                    let s = unsafe { if lanes { for_each_analytic_contact(table, h, &fc, &mut out, visit) } else { for_each_contact(table, h, &fc, &mut out, visit) } };
                    (s, seen)
                };
                let ((sc_, vc), (sd, vd)) = (visits(&mut hc, true), visits(&mut hd, false));
                assert_eq!(sc_, sd, "call {call}: counts of the visiting walks");
                assert_eq!(vc.len(), vd.len(), "call {call}: visited contacts");
                if let Some(k) = (0..vc.len()).find(|&k| vc[k] != vd[k]) {
                    panic!("newton {newton_pair}, call {call}: visit {k}:\n{}\nagainst one contact after the other\n{}", vc[k], vd[k]);
                }
                (contacts, pairs) = (sa.contacts, sa.pairs);
                // the spheres move: contacts open, close and slide
                for (p, vel) in xs.iter_mut().zip(&sc.v) {
                    for d in 0..3 {
                        p[d] += 2e-3 * vel[d];
                    }
                }
            }
            assert!(contacts as usize > 8 * BLOCK && (contacts as f64) < 0.9 * pairs as f64, "{contacts} contacts of {pairs} pairs");
        }
    }

    #[test]
    fn blocks_and_stages_give_the_forces_of_one_contact_after_the_other() {
        // the cross pair: tsuji damping, or JKR (contacts beyond touching, a flag before the
        // tangential history, a longer history than the other pairs'); the type pairs differ
        // in their sub-models, so the contact-by-contact stages run
        let sc = scene();
        for cross in ["hertz 2e5 0.3 tangential linear_history 150 0.5 0.6 damping tsuji", "jkr 1e7 0.5 0.3 20.0 tangential mindlin NULL 1.0 0.5"] {
            let table = table_of(["hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5", "hooke 300 1e4 damping mass_velocity tangential linear_nohistory 0.5 0.4", cross]);
            assert_eq!(table.lane_kind(), None);
            same_as_one_by_one(&table, &sc);
        }
    }

    #[test]
    fn the_lane_law_gives_the_forces_of_one_contact_after_the_other() {
        // every lane kind (normal, damping, tangential, limit_damping), two types of different
        // coefficients and their mixed pair; friction coefficients of 0.5 and 0.1 so that
        // contacts slide, and spins that rotate the tangential history
        let sc = scene();
        let mut kinds = Vec::new();
        for (n1, n2) in [("hooke 300 0.5", "hooke 420 0.7"), ("hertz 2e5 0.5", "hertz 3e5 0.6"), ("hertz/material 1e7 0.5 0.3", "hertz/material 2e7 0.6 0.25")] {
            for damping in ["velocity", "mass_velocity", "viscoelastic", "tsuji", "coeff_restitution"] {
                for (t1, t2) in [("linear_history 150 0.5 0.5", "linear_history 90 0.3 0.1"), ("mindlin 3e6 1.0 0.5", "mindlin 5e6 0.5 0.1")] {
                    for limit in ["", " limit_damping"] {
                        let line = |n: &str, t: &str| format!("{n} damping {damping} tangential {t}{limit}");
                        let table = table_of([&line(n1, t1), &line(n2, t2), ""]);
                        let kind = table.lane_kind().unwrap_or_else(|| panic!("{} has a lane law", line(n1, t1)));
                        if !kinds.contains(&kind) {
                            kinds.push(kind);
                        }
                        same_as_one_by_one(&table, &sc);
                    }
                }
            }
        }
        // hertz and hertz/material are one normal kind, tsuji and coeff_restitution one damping kind
        assert_eq!(kinds.len(), 2 * 4 * 2 * 2, "every lane kind");
    }

    #[test]
    fn the_lane_law_gives_the_rolling_and_twisting_torques_of_one_contact_after_the_other() {
        // rolling sds alone, twisting marshall or sds alone, and both, on the lane kinds of the
        // other test's extremes; coefficients large enough that the rolling and twisting caps
        // act on some contacts and not on others (the scene's spins are of order 1/time)
        let sc = scene();
        let mut kinds = Vec::new();
        for (n1, n2) in [("hooke 300 0.5", "hooke 420 0.7"), ("hertz/material 1e7 0.5 0.3", "hertz/material 2e7 0.6 0.25")] {
            for (d, t1, t2) in [("mass_velocity", "linear_history 150 0.5 0.5", "linear_history 90 0.3 0.1"), ("coeff_restitution", "mindlin 3e6 1.0 0.5", "mindlin 5e6 0.5 0.1")] {
                for (r1, r2) in [("", ""), (" rolling sds 1e3 50 0.1", " rolling sds 2e3 60 0.02")] {
                    for (w1, w2) in [("", ""), (" twisting marshall", " twisting marshall"), (" twisting sds 1e-2 1e-4 1e-3", " twisting sds 2e-2 1e-4 1e-4")] {
                        if r1.is_empty() && w1.is_empty() {
                            continue;
                        }
                        // marshall needs the contact radius: hertz or mindlin give it
                        let line = |n: &str, t: &str, r: &str, w: &str| format!("{n} damping {d} tangential {t}{r}{w}");
                        let table = table_of([&line(n1, t1, r1, w1), &line(n2, t2, r2, w2), ""]);
                        let kind = table.lane_kind().unwrap_or_else(|| panic!("{} has a lane law", line(n1, t1, r1, w1)));
                        assert!(kind.has_resistance());
                        if !kinds.contains(&kind) {
                            kinds.push(kind);
                        }
                        same_as_one_by_one(&table, &sc);
                    }
                }
            }
        }
        assert_eq!(kinds.len(), 2 * 2 * 5, "every combination");
    }
}
