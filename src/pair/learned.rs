//! The force loop of `pair_style gnn MODEL`: every touching pair of the neighbour list is first
//! evaluated by its analytic model (which also advances the contact history, so a contact can
//! move between the two at any step), then all contacts go through the network at once, and each
//! contact takes the learned force unless it is untrusted, in which case it keeps the analytic
//! one (the fallback). Untrusted means: a feature outside the training envelope (widened by
//! `margin`) or an overlap below the model's accuracy floor, a type pair whose material lies outside the
//! model's trained ranges (`super::ranges`), a non-finite prediction, a tangential force above (1 + coulomb_tol) mu |F_n|, or a
//! force above `max_ratio` times the analytic one.
//!
//! The switch is continuous: each contact's learned force enters with a weight w in [0, 1], the
//! product of smoothsteps of its trust variables, and the contact takes
//! w F_learned + (1 - w) F_analytic (forces and torques). w is 0 (the analytic force exactly)
//! outside the envelope widened by `margin`, below the floor, for a type pair outside the trained
//! ranges, for a non-finite prediction, at or above (1 + coulomb_tol) mu |F_n| and at or above
//! `max_ratio` times the analytic force; it is 1 (the learned force exactly) further than `blend`
//! times each feature's range inside that widened envelope, above floor (1 + `blend_floor`),
//! below (1 + coulomb_tol / 2) mu |F_n| and below 0.8 `max_ratio` times the analytic force; in
//! between it is a smoothstep (`crate::model::envelope::smoothstep`) of each. Since the learned
//! and analytic forces are continuous in positions and velocities, so is the blend. `blend 0`
//! (with `blend_floor 0`) is the hard switch: every guard and edge is a step.
//! `compute pair gnn` counts the contacts in the bands (0 < w < 1) and the work, relative to the
//! analytic law, of the forces they take and of the fully learned contacts' forces
//! ([`LearnedStats`]).
//!
//! A coarse-step model (stride s > 1, trained to step s timesteps of DEM at once) runs at a
//! timestep where the analytic law is not stable, so its contacts never fall back to it:
//! - a contact outside the envelope (widened by `margin`) takes the network's force at the
//!   nearest point of the envelope (its features clamped), counted as outside the envelope;
//! - a tangential force above (1 + coulomb_tol) mu |F_n| is scaled down onto that bound,
//!   counted as Coulomb;
//! - a non-finite prediction gives no force, counted as non-finite;
//! - `max_ratio` does not apply (the force of a coarse step is the mean over the step, which
//!   the instantaneous analytic force does not bound).
//! All three count as fallback in `compute pair gnn` (contacts that did not take the network's
//! own prediction).
//!
//! Heat conduction (a `heat` sub-model) is the fallback law's for every contact, learned or not:
//! the network predicts no heat flow, and the analytic one depends on the geometry and the
//! temperatures alone (not on the forces), so it is the same whichever force the contact takes.
//!
//! Blocks: a per-contact model on the lane walk goes through the network and the trust checks
//! lane block by lane block of 32 contacts, from the block's arrays, when its f32 network's
//! weights fit in the L1 cache ([`LaneRead::take_direct`]); otherwise its contacts become
//! records that go through the network and the trust checks in blocks of [`BLOCK`]
//! ([`LaneRead::take`]). The numbers are the same either way.
//!
//! Threads: a per-contact model on the lane walk runs the whole loop (the law, the features, the
//! network, the trust checks) on the pool's threads, each on its own span of the list
//! ([`lane_pass`]), and the forces go into LAMMPS's arrays in list order, so that they
//! are those of one thread bit for bit. Otherwise the network's batches run on the pool and the
//! rest on one thread.
//!
//! The graph: nodes are particles; on one MPI rank a ghost atom is mapped to the owned atom with
//! its ID (periodic images are the same particle), so the node features and messages are those
//! of the periodic contact network. On several ranks every atom of the rank is a node, and the
//! plugin's communication (a [`NodeExchange`]) completes each step across ranks: ghosts'
//! contributions summed into their owners (newton on), owners' node values copied to their
//! ghosts, so that the forces are those of the whole network on any number of ranks.

use super::accumulate::{accumulate, accumulate_heat};
use super::atoms::{AtomArrays, ForceCall, StepOutputs, StepSettings};
use super::contacts::{ListSlot, StepStats};
use super::kernel::{for_each_analytic_contact, for_each_lane_block, for_each_lane_block_in, LaneSpan, Waiting};
use crate::contact::lanes::{LaneBlock, LANE_BLOCK};
use super::ranges::{TypePairInputs, TypePairMask};
use super::trust_weights::{coulomb_weight, floor_weight, ratio_weight};
use super::table::TypePairTable;
use crate::contact::spec::Slot;
use crate::contact::vec3::*;
use crate::contact::{ContactForces, Lever};
use crate::history::ContactHistory;
use crate::model::batch::ContactBatch;
use crate::model::graph_batch::GraphBatch;
use crate::model::features::{block_edge_forces, block_features, damping_factor, edge_features, n_edge_features, BlockFeatures, BlockForces, BlockGeometry, BlockOutputs, EdgeFrame, EDGE_DELTA_OVER_R, MAX_EDGE_FEATURES};
use crate::model::file::Weights;
use crate::model::lanes::LANE_ROWS;
use crate::model::network::{NodeExchange, Real};
use crate::model::envelope::Banded;
use crate::model::Model;
use rustc_hash::FxHashMap;
use std::time::Instant;

/// Trust settings of the learned model (pair_style keywords).
#[derive(Clone, Copy, Debug)]
pub struct TrustSettings {
    /// Envelope margin, as a fraction of each feature's training range.
    pub margin: f64,
    /// Allowed excess of |F_t| over mu |F_n|.
    pub coulomb_tol: f64,
    /// A learned force above this multiple of the analytic force is untrusted.
    pub max_ratio: f64,
    /// Also compare every trusted learned force with the analytic one.
    pub shadow: bool,
    /// Treat contacts below the model's accuracy floor (delta/R, `crate::model::accuracy`) as
    /// outside the envelope.
    pub load_floor: bool,
    /// The envelope band, as a fraction of each feature's range, and the floor band, as a
    /// fraction of the floor (`crate::model::file::BlendBands`; from the model file, or the
    /// keywords `blend` and `blend_floor`). 0: a hard edge.
    pub blend: f64,
    pub blend_floor: f64,
    /// Whether a learned contact that the law finds sliding takes its tangential force on the
    /// Coulomb limit of the learned normal force (`super::slip`; keyword `slip`), and the band of
    /// the law's mobilisation over which it turns to it (keyword `slip_band`).
    pub slip: bool,
    pub slip_band: f64,
    /// Sum the work of the learned and blended forces relative to the analytic law
    /// ([`LearnedStats::learned_work`], [`LearnedStats::blend_work`]); not a keyword: the plugin
    /// turns it off for a run without a `compute pair`, which is the only reader of those sums.
    pub work_stats: bool,
}

impl Default for TrustSettings {
    fn default() -> Self {
        let bands = crate::model::file::BlendBands::default();
        TrustSettings { margin: 0.05, coulomb_tol: 0.05, max_ratio: 3.0, shadow: false, load_floor: true, blend: bands.envelope, blend_floor: bands.floor, slip: true, slip_band: 0.05, work_stats: true }
    }
}

/// Counts of one force call.
#[derive(Clone, Copy, Debug, Default)]
pub struct LearnedStats {
    /// Pairs examined and contacts.
    pub walk: StepStats,
    pub fallback: u64,
    pub outside_envelope: u64,
    pub non_finite: u64,
    pub coulomb: u64,
    pub too_large: u64,
    /// Learned contacts whose tangential force is (part) the Coulomb limit of the learned normal
    /// force (slip weight > 0, `super::slip`).
    pub slipping: u64,
    /// Seconds spent in the network (summed over threads).
    pub inference_seconds: f64,
    /// Shadow: mean and maximum of |F_learned - F_analytic| / |F_analytic| over trusted contacts.
    pub shadow_mean: f64,
    pub shadow_max: f64,
    /// Contacts in a blend band (0 < w < 1: part learned, part analytic).
    pub blended: u64,
    /// Work of this call [energy], relative to the analytic law: dt times the power of
    /// F_applied - F_analytic (forces on i and j, and their torques) at the call's velocities and
    /// angular velocities, summed over the contacts in a band (`blend_work`) and over the fully
    /// learned ones (`learned_work`). Positive: energy that the learned forces put into the
    /// particles beyond what the analytic law would.
    pub blend_work: f64,
    pub learned_work: f64,
}

impl LearnedStats {
    /// Adds the counts, the network's seconds and the work sums of `other` (a share of the same
    /// call), with the larger shadow maximum; the walk's counts and the shadow mean are left to
    /// the caller.
    fn absorb(&mut self, other: &LearnedStats) {
        self.fallback += other.fallback;
        self.outside_envelope += other.outside_envelope;
        self.non_finite += other.non_finite;
        self.coulomb += other.coulomb;
        self.too_large += other.too_large;
        self.slipping += other.slipping;
        self.inference_seconds += other.inference_seconds;
        self.shadow_max = self.shadow_max.max(other.shadow_max);
        self.blended += other.blended;
        self.blend_work += other.blend_work;
        self.learned_work += other.learned_work;
    }
}

/// What the learned loop keeps from one force call to the next: the ghost-to-node map and the
/// buffers of every phase, so that a steady call allocates nothing.
#[derive(Debug, Default)]
pub struct LearnedScratch {
    /// The graph node of every atom (on one rank a ghost is the owned atom with its ID), and the
    /// (list build, nlocal, nall, one rank) it was made for: ghosts change only with the list.
    node_of: Vec<u32>,
    node_of_for: Option<(i64, usize, usize, bool)>,
    /// The touching contacts of the call (or of a per-contact model's block), their batch or
    /// graph and what the trust checks keep.
    parts: Parts,
    /// Run the per-contact network on this thread (a pool of one thread: no hand-over).
    pub serial: bool,
    /// The force each contact of the last call was given, in list order, and the (list build,
    /// nlocal, nall) of that call: what `single()` reports ([`LearnedScratch::applied`]).
    applied: Vec<Applied>,
    applied_for: Option<(i64, usize, usize)>,
    /// The type pairs outside the model's trained material ranges, so never a learned force
    /// (`super::ranges`); set at init.
    pub untrusted_types: TypePairMask,
    /// The model's material inputs of every type pair (`super::ranges::TypePairInputs`); set
    /// at init.
    pub material_inputs: TypePairInputs,
    /// The model's envelope widened by the margin, with its band, for the trust weights (made
    /// again when the model or the settings change).
    banded: Option<Banded>,
    /// The features of a block of the lane walk ([`lane_pass`]).
    features: Box<BlockFeatures>,
    /// Run the contact-by-contact walk where the lane walk would run, and the lane walk's
    /// blocks as `lane_path` says (the tests compare them).
    contact_walk: bool,
    lane_path: LanePath,
    /// The buffers of each thread of the lane pass on several threads ([`lane_pass`]),
    /// and its listed pairs per thread and round (0: [`ROUND_PAIRS`]; the tests make rounds
    /// small).
    lane_threads: Vec<LaneThread>,
    round_pairs: usize,
}

/// How the lane walk of a per-contact model takes its blocks (only the tests ask for another
/// path than `Auto`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(not(test), allow(dead_code))]
enum LanePath {
    /// [`LaneRead::take_direct`] for an f32 network on the lane kernels whose weights take at
    /// most [`DIRECT_WEIGHT_BYTES`], else [`LaneRead::take`].
    #[default]
    Auto,
    /// [`LaneRead::take`]: contact records, the network once per [`BLOCK`] contacts.
    Records,
    /// [`LaneRead::take_direct`] for an f32 network on the lane kernels, whatever its size.
    Direct,
}

/// The largest network, by the bytes of its weights, whose lane walk goes through the network
/// block by block of 32 contacts ([`LaneRead::take_direct`]): half of a core's L1 data cache (32
/// KB on the Zen 2 here), so that the walk between two blocks leaves the weights there. A larger
/// network would read them from L2 again for every block: with m0 (H 64, 69 KB) the direct path
/// took 1.920 us per atom-step against 1.881 with contact records, while H 16 depth 2 (5 KB)
/// took 0.646 against 0.728 (scripts/ab on the report's compression, medians of 7, 2026-12-24).
const DIRECT_WEIGHT_BYTES: usize = 16 * 1024;

/// The force one contact was given in a force call: F_ntot and F_t on i, the branch vector
/// x_i - x_j and 1/r, and whether it was the network's (else the analytic fallback).
#[derive(Clone, Copy, Debug)]
pub struct Applied {
    pub ii: u32,
    pub jj: u32,
    pub i: usize,
    pub j: usize,
    pub fn_total: f64,
    pub ft: Vec3,
    /// The rolling pseudo-force and twisting torque (the analytic law's; 0 without them).
    pub fr: Vec3,
    pub twist: f64,
    pub dx: Vec3,
    pub rinv: f64,
    pub learned: bool,
}

impl LearnedScratch {
    /// The force that the last force call gave to the pair at list entry `ii`, neighbour `jj`
    /// (atoms i and j): `Ok(None)` when that call found the pair not touching (or excluded); an
    /// error when the record is of another neighbour list or other atoms than (`build`,
    /// `nlocal`, `nall`).
    pub fn applied(&self, build: i64, nlocal: usize, nall: usize, ii: usize, jj: usize, i: usize, j: usize) -> Result<Option<&Applied>, String> {
        match self.applied_for {
            Some(k) if k == (build, nlocal, nall) => {}
            Some(_) => return Err("the neighbour list or the atoms have changed since the last force call, whose learned and fallback forces single() reports".into()),
            None => return Err("no force call has run yet with this model: single() reports the forces of the last force call".into()),
        }
        let key = (ii as u32, jj as u32);
        let Ok(k) = self.applied.binary_search_by(|a| (a.ii, a.jj).cmp(&key)) else { return Ok(None) };
        let a = &self.applied[k];
        if (a.i, a.j) != (i, j) {
            return Err(format!("list entry ({ii}, {jj}) held the pair ({}, {}) in the last force call, not ({i}, {j})", a.i, a.j));
        }
        Ok(Some(a))
    }

    /// Forgets the record of the last force call (a model loaded again, say).
    pub fn forget_applied(&mut self) {
        self.applied.clear();
        self.applied_for = None;
    }
}

/// The graph node of every atom of this call, rebuilt only when the neighbour list was:
/// `node_of` and the key it was made for (`for_key`).
fn nodes_of_atoms<'a>(node_of: &'a mut Vec<u32>, for_key: &mut Option<(i64, usize, usize, bool)>, atoms: &AtomArrays, build: i64, single_rank: bool) -> &'a [u32] {
    let nall = atoms.x.len();
    let key = (build, atoms.nlocal, nall, single_rank);
    if *for_key != Some(key) {
        node_of.clear();
        if single_rank {
            let mut by_tag: FxHashMap<i32, u32> = FxHashMap::default();
            for a in 0..atoms.nlocal {
                by_tag.insert(atoms.tag[a], a as u32);
            }
            node_of.extend((0..nall).map(|a| if a < atoms.nlocal { a as u32 } else { *by_tag.get(&atoms.tag[a]).unwrap_or(&(a as u32)) }));
        } else {
            node_of.extend(0..nall as u32);
        }
        *for_key = Some(key);
    }
    node_of
}

/// The model's envelope widened by `margin`, with its blend band `band`, from `cache`: made
/// again only when the model or the settings have changed.
fn banded_for<'a>(cache: &'a mut Option<Banded>, model: &Model, margin: f64, band: f64) -> &'a Banded {
    if !cache.as_ref().is_some_and(|b| b.is_for(&model.envelope, margin, band)) {
        *cache = Some(model.envelope.banded(margin, band));
    }
    cache.as_ref().expect("made above")
}

/// Marks a contact that takes no learned force (outside the envelope or below the floor).
const NOT_ELIGIBLE: u32 = u32::MAX;

/// A touching contact as the analytic pass leaves it for the network and the trust checks.
#[derive(Clone, Copy, Debug)]
struct Contact {
    /// Atom indices (owned i, owned or ghost j) and special-bond weight.
    i: usize,
    j: usize,
    factor_lj: f64,
    /// x_i - x_j and 1/r (what LAMMPS's arrays and `single()` take), and the lever of the
    /// contact's forces.
    dx: Vec3,
    rinv: f64,
    lever: Lever,
    /// The analytic force (the fallback) and the friction coefficient of the pair's model.
    analytic: ContactForces,
    mu: f64,
    /// The friction coefficient of the slip (`super::slip::slip_mu`): mu, or 0 where the law's
    /// Coulomb limit is not mu |F_ntot| (cohesive normal models).
    slip_mu: f64,
    /// Whether the pair's model has the rolling and twisting sub-models, whose analytic
    /// pseudo-force and torque (in `analytic`) are added to the learned force too (the network
    /// predicts neither).
    resistance: Resists,
    /// The analytic heat flow into i [power] (0 unless some type pair conducts heat).
    heat: f64,
    /// The frame in which the network's outputs become a force.
    frame: EdgeFrame,
    /// Row in the per-contact batch (M = 0), or 0 (M > 0); [`NOT_ELIGIBLE`] when the contact
    /// may not take a learned force.
    row: u32,
    /// Its place in the list and whether this listing counts in the statistics.
    slot: ListSlot,
    /// A coarse model's contact whose features were clamped into the envelope.
    clamped: bool,
    /// The trust weight of the features (envelope, floor, material), in [0, 1]; 0 when not
    /// eligible.
    weight: f64,
}

/// Whether a contact's model has the rolling and the twisting sub-model, whose analytic
/// pseudo-force and torque (`ContactForces::fr`, `twist`) every force of the contact takes
/// ([`with_resistance`]).
#[derive(Clone, Copy, Debug)]
struct Resists {
    rolling: bool,
    twisting: bool,
}

impl Resists {
    #[inline(always)]
    fn of(model: &crate::contact::ContactModel) -> Resists {
        Resists { rolling: model.rolling != crate::contact::rolling::RollingModel::None, twisting: model.twisting != crate::contact::twisting::TwistingModel::None }
    }
}

impl Contact {
    fn eligible(&self) -> bool {
        self.row != NOT_ELIGIBLE
    }
}

/// What the passes of a learned force call read and leave as they are.
#[derive(Clone, Copy)]
pub struct LearnedSetup<'a> {
    /// The type pairs' analytic laws: the fallback, and the histories they advance.
    pub table: &'a TypePairTable,
    pub model: &'a Model,
    pub trust: &'a TrustSettings,
    /// The run is on one MPI rank (no ghost atom's messages come from another rank).
    pub single_rank: bool,
}

/// Computes every contact with the learned model and its analytic fallback, in three phases:
/// the analytic pass with the features and the envelope ([`analytic_pass`]), the network
/// ([`predict`]), and trust, fallback and accumulation ([`trust_and_accumulate`]).
///
/// # Safety
/// As [`super::compute_analytic`].
pub unsafe fn compute_learned(
    setup: LearnedSetup,
    history: &mut ContactHistory,
    scratch: &mut LearnedScratch,
    call: &ForceCall,
    out: &mut StepOutputs,
    exchange: Option<&dyn NodeExchange>,
) -> LearnedStats {
    let LearnedSetup { table, model, trust, single_rank } = setup;
    if table.conducts_heat() {
        assert!(call.atoms.temperature.is_some() && out.heatflow.is_some(), "a heat model needs the per-atom temperature and heatflow");
    }
    let mut stats = LearnedStats::default();
    let mut shadow = (0.0, 0u64);
    scratch.applied.clear();
    // A per-contact model's contacts go through the network, the trust checks and into LAMMPS's
    // arrays in blocks of BLOCK as the walk finds them, so that their records stay in cache
    // whatever the number of atoms (newton off on one rank needs every contact at once: the
    // second listing of a contact takes the first's force).
    let blocked = model.meta.arch.message_passing == 0 && !(!call.step.newton_pair && single_rank);
    // a per-contact model's blocks on the lane walk, where the table has one lane kind (not for
    // a coarse model, whose contacts outside the envelope are clamped, nor with heat)
    let on_lanes = !scratch.contact_walk && blocked && !model.meta.is_coarse() && !table.conducts_heat() && table.lane_kind().is_some();
    // the threads of the pool the call runs on, if the lane pass runs and the list has work for
    // several
    let threads = if scratch.serial || !on_lanes {
        1
    } else {
        let pairs: usize = call.list.ilist.iter().map(|&i| call.list.numneigh[i as usize] as usize).sum();
        rayon::current_num_threads().min(pairs / PAIRS_PER_THREAD_MIN).max(1)
    };
    stats.walk = if on_lanes {
        lane_pass(setup, history, scratch, call, out, &mut stats, &mut shadow, threads)
    } else {
        analytic_pass(setup, history, scratch, call, out, blocked, &mut stats, &mut shadow)
    };
    let t0 = Instant::now();
    predict(model, scratch, call, if single_rank { None } else { exchange });
    stats.inference_seconds += t0.elapsed().as_secs_f64();
    trust_and_accumulate(scratch, model, trust, &call.atoms, single_rank, &call.step, out, &mut stats, &mut shadow);
    if shadow.1 > 0 {
        stats.shadow_mean = shadow.0 / shadow.1 as f64;
    }
    scratch.applied_for = Some((call.list.build, call.atoms.nlocal, call.atoms.x.len()));
    stats
}

/// Phase 1: every touching contact evaluated by its analytic model, which also advances the
/// contact history (so a contact can move between learned and analytic at any step), with its
/// features and whether it may take a learned force: inside the envelope widened by the margin
/// and, with `load_floor`, at or above the model's accuracy floor. A per-contact model's
/// eligible contacts go into the batch as they are found.
#[allow(clippy::too_many_arguments)]
unsafe fn analytic_pass(
    setup: LearnedSetup,
    history: &mut ContactHistory,
    scratch: &mut LearnedScratch,
    call: &ForceCall,
    out: &mut StepOutputs,
    blocked: bool,
    stats: &mut LearnedStats,
    shadow: &mut (f64, u64),
) -> StepStats {
    let LearnedSetup { table, model, trust, single_rank } = setup;
    let friction = model.meta.friction;
    let per_contact = model.meta.arch.message_passing == 0;
    let coarse = model.meta.is_coarse();
    // a coarse model has no floor (its forces are no instantaneous contact forces)
    let floor = if trust.load_floor && !coarse { model.meta.accuracy_floor.map_or(0.0, |f| f.delta_over_r_min) } else { 0.0 };
    let (ng, nf) = (n_edge_features(friction), model.meta.edge_features.len());
    let damping = model.meta.damping_column();
    let LearnedScratch { parts, node_of, node_of_for, untrusted_types, material_inputs, serial, applied, banded, .. } = scratch;
    let material_inputs = &*material_inputs;
    let banded = banded_for(banded, model, trust.margin, if coarse { 0.0 } else { trust.blend });
    let serial = *serial;
    let untrusted_types = &*untrusted_types;
    let type_ = call.atoms.type_;
    let parts = parts.emptied();
    let atoms = &call.atoms;
    let node_of: &[u32] = if per_contact { &[] } else { nodes_of_atoms(node_of, node_of_for, atoms, call.list.build, single_rank) };
    // newton off lists a contact across a periodic boundary twice (once from each owner): on one
    // rank it sends its messages once
    let once = !call.step.newton_pair && single_rank;
    let temperature = if table.conducts_heat() { atoms.temperature } else { None };
    for_each_analytic_contact(table, history, call, out, |c, hist, slot, out| {
        // the learned force takes the history as stored after this step's update (a sliding
        // contact's reset onto the Coulomb limit included): the state the training records
        // hold (x, v, stored history) and from which the analytic force follows exactly
        let t = c.model.slot_history_ref(Slot::Tangential, hist);
        let xi = if t.len() >= 3 { [t[0], t[1], t[2]] } else { [0.0; 3] };
        let mut raw = [0.0; MAX_EDGE_FEATURES];
        let raw = &mut raw[..nf];
        let mut frame = edge_features(&c.g, friction.then_some(&xi), c.model.normal.force_scale(c.g.reff), model.meta.output_unit, &mut raw[..ng]);
        let (ti, tj) = (type_[c.i] as usize, type_[c.j] as usize);
        material_inputs.write(ti, tj, &mut raw[ng..]);
        frame.damping = damping_factor(damping, raw);
        let material_ok = !untrusted_types.contains(ti, tj);
        let weight = if material_ok { banded.weight(raw) * floor_weight(raw[EDGE_DELTA_OVER_R], floor, trust.blend_floor) } else { 0.0 };
        let inside = weight > 0.0;
        // a coarse model's contact outside the envelope takes the force of its nearest point
        let clamped = coarse && !inside;
        if clamped {
            model.envelope.clamp(raw, trust.margin);
        }
        let eligible = inside || coarse;
        let row = match (eligible, per_contact) {
            (false, _) => NOT_ELIGIBLE,
            (true, true) => parts.batch.push(model, raw) as u32,
            (true, false) => 0,
        };
        if !per_contact {
            let sends = !once || c.j < atoms.nlocal || atoms.tag[c.i] < atoms.tag[c.j];
            parts.graph.push(raw, node_of[c.i], node_of[c.j], sends, eligible);
        }
        let resistance = Resists::of(c.model);
        let heat = temperature.map_or(0.0, |t| c.model.heat.flow(c.g.contact_radius, t[c.i], t[c.j]));
        parts.contacts.push(Contact { i: c.i, j: c.j, factor_lj: c.factor_lj, dx: c.g.dx, rinv: c.g.rinv, lever: c.g.lever(), analytic: c.forces, mu: c.model.tangential.mu(), slip_mu: super::slip::slip_mu(c.model), resistance, heat, frame, row, slot, clamped, weight });
        if blocked && parts.contacts.len() == BLOCK {
            parts.run_block(model, trust, atoms, single_rank, &call.step, &mut Emit::Now(out, applied), stats, shadow, serial);
        }
    })
}

/// What every block of the lane pass reads, on whichever thread walks it.
struct LaneRead<'a> {
    model: &'a Model,
    trust: &'a TrustSettings,
    banded: &'a Banded,
    untrusted_types: &'a TypePairMask,
    material_inputs: &'a TypePairInputs,
    /// The model's accuracy floor (delta/R; 0 without, or without `load_floor`).
    floor: f64,
    /// The edge feature that is a contact's damping unit (`ModelMeta::damping_column`).
    damping: Option<usize>,
    single_rank: bool,
    /// The network on the walking thread.
    serial: bool,
    /// An f32 network on the lane kernels: each lane block goes through the network and the
    /// trust checks at once ([`LaneRead::take_direct`]).
    direct: bool,
}

// take_direct runs a lane block's contacts as one block of the network's lanes
const _: () = assert!(LANE_BLOCK <= LANE_ROWS);

impl<'a> LaneRead<'a> {
    fn new(model: &'a Model, trust: &'a TrustSettings, banded: &'a Banded, untrusted_types: &'a TypePairMask, material_inputs: &'a TypePairInputs, single_rank: bool, serial: bool, path: LanePath) -> Self {
        let floor = if trust.load_floor { model.meta.accuracy_floor.map_or(0.0, |f| f.delta_over_r_min) } else { 0.0 };
        let direct = match (&model.net, path) {
            (_, LanePath::Records) => false,
            (Weights::F32(net), LanePath::Auto) => <f32 as Real>::has_lanes() && net.weight_bytes() <= DIRECT_WEIGHT_BYTES,
            (Weights::F32(_), LanePath::Direct) => <f32 as Real>::has_lanes(),
            (Weights::F64(_), _) => false,
        };
        LaneRead { model, trust, banded, untrusted_types, material_inputs, floor, damping: model.meta.damping_column(), single_rank, serial, direct }
    }

    /// The features of a block of the lane walk (`b`, its contacts `waiting`) into `fe`
    /// ([`block_features`], then the type pairs' material inputs), and each contact's force
    /// scale F_s [force] and whether it lies deep inside the envelope (weight 1 without more
    /// work).
    #[inline(always)]
    unsafe fn block_features(&self, fe: &mut BlockFeatures, b: &LaneBlock, waiting: &[Waiting], call: &ForceCall) -> ([f64; LANE_BLOCK], [bool; LANE_BLOCK]) {
        let friction = self.model.meta.friction;
        let (ng, nf) = (n_edge_features(friction), self.model.meta.edge_features.len());
        let (type_, d) = (call.atoms.type_, &b.detail);
        let mut fs = [0.0; LANE_BLOCK];
        for (k, w) in waiting.iter().enumerate() {
            // SAFETY: the walk sets the model of every waiting contact.
            fs[k] = w.model.unwrap_unchecked().normal.force_scale(d.reff[k]);
        }
        // the learned force takes the history as stored after this step's update (as in
        // analytic_pass)
        let g = BlockGeometry { delta: &d.delta, reff: &d.reff, meff: &d.meff, vnnr: &d.vnnr, vtr: &d.vtr, nx: &d.nx, history: &b.xi, fs: &fs };
        block_features(&g, friction, fe);
        if nf > ng {
            let mut v = [0.0; MAX_EDGE_FEATURES];
            for (k, w) in waiting.iter().enumerate() {
                self.material_inputs.write(type_[w.i] as usize, type_[w.j] as usize, &mut v[ng..nf]);
                for f in ng..nf {
                    fe.raw[f][k] = v[f];
                }
            }
        }
        let mut deep = [false; LANE_BLOCK];
        self.banded.deep_rows(&fe.raw[..nf], &mut deep);
        (fs, deep)
    }

    /// The trust weight of contact `k` (`w`) of a block with features `fe` (after
    /// [`LaneRead::block_features`], `deep` its rows deep inside the envelope): envelope, floor
    /// and material, as [`analytic_pass`] weighs a contact.
    #[inline(always)]
    fn weight(&self, fe: &BlockFeatures, deep: &[bool; LANE_BLOCK], k: usize, w: &Waiting, type_: &[i32]) -> f64 {
        if self.untrusted_types.contains(type_[w.i] as usize, type_[w.j] as usize) {
            return 0.0;
        }
        let envelope = if deep[k] {
            1.0
        } else {
            let nf = self.model.meta.edge_features.len();
            let mut raw = [0.0; MAX_EDGE_FEATURES];
            for (f, v) in raw[..nf].iter_mut().enumerate() {
                *v = fe.raw[f][k];
            }
            self.banded.weight(&raw[..nf])
        };
        envelope * floor_weight(fe.raw[EDGE_DELTA_OVER_R][k], self.floor, self.trust.blend_floor)
    }

    /// One block of the lane walk (`b`, its contacts `waiting` in list order) into `parts`:
    /// [`analytic_pass`]'s contacts, features, weights and batch rows, with the block's features
    /// computed as vectors from the law's geometry ([`block_features`]: the same values); each
    /// [`BLOCK`] contacts go through the network and the trust checks to `to`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn take(&self, parts: &mut Parts, fe: &mut BlockFeatures, b: &LaneBlock, waiting: &[Waiting], call: &ForceCall, to: &mut Emit, stats: &mut LearnedStats, shadow: &mut (f64, u64)) {
        if self.direct {
            return self.take_direct(parts, fe, b, waiting, call, to, stats, shadow);
        }
        let (model, trust) = (self.model, self.trust);
        let nf = model.meta.edge_features.len();
        let type_ = call.atoms.type_;
        let (fs, deep) = self.block_features(fe, b, waiting, call);
        // every row normalised as the batch takes it
        let mut norm = fe.raw;
        model.edge_norm.apply_columns(&mut norm[..nf]);
        for (k, w) in waiting.iter().enumerate() {
            let c_model = w.model.unwrap_unchecked();
            let weight = self.weight(fe, &deep, k, w, type_);
            let row = if weight > 0.0 {
                parts.batch.push_normalized_column(model, &norm[..nf], k) as u32
            } else {
                NOT_ELIGIBLE
            };
            let (analytic, lever) = lane_contact(b, k);
            let resistance = Resists::of(c_model);
            let mut frame = fe.frame(k, lever.nx, fs[k], model.meta.output_unit);
            if let Some(c) = self.damping {
                frame.damping = fe.raw[c][k];
            }
            parts.contacts.push(Contact { i: w.i, j: w.j, factor_lj: w.factor_lj, dx: lane_vec(&b.input.dx, k), rinv: b.detail.rinv[k], lever, analytic, mu: c_model.tangential.mu(), slip_mu: super::slip::slip_mu(c_model), resistance, heat: 0.0, frame, row, slot: w.slot, clamped: false, weight });
            if parts.contacts.len() == BLOCK {
                parts.run_block(model, trust, &call.atoms, self.single_rank, &call.step, to, stats, shadow, self.serial);
            }
        }
    }
}

/// Entry `k` of a lane block's vector `a` ([component][contact]).
#[inline(always)]
fn lane_vec(a: &[[f64; LANE_BLOCK]; 3], k: usize) -> Vec3 {
    [a[0][k], a[1][k], a[2][k]]
}

/// The analytic forces of contact `k` of a lane block (the law's output) and its lever.
#[inline(always)]
fn lane_contact(b: &LaneBlock, k: usize) -> (ContactForces, Lever) {
    let d = &b.detail;
    let analytic = ContactForces { force: lane_vec(&b.force, k), torque_i: lane_vec(&b.torque_i, k), torque_j: lane_vec(&b.torque_j, k), fn_total: d.fn_total[k], ft: lane_vec(&d.ft, k), fr: lane_vec(&d.fr, k), twist: d.twist[k] };
    let lever = Lever { nx: lane_vec(&d.nx, k), radi: b.input.radi[k], radj: b.input.radj[k], delta: d.delta[k], reff: d.reff[k] };
    (analytic, lever)
}

impl LaneRead<'_> {
    crate::wide::wide_dispatch! {
        /// [`LaneRead::take`] of an f32 model on the lane kernels, with no contact records: the
        /// block's features, weights and normalised rows as `take` makes them; its eligible
        /// contacts through the network as one block of lanes ([`Network::forward_edge_lanes`]);
        /// then each contact's force, in list order, through the trust checks of [`trust_block`]
        /// ([`Decided::force`]) to `to`. The numbers are `take`'s (a row's outputs do not depend on
        /// the other rows of its block), and the forces go out in the same order; only the shadow
        /// deviations are summed in other groups.
        ///
        /// Compiled for AVX-512 and AVX2 too, picked at run time: its loops over the block's
        /// contacts then run as vectors of that width, with the same values (Rust fuses no
        /// multiply-add on its own; IEEE sums, products, quotients and square roots are the same at
        /// every width).
        #[inline(always)]
        unsafe fn take_direct / take_direct_avx512 / take_direct_avx2 => take_direct_any (&self, parts: &mut Parts, fe: &mut BlockFeatures, b: &LaneBlock, waiting: &[Waiting], call: &ForceCall, to: &mut Emit, stats: &mut LearnedStats, shadow: &mut (f64, u64))
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn take_direct_any(&self, parts: &mut Parts, fe: &mut BlockFeatures, b: &LaneBlock, waiting: &[Waiting], call: &ForceCall, to: &mut Emit, stats: &mut LearnedStats, shadow: &mut (f64, u64)) {
        let (model, trust) = (self.model, self.trust);
        let Weights::F32(net) = &model.net else { unreachable!("take_direct runs an f32 model") };
        let friction = model.meta.friction;
        let (nf, n_out) = (model.meta.edge_features.len(), model.meta.arch.out);
        let type_ = call.atoms.type_;
        let (fs, deep) = self.block_features(fe, b, waiting, call);
        // the trust weights, and the rows of the eligible contacts in list order
        let (mut weight, mut row_of, mut rows, mut m) = ([0.0; LANE_BLOCK], [0u8; LANE_BLOCK], [0u8; LANE_BLOCK], 0);
        for (k, w) in waiting.iter().enumerate() {
            weight[k] = self.weight(fe, &deep, k, w, type_);
            if weight[k] > 0.0 {
                (row_of[k], rows[m]) = (m as u8, k as u8);
                m += 1;
            }
        }
        let Parts { lane_out, lane_bufs, block_forces, .. } = parts;
        if m > 0 {
            let mut norm = [[0.0; LANE_BLOCK]; MAX_EDGE_FEATURES];
            norm[..nf].copy_from_slice(&fe.raw[..nf]);
            model.edge_norm.apply_columns(&mut norm[..nf]);
            if lane_out.len() < LANE_ROWS * n_out {
                lane_out.resize(LANE_ROWS * n_out, 0.0);
            }
            let rows = &rows[..m];
            let fill = |_: usize, mm: usize, xt: &mut [f32]| {
                for (f, col) in norm[..nf].iter().enumerate() {
                    let dst = &mut xt[f * LANE_ROWS..(f + 1) * LANE_ROWS];
                    for (v, &k) in dst[..mm].iter_mut().zip(rows) {
                        *v = col[k as usize] as f32;
                    }
                    dst[mm..].fill(0.0);
                }
            };
            let t0 = Instant::now();
            net.forward_edge_lanes(m, fill, &mut lane_out[..m * n_out], lane_bufs);
            stats.inference_seconds += t0.elapsed().as_secs_f64();
        }
        let (atoms, step) = (&call.atoms, &call.step);
        // the eligible contacts' forces as vectors: Model::force_of_outputs and
        // ContactForces::from_normal_tangential of each, bit for bit (block_edge_forces)
        let mut raw = [[0.0; LANE_BLOCK]; 4];
        for (k, &wk) in weight[..waiting.len()].iter().enumerate() {
            if wk > 0.0 {
                let r = row_of[k] as usize;
                for (o, &v) in lane_out[r * n_out..(r + 1) * n_out].iter().enumerate() {
                    raw[o][k] = v as f64;
                }
            }
        }
        let mut y = [[0.0; LANE_BLOCK]; 3];
        let n_y = model.out.outputs_block(model.meta.normal_output, &raw, n_out, &fe.raw[EDGE_DELTA_OVER_R], &fe.raw[1], self.damping.map(|c| &fe.raw[c]), &mut y);
        let (mut fsn, mut fst) = ([0.0; LANE_BLOCK], [0.0; LANE_BLOCK]);
        for k in 0..waiting.len() {
            (fsn[k], fst[k]) = model.meta.output_unit.scales(fs[k], fe.raw[EDGE_DELTA_OVER_R][k], fe.raw[1][k], fe.xi_len[k], fe.vt_len[k]);
        }
        let d = &b.detail;
        let outputs = BlockOutputs { y: &y, n_y, fs: &fsn, fst: &fst, nx: &d.nx, radi: &b.input.radi, radj: &b.input.radj, delta: &d.delta };
        let bf = &mut **block_forces;
        block_edge_forces(fe, &outputs, model.meta.basis_eps, bf);
        let (mut dev_sum, mut dev_n) = (0.0, 0u64);
        for (k, w) in waiting.iter().enumerate() {
            let c_model = w.model.unwrap_unchecked();
            let (analytic, lever) = lane_contact(b, k);
            let eligible = weight[k] > 0.0;
            let (fnl, ftl, forces) = if eligible {
                let (fnl, ftl) = (bf.fn_total[k], lane_vec(&bf.ft, k));
                (fnl, ftl, ContactForces { force: lane_vec(&bf.force, k), torque_i: lane_vec(&bf.torque_i, k), torque_j: lane_vec(&bf.torque_j, k), fn_total: fnl, ft: ftl, fr: [0.0; 3], twist: 0.0 })
            } else {
                (f64::NAN, [f64::NAN; 3], ContactForces::from_normal_tangential(f64::NAN, [f64::NAN; 3], &lever))
            };
            let learned = with_resistance_of(&analytic, Resists::of(c_model), &lever, forces);
            let decided = Decided { eligible, weight: weight[k], mu: c_model.tangential.mu(), slip_mu: super::slip::slip_mu(c_model), counted: w.slot.counted, factor_lj: w.factor_lj, i: w.i, j: w.j };
            let (f, wt) = decided.force(fnl, &ftl, learned, &analytic, &lever, friction, trust, atoms, step, stats, (&mut dev_sum, &mut dev_n));
            to.put(Emitted { i: w.i, j: w.j, factor_lj: w.factor_lj, dx: lane_vec(&b.input.dx, k), rinv: b.detail.rinv[k], heat: 0.0, slot: w.slot, forces: f, learned: wt > 0.0 }, atoms.nlocal, step);
        }
        shadow.0 += dev_sum;
        shadow.1 += dev_n;
    }
}

crate::wide::wide_dispatch! {
    /// [`walk_spans`]' walk of one thread's span, compiled for AVX-512 and AVX2 too and picked at
    /// run time (as [`lane_walk`]).
    #[inline(always)]
    unsafe fn span_walk / span_walk_avx512 / span_walk_avx2 / span_walk_any (table: &TypePairTable, span: LaneSpan, call: &ForceCall, read: &LaneRead, parts: &mut Parts, fe: &mut BlockFeatures, to: &mut Emit, stats: &mut LearnedStats, shadow: &mut (f64, u64)) -> Option<StepStats> {
        for_each_lane_block_in(table, span, call, &mut (), |b, waiting, _, _| read.take(parts, fe, b, waiting, call, to, stats, shadow))
    }
}

crate::wide::wide_dispatch! {
    /// [`lane_pass`]'s walk, compiled for AVX-512 and AVX2 too and picked at run time (see
    /// [`LaneRead::take_direct`] for why the values are the same).
    #[inline(always)]
    unsafe fn lane_walk / lane_walk_avx512 / lane_walk_avx2 / lane_walk_any (table: &TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs, read: &LaneRead, parts: &mut Parts, fe: &mut BlockFeatures, applied: &mut Vec<Applied>, stats: &mut LearnedStats, shadow: &mut (f64, u64)) -> Option<StepStats> {
        for_each_lane_block(table, history, call, out, |b, waiting, _, out| read.take(parts, fe, b, waiting, call, &mut Emit::Now(out, applied), stats, shadow))
    }
}

/// Listed pairs per thread below which [`lane_pass`] uses fewer threads (about 16 lane
/// blocks of contacts on a dense packing): less work than that does not pay the hand-over.
const PAIRS_PER_THREAD_MIN: usize = 1024;

/// Listed pairs per thread and round of [`lane_pass`] (a round's decided forces are
/// kept until all its threads are done: about 4 MB per thread on a dense packing).
const ROUND_PAIRS: usize = 1 << 15;

/// One thread's buffers in [`lane_pass`] (kept in [`LearnedScratch`] from one call to
/// the next).
#[derive(Debug, Default)]
struct LaneThread {
    parts: Parts,
    features: Box<BlockFeatures>,
    /// The decided forces of the thread's span in this round, in list order.
    emitted: Vec<Emitted>,
    stats: LearnedStats,
    shadow: (f64, u64),
}

/// A force call shared by the threads of [`lane_pass`]: LAMMPS's arrays, which they only
/// read (its list holds raw pointers, so it is not `Sync` by itself).
struct SharedCall<'c, 'a>(&'c ForceCall<'a>);
// SAFETY: the threads only read the call's arrays, which LAMMPS does not change while the
// calling thread waits for them.
unsafe impl Sync for SharedCall<'_, '_> {}

/// Phase 1 of a per-contact model on the lane walk ([`for_each_lane_block`]; see
/// [`compute_learned`] for when), block after block ([`LaneRead::take`]), with the blocks of
/// [`BLOCK`] contacts through the network, the trust checks and into LAMMPS's arrays as the walk
/// fills them (on one thread the last, partial one is left to [`compute_learned`]; on several,
/// each span's last one is its thread's, in [`walk_spans`]).
///
/// On `threads` > 1 threads of the current rayon pool: in rounds of at most [`ROUND_PAIRS`]
/// listed pairs per thread, the list's entries are cut into one span per thread (the same number
/// of listed pairs each); each thread walks its span ([`LaneRead::take`]: the law, which advances
/// the span's histories, the features, the network, the trust checks) and keeps each decided
/// force, but the first span's go into LAMMPS's arrays at once; then the calling thread puts the
/// others' into LAMMPS's arrays in list order. Every contact's numbers are those of one thread
/// (a row of the network does not depend on the other rows of its batch), and they are added in
/// the same order, so the forces, torques, virials and histories are those of one thread bit for
/// bit; the work sums of [`LearnedStats`] are added in another order.
#[allow(clippy::too_many_arguments)]
unsafe fn lane_pass(
    setup: LearnedSetup,
    history: &mut ContactHistory,
    scratch: &mut LearnedScratch,
    call: &ForceCall,
    out: &mut StepOutputs,
    stats: &mut LearnedStats,
    shadow: &mut (f64, u64),
    threads: usize,
) -> StepStats {
    let LearnedSetup { table, model, trust, single_rank } = setup;
    let LearnedScratch { parts, untrusted_types, material_inputs, serial, applied, banded, features, lane_threads, round_pairs, lane_path, .. } = scratch;
    // on several threads each thread's network runs serially
    let read = LaneRead::new(model, trust, banded_for(banded, model, trust.margin, trust.blend), untrusted_types, material_inputs, single_rank, *serial || threads > 1, *lane_path);
    if threads <= 1 {
        let walk = lane_walk(table, history, call, out, &read, parts.emptied(), &mut **features, applied, stats, shadow);
        return walk.expect("lane_pass runs on a table with a lane kind");
    }
    if lane_threads.len() < threads {
        lane_threads.resize_with(threads, Default::default);
    }
    let workers = &mut lane_threads[..threads];
    for w in workers.iter_mut() {
        (w.stats, w.shadow) = (LearnedStats::default(), (0.0, 0));
    }
    let round = if *round_pairs > 0 { *round_pairs } else { ROUND_PAIRS };
    let shared = SharedCall(call);
    let mut walk = StepStats::default();
    let mut rest = LaneSpan::whole(history, call, out);
    loop {
        let (now, later) = rest.split_after_pairs(round * threads);
        let w = walk_spans(table, now, &read, workers, &shared, Some((&mut *out, &mut *applied)));
        (walk.pairs, walk.contacts) = (walk.pairs + w.pairs, walk.contacts + w.contacts);
        // the first span's forces are in already
        for w in workers[1..].iter_mut() {
            for e in &w.emitted {
                e.deliver(call.atoms.nlocal, &call.step, out, applied);
            }
            w.emitted.clear();
        }
        if later.is_empty() {
            break;
        }
        rest = later;
    }
    for w in workers.iter() {
        stats.absorb(&w.stats);
        (shadow.0, shadow.1) = (shadow.0 + w.shadow.0, shadow.1 + w.shadow.1);
    }
    walk
}

/// `span` cut into one span per thread of `workers` (in proportion to their listed pairs),
/// walked by [`LaneRead::take`] on the threads in parallel (each span's last block through the
/// network too); the walk's counts. The first span's forces go into LAMMPS's arrays at once
/// (`first`: the outputs and the `single()` records), since in list order they come before all
/// the others' (which no thread writes meanwhile); every other span keeps them in its thread's
/// buffers.
unsafe fn walk_spans(table: &TypePairTable, span: LaneSpan, read: &LaneRead, workers: &mut [LaneThread], call: &SharedCall, first: Option<(&mut StepOutputs, &mut Vec<Applied>)>) -> StepStats {
    if let [w] = workers {
        let call = call.0;
        let LaneThread { parts, features, emitted, stats, shadow } = w;
        let mut to = match first {
            Some((out, applied)) => Emit::Now(out, applied),
            None => Emit::Later(emitted),
        };
        let parts = parts.emptied();
        let fe = &mut **features;
        let walk = span_walk(table, span, call, read, parts, fe, &mut to, stats, shadow);
        if !parts.contacts.is_empty() {
            parts.run_block(read.model, read.trust, &call.atoms, read.single_rank, &call.step, &mut to, stats, shadow, true);
        }
        return walk.expect("lane_pass runs on a table with a lane kind");
    }
    let half = workers.len() / 2;
    let pairs = span.pairs() * half / workers.len();
    let (sa, sb) = span.split_after_pairs(pairs);
    let (wa, wb) = workers.split_at_mut(half);
    let (a, b) = rayon::join(|| walk_spans(table, sa, read, wa, call, first), || walk_spans(table, sb, read, wb, call, None));
    StepStats { pairs: a.pairs + b.pairs, contacts: a.contacts + b.contacts }
}

/// Phase 2: the network. A per-contact model runs on its batch; a message-passing one on the
/// contact graph (nodes are particles; on one rank a ghost is the owned atom with its ID),
/// restricted to the receptive field of the eligible contacts.
fn predict(model: &Model, scratch: &mut LearnedScratch, call: &ForceCall, exchange: Option<&dyn NodeExchange>) {
    if model.meta.arch.message_passing == 0 {
        scratch.parts.batch.run(model, !scratch.serial);
    } else {
        scratch.parts.graph.run(model, call.atoms.x.len(), call.atoms.radius, !scratch.serial, exchange);
    }
}

/// Phase 3: each contact takes its learned force unless it is untrusted (not eligible, a
/// non-finite prediction, above the Coulomb bound, above `max_ratio` times the analytic force),
/// then its force goes into LAMMPS's arrays.
#[allow(clippy::too_many_arguments)]
unsafe fn trust_and_accumulate(scratch: &mut LearnedScratch, model: &Model, trust: &TrustSettings, atoms: &AtomArrays, single_rank: bool, step: &StepSettings, out: &mut StepOutputs, stats: &mut LearnedStats, shadow: &mut (f64, u64)) {
    let LearnedScratch { parts, applied, .. } = scratch;
    trust_block(parts, model, trust, atoms, single_rank, step, &mut Emit::Now(out, applied), stats, shadow);
}

/// Where [`trust_block`] puts each contact's force: into LAMMPS's arrays at once (and its
/// `single()` record into the vector), or into a thread's list for the calling thread to deliver
/// in list order ([`lane_pass`]).
enum Emit<'v, 'o> {
    Now(&'v mut StepOutputs<'o>, &'v mut Vec<Applied>),
    Later(&'v mut Vec<Emitted>),
}

/// A contact's decided force, with what LAMMPS's arrays and `single()` take.
#[derive(Clone, Copy, Debug)]
struct Emitted {
    i: usize,
    j: usize,
    factor_lj: f64,
    dx: Vec3,
    rinv: f64,
    heat: f64,
    slot: ListSlot,
    forces: ContactForces,
    learned: bool,
}

impl Emitted {
    /// The force into LAMMPS's arrays (and the heat flow, when they hold one) and its record
    /// into `applied`.
    #[inline(always)]
    unsafe fn deliver(&self, nlocal: usize, step: &StepSettings, out: &mut StepOutputs, applied: &mut Vec<Applied>) {
        let f = &self.forces;
        accumulate(self.i, self.j, nlocal, self.factor_lj, f, &self.dx, step, out);
        if let Some(heatflow) = out.heatflow.as_deref_mut() {
            accumulate_heat(self.i, self.j, nlocal, self.heat, step.newton_pair, heatflow);
        }
        applied.push(Applied { ii: self.slot.ii, jj: self.slot.jj, i: self.i, j: self.j, fn_total: f.fn_total, ft: f.ft, fr: f.fr, twist: f.twist, dx: self.dx, rinv: self.rinv, learned: self.learned });
    }
}

impl Emit<'_, '_> {
    /// The decided force `e` where this says: into LAMMPS's arrays now, or kept in the list.
    #[inline(always)]
    unsafe fn put(&mut self, e: Emitted, nlocal: usize, step: &StepSettings) {
        match self {
            Emit::Now(out, applied) => e.deliver(nlocal, step, out, applied),
            Emit::Later(emitted) => emitted.push(e),
        }
    }
}

/// Contacts per block of a per-contact model (see [`compute_learned`]): two chunks of the
/// network, about 1 MB of contact records.
const BLOCK: usize = 2 * crate::model::network::CHUNK;

/// What phase 1 fills and [`trust_block`] works on (in [`LearnedScratch`], and in each thread's
/// [`LaneThread`]): a block of contacts with its batch or graph and their network outputs, and
/// the buffers trust_block fills.
#[derive(Debug, Default)]
struct Parts {
    /// The touching contacts, in list order.
    contacts: Vec<Contact>,
    /// Per-contact model (M = 0): the eligible contacts' normalised features and the network.
    batch: ContactBatch,
    /// Message passing (M > 0): the contact graph, its receptive field and the network.
    graph: GraphBatch,
    /// The lane walk of an f32 model on the lane kernels ([`LaneRead::take_direct`]): one
    /// block's network outputs [rows, out] and the kernels' buffers.
    lane_out: Vec<f32>,
    lane_bufs: [Vec<f32>; 2],
    /// Its forces ([`block_edge_forces`]).
    block_forces: Box<BlockForces>,
    /// With newton off on one rank, the force of each contact of a block and whether it is
    /// learned, kept until the twin listings are mirrored, and the counted listing of each
    /// (tag_i, tag_j) contact with a ghost.
    finals: Vec<(ContactForces, bool)>,
    twin_of: FxHashMap<(i32, i32), u32>,
}

impl Parts {
    /// These parts with no contacts, batch rows or graph yet (a new force call's phase 1).
    fn emptied(&mut self) -> &mut Self {
        self.contacts.clear();
        self.batch.clear();
        self.graph.clear();
        self
    }

    /// A full block of a per-contact model's contacts through the network, the trust checks
    /// and into LAMMPS's arrays (`serial`: the network on this thread); the block is emptied for
    /// the next.
    #[allow(clippy::too_many_arguments)]
    unsafe fn run_block(&mut self, model: &Model, trust: &TrustSettings, atoms: &AtomArrays, single_rank: bool, step: &StepSettings, to: &mut Emit, stats: &mut LearnedStats, shadow: &mut (f64, u64), serial: bool) {
        let t0 = Instant::now();
        self.batch.run(model, !serial);
        stats.inference_seconds += t0.elapsed().as_secs_f64();
        trust_block(self, model, trust, atoms, single_rank, step, to, stats, shadow);
        self.contacts.clear();
        self.batch.clear();
    }
}

/// Phase 3 on one block of contacts (all the call's, or a per-contact model's block): each
/// contact's force goes where `to` says; the shadow deviation's sum and count go into `shadow`.
#[allow(clippy::too_many_arguments)]
unsafe fn trust_block(parts: &mut Parts, model: &Model, trust: &TrustSettings, atoms: &AtomArrays, single_rank: bool, step: &StepSettings, to: &mut Emit, stats: &mut LearnedStats, shadow: &mut (f64, u64)) {
    let (nlocal, tag) = (atoms.nlocal, atoms.tag);
    let friction = model.meta.friction;
    let per_contact = model.meta.arch.message_passing == 0;
    let coarse = model.meta.is_coarse();
    let (mut dev_sum, mut dev_n) = (0.0, 0u64);
    let Parts { contacts, batch, graph, finals, twin_of, .. } = parts;
    let (contacts, batch, graph) = (contacts.as_slice(), &*batch, &*graph);
    finals.clear();
    // newton off on one rank: the second listing of a contact takes the first's force (below),
    // so the forces are kept until all are known; otherwise each goes into LAMMPS's arrays at once
    let twins = !step.newton_pair && single_rank;
    let mut emit = |c: &Contact, f: &ContactForces, own: bool| to.put(Emitted { i: c.i, j: c.j, factor_lj: c.factor_lj, dx: c.dx, rinv: c.rinv, heat: c.heat, slot: c.slot, forces: *f, learned: own }, nlocal, step);
    for (k, c) in contacts.iter().enumerate() {
        let (fnl, ftl) = match (c.eligible(), per_contact) {
            (false, _) => (f64::NAN, [f64::NAN; 3]),
            (true, true) => batch.force(model, c.row as usize, &c.frame),
            (true, false) => graph.force(model, k, &c.frame).unwrap_or((f64::NAN, [f64::NAN; 3])),
        };
        let learned = with_resistance(c, ContactForces::from_normal_tangential(fnl, ftl, &c.lever));
        // a contact listed twice (newton off) counts once
        let n = c.slot.counted as u64;
        if coarse {
            let (f, own) = coarse_force(c, fnl, ftl, learned, friction, trust, n, stats);
            if twins {
                finals.push((f, own));
            } else {
                emit(c, &f, own);
            }
            continue;
        }
        let d = Decided { eligible: c.eligible(), weight: c.weight, mu: c.mu, slip_mu: c.slip_mu, counted: c.slot.counted, factor_lj: c.factor_lj, i: c.i, j: c.j };
        let (f, w) = d.force(fnl, &ftl, learned, &c.analytic, &c.lever, friction, trust, atoms, step, stats, (&mut dev_sum, &mut dev_n));
        if twins {
            finals.push((f, w > 0.0));
        } else {
            emit(c, &f, w > 0.0);
        }
    }
    // newton off on one rank lists a contact across a periodic boundary twice, from each of its
    // atoms, with ghost coordinates that differ from the owned ones by round-off: the network
    // (f32) can give the two listings forces an ulp apart, and then momentum is not conserved.
    // The listing that does not count takes the mirrored force of the one that does.
    if twins {
        twin_of.clear();
        for (k, c) in contacts.iter().enumerate() {
            if c.j >= nlocal && c.slot.counted {
                twin_of.insert((tag[c.i], tag[c.j]), k as u32);
            }
        }
        for (k, c) in contacts.iter().enumerate() {
            if c.j < nlocal || c.slot.counted {
                continue;
            }
            let Some(&t) = twin_of.get(&(tag[c.j], tag[c.i])) else { continue };
            let twin = &contacts[t as usize];
            // the same contact, not another periodic image of the pair
            if len3(&add3(&twin.dx, &c.dx)) > 1e-9 * len3(&c.dx) {
                continue;
            }
            let (f, own) = finals[t as usize];
            // (j, i) has the opposite normal and relative rotation: the same F_r and M_t
            let mirrored = ContactForces { force: scale3(-1.0, &f.force), torque_i: f.torque_j, torque_j: f.torque_i, fn_total: f.fn_total, ft: scale3(-1.0, &f.ft), fr: f.fr, twist: f.twist };
            finals[k] = (mirrored, own);
        }
        for (c, (f, own)) in contacts.iter().zip(finals.iter()) {
            emit(c, f, *own);
        }
    }
    shadow.0 += dev_sum;
    shadow.1 += dev_n;
}

/// What the trust checks of a (not coarse) contact read besides its forces ([`Decided::force`]).
struct Decided {
    /// Whether it may take a learned force, and its trust weight (envelope, floor, material).
    eligible: bool,
    weight: f64,
    /// The friction coefficient of the pair's model, and that of its slip (0: none).
    mu: f64,
    slip_mu: f64,
    /// Whether this listing counts in the statistics (a contact listed twice counts once).
    counted: bool,
    factor_lj: f64,
    i: usize,
    j: usize,
}

impl Decided {
    /// The force a contact takes, from the network's (F_ntot `fnl`, F_t `ftl`, and `learned`,
    /// the contact forces they make) and the analytic law's, and its weight w (0: the analytic
    /// force; 1: the learned one; else the blend): the trust weight, times the Coulomb guard's
    /// and the size guard's (a non-finite prediction: 0). Counts each outcome in `stats`, the
    /// shadow deviation of a learned force in `dev` (sum, count) and, with
    /// [`TrustSettings::work_stats`], the work relative to the analytic force.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn force(&self, fnl: f64, ftl: &Vec3, mut learned: ContactForces, analytic: &ContactForces, lever: &Lever, friction: bool, trust: &TrustSettings, atoms: &AtomArrays, step: &StepSettings, stats: &mut LearnedStats, dev: (&mut f64, &mut u64)) -> (ContactForces, f64) {
        // no blend band at all: the guards are hard steps
        let hard = trust.blend <= 0.0 && trust.blend_floor <= 0.0;
        let n = self.counted as u64;
        let mut w = self.weight;
        let mut ftl = *ftl;
        // a contact the law finds sliding: its tangential force on the Coulomb limit of the
        // learned normal force (super::slip), the torques of the change added
        let mut slipping = false;
        if friction && trust.slip && self.eligible && fnl.is_finite() {
            let s = super::slip::slip_weight(analytic, self.slip_mu, trust.slip_band);
            if s > 0.0 {
                let ft = super::slip::pinned_tangential(fnl, &ftl, analytic, self.slip_mu, s);
                let change = sub3(&ft, &ftl);
                let (ti, tj) = crate::contact::contact_torques(&lever.nx, &change, lever.radi, lever.radj, lever.delta);
                learned.force = add3(&learned.force, &change);
                learned.torque_i = add3(&learned.torque_i, &ti);
                learned.torque_j = add3(&learned.torque_j, &tj);
                learned.ft = ft;
                ftl = ft;
                slipping = true;
            }
        }
        let ftl = &ftl;
        if !self.eligible {
            stats.outside_envelope += n;
        } else if !(fnl.is_finite() && learned.force.iter().all(|v| v.is_finite())) {
            stats.non_finite += n;
            w = 0.0;
        } else {
            let coulomb = if friction { coulomb_weight(ftl, self.mu * fnl.abs(), trust.coulomb_tol, hard) } else { 1.0 };
            if coulomb == 0.0 {
                stats.coulomb += n;
                w = 0.0;
            } else {
                let ratio = ratio_weight(&learned.force, &analytic.force, trust.max_ratio, hard);
                if ratio == 0.0 {
                    stats.too_large += n;
                }
                w *= coulomb * ratio;
            }
        }
        // counted where the pinned force is (part of) the force applied
        if slipping && w > 0.0 {
            stats.slipping += n;
        }
        let f = if w == 0.0 {
            stats.fallback += n;
            *analytic
        } else if w == 1.0 {
            if trust.shadow && self.counted {
                let d = len3(&sub3(&learned.force, &analytic.force)) / len3(&analytic.force).max(1e-300);
                *dev.0 += d;
                *dev.1 += 1;
                stats.shadow_max = stats.shadow_max.max(d);
            }
            learned
        } else {
            stats.blended += n;
            learned.blended_with(analytic, w)
        };
        if w > 0.0 && self.counted && trust.work_stats {
            let work = step.dt * self.factor_lj * power_relative_to(&f, analytic, atoms, self.i, self.j);
            if w == 1.0 {
                stats.learned_work += work;
            } else {
                stats.blend_work += work;
            }
        }
        (f, w)
    }
}

/// The power [energy/time] of the contact force `f` relative to `analytic`: with
/// d = f - analytic, d.force . (v_i - v_j) + d.torque_i . omega_i + d.torque_j . omega_j (the
/// force on j is -force), at the atoms' velocities and angular velocities of the call.
#[inline(always)]
fn power_relative_to(f: &ContactForces, analytic: &ContactForces, atoms: &AtomArrays, i: usize, j: usize) -> f64 {
    let df = sub3(&f.force, &analytic.force);
    let (dti, dtj) = (sub3(&f.torque_i, &analytic.torque_i), sub3(&f.torque_j, &analytic.torque_j));
    dot3(&df, &sub3(&atoms.v[i], &atoms.v[j])) + dot3(&dti, &atoms.omega[i]) + dot3(&dtj, &atoms.omega[j])
}

/// `forces` (a learned normal and tangential force of contact `c`) with the rolling and twisting
/// torques of the analytic law added. The network predicts neither, so every contact takes
/// them from the fallback law, computed with the analytic normal force: the rolling and twisting
/// histories advance with the analytic law in the analytic pass (as the data sets record them),
/// and their slip resets use its |F_n|, so that torques and histories stay consistent; the
/// learned |F_n| would cap a history that the analytic |F_n| had reset.
#[inline(always)]
fn with_resistance(c: &Contact, forces: ContactForces) -> ContactForces {
    with_resistance_of(&c.analytic, c.resistance, &c.lever, forces)
}

/// [`with_resistance`] of a contact with the analytic forces `a`, the sub-models `resistance`
/// and the lever `lever`.
#[inline(always)]
fn with_resistance_of(a: &ContactForces, resistance: Resists, lever: &Lever, forces: ContactForces) -> ContactForces {
    forces.with_resistance(resistance.rolling.then_some(a.fr), resistance.twisting.then_some(a.twist), lever)
}

/// The force of a coarse model's contact (module doc) and whether it is the network's own
/// prediction; counts the rest in `stats`.
#[allow(clippy::too_many_arguments)]
fn coarse_force(c: &Contact, fnl: f64, ftl: Vec3, learned: ContactForces, friction: bool, trust: &TrustSettings, n: u64, stats: &mut LearnedStats) -> (ContactForces, bool) {
    let mut own = true;
    if c.clamped {
        stats.outside_envelope += n;
        own = false;
    }
    let f = if !(fnl.is_finite() && learned.force.iter().all(|v| v.is_finite())) {
        stats.non_finite += n;
        own = false;
        with_resistance(c, ContactForces::from_normal_tangential(0.0, [0.0; 3], &c.lever))
    } else {
        let bound = (1.0 + trust.coulomb_tol) * c.mu * fnl.abs();
        let ft = len3(&ftl);
        if friction && ft > bound + 1e-300 {
            stats.coulomb += n;
            own = false;
            with_resistance(c, ContactForces::from_normal_tangential(fnl, scale3(bound / ft, &ftl), &c.lever))
        } else {
            learned
        }
    };
    if !own {
        stats.fallback += n;
    }
    (f, own)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::features::{DampingUnit, NormalOutput, OutputUnit};
    use crate::pair::style::OnCallerBehalf;
    use crate::pair::test_scene::{scene_of, table_of};
    use crate::pair::{NeighborList, StepSettings};

    /// The learned loop on the lane walk (direct: on one thread, on two threads, on three
    /// threads in small rounds; with contact records, as an f64 model or a CPU without lane
    /// kernels runs it: on one and on two threads) and on the contact-by-contact walk, on the shared test scene with the
    /// shipped per-contact model (some contacts inside its envelope, some in its bands, some
    /// outside), over several calls as the spheres move: the same forces, torques, virials,
    /// histories, counts and `single()` records, bit for bit, newton on (one rank) and off
    /// (several ranks: a rank's blocks are its own).
    #[test]
    fn the_lane_walk_gives_the_learned_forces_of_the_contact_by_contact_walk() {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lammps-inputs/models");
        // m0, its weights read as outputs over the contact loads (both walks scale them alike),
        // m0_restitution, which takes e as an input (both walks give it the pair's e),
        // m0_restitution_diss, whose normal output is dissipative, and m0 with tight guards, so
        // that the size and Coulomb guards weigh and refuse some learned forces. Each
        // configuration runs on one build of the wide loops, in turn (crate::wide; the reference
        // walk is the same on every build); the tight guards come twice, on the AVX2 and on the
        // baseline build.
        let tight = TrustSettings { max_ratio: 1.02, coulomb_tol: 0.01, ..Default::default() };
        // m0_restitution_diss's weights also read as an elastic output over the elastic load with
        // tangential outputs over the tangential load (NormalOutput::DissipativeLoad,
        // OutputUnit::TangentialLoad).
        let (diss, load) = (NormalOutput::Dissipative { exponent: 1.5 }, NormalOutput::DissipativeLoad { exponent: 1.5 });
        // The last reads them with the damping in units of the pairs' zeta(e) (DampingUnit).
        let (one, zeta) = (DampingUnit::One, DampingUnit::RestitutionDampingRatio);
        let configs = [
            ("m0.gnn", OutputUnit::ForceScale, NormalOutput::Total, one, TrustSettings::default()),
            ("m0.gnn", OutputUnit::ForceScale, NormalOutput::Total, one, tight),
            ("m0.gnn", OutputUnit::ContactLoad { exponent: 1.5 }, NormalOutput::Total, one, TrustSettings::default()),
            ("m0_restitution.gnn", OutputUnit::ForceScale, NormalOutput::Total, one, TrustSettings::default()),
            ("m0_restitution_diss.gnn", OutputUnit::ForceScale, diss, one, TrustSettings::default()),
            ("m0.gnn", OutputUnit::ForceScale, NormalOutput::Total, one, tight),
            ("m0_restitution_diss.gnn", OutputUnit::TangentialLoad { exponent: 1.5 }, load, one, TrustSettings::default()),
            ("m0_restitution_diss.gnn", OutputUnit::ForceScale, load, zeta, TrustSettings::default()),
        ];
        for (c, (file, unit, normal, damping_unit, trust)) in configs.into_iter().enumerate() {
            let _cap = crate::wide::Wide::cap(crate::wide::Wide::ALL[c % 3]);
            let mut refused = 0;
            let mut model = Model::load(&models.join(file)).unwrap();
            assert_eq!(model.meta.normal_output.is_dissipative(), normal.is_dissipative());
            (model.meta.output_unit, model.meta.normal_output, model.meta.damping_unit) = (unit, normal, damping_unit);
            assert_eq!(model.meta.damping_column().is_some(), damping_unit != one);
            assert!(model.meta.arch.message_passing == 0 && model.meta.friction);
            // more contacts than a block of the per-contact loop (BLOCK) in each call
            let sc = scene_of(16);
            let na = sc.x.len();
            let ilist: Vec<i32> = (0..na as i32).collect();
            let numneigh: Vec<i32> = sc.neigh.iter().map(|l| l.len() as i32).collect();
            let firstneigh: Vec<*const i32> = sc.neigh.iter().map(|l| l.as_ptr()).collect();
            let lines = [("hertz/material 1e7 0.5 0.3", "hertz/material 1.2e7 0.5 0.3", "mindlin NULL 1.0 0.5", "mindlin NULL 1.0 0.4"), ("hertz/material 1e7 0.5 0.3", "hertz/material 1e7 0.5 0.3", "mindlin NULL 1.0 0.5 rolling sds 1e3 50 0.1", "mindlin NULL 1.0 0.5 rolling sds 1e3 50 0.1")];
            for (n1, n2, t1, t2) in lines {
                let table = table_of([&format!("{n1} damping coeff_restitution tangential {t1}"), &format!("{n2} damping coeff_restitution tangential {t2}"), ""]);
                assert!(table.lane_kind().is_some());
                for (newton_pair, single_rank) in [(true, true), (false, false)] {
                    let mut hist: Vec<ContactHistory> = (0..6).map(|_| ContactHistory::new(table.history_len())).collect();
                    // the reference (the contact-by-contact walk) first
                    let mut scratch = [
                        LearnedScratch { serial: true, contact_walk: true, ..Default::default() },
                        LearnedScratch { serial: true, lane_path: LanePath::Direct, ..Default::default() },
                        LearnedScratch { lane_path: LanePath::Direct, ..Default::default() },
                        LearnedScratch { round_pairs: 1000, lane_path: LanePath::Direct, ..Default::default() },
                        LearnedScratch { serial: true, lane_path: LanePath::Records, ..Default::default() },
                        LearnedScratch { lane_path: LanePath::Records, ..Default::default() },
                    ];
                    // as init sets them: the type pairs' material inputs
                    for sc_ in scratch.iter_mut() {
                        sc_.material_inputs = super::super::ranges::TypePairInputs::new(&table, &model.meta.material_inputs).0;
                    }
                    let threads = [1, 1, 2, 3, 1, 2];
                    let pools: Vec<rayon::ThreadPool> = threads.iter().map(|&n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap()).collect();
                    let mut xs = sc.x.clone();
                    let (mut learned, mut fallback, mut blended) = (0, 0, 0);
                    for call in 0..5 {
                        let atoms = AtomArrays { nlocal: na, x: &xs, v: &sc.v, omega: &sc.omega, radius: &sc.radius, rmass: &sc.rmass, type_: &sc.type_, tag: &sc.tag, mask: &sc.mask, freeze_groupbit: 4, mass_rigid: None, temperature: None };
                        let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
                        let step = StepSettings { dt: 2e-6, history_update: call > 0, newton_pair, special_lj: [1.0, 0.5, 0.0, 1.0], vflag_global: true, vflag_atom: true };
                        let fc = ForceCall { atoms, list, step };
                        let mut results = Vec::new();
                        for ((h, sc_), pool) in hist.iter_mut().zip(scratch.iter_mut()).zip(&pools) {
                            let (mut fo, mut t, mut vir, mut va) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6], vec![[0.0; 6]; na]);
                            let mut out = StepOutputs { f: &mut fo, torque: &mut t, virial: &mut vir, vatom: Some(&mut va), heatflow: None };
                            // SAFETY: firstneigh points to numneigh valid indices below na.
                            // the force call's raw pointers on the pool, as PairStyle::compute runs it
                            let run = OnCallerBehalf(|| unsafe { compute_learned(LearnedSetup { table: &table, model: &model, trust: &trust, single_rank }, h, sc_, &fc, &mut out, None) });
                            let st = pool.install(move || run.call());
                            let applied: Vec<String> = sc_.applied.iter().map(|a| format!("{a:?}")).collect();
                            results.push((st, fo, t, vir, va, applied));
                        }
                        let b = &results[0];
                        for (arm, a) in results.iter().enumerate().skip(1) {
                            let on = format!("the lane walk on {} thread(s){}", threads[arm], [" direct", " direct", " direct, in rounds", " with contact records", " with contact records"][arm - 1]);
                            let same = |x: &[f64], y: &[f64], what: &str| {
                                if let Some(k) = (0..x.len()).find(|&k| x[k].to_bits() != y[k].to_bits()) {
                                    panic!("{unit:?}, {n1}, {t1}, newton {newton_pair}, call {call}: {what} value {k}: {:e} on {on} against {:e}", x[k], y[k]);
                                }
                            };
                            same(a.1.as_flattened(), b.1.as_flattened(), "force");
                            same(a.2.as_flattened(), b.2.as_flattened(), "torque");
                            same(&a.3, &b.3, "virial");
                            same(a.4.as_flattened(), b.4.as_flattened(), "per-atom virial");
                            for ii in 0..na {
                                same(hist[arm].row(ii), hist[0].row(ii), "history");
                            }
                            // Debug prints each f64 so that it reads back to the same bits
                            assert_eq!(a.5, b.5, "single() records on {on}");
                            let counts = |s: &LearnedStats| (s.walk, s.fallback, s.outside_envelope, s.non_finite, s.coulomb, s.too_large, s.blended, s.slipping);
                            assert_eq!(format!("{:?}", counts(&a.0)), format!("{:?}", counts(&b.0)), "counts on {on}");
                        }
                        // the threaded arms ran on their threads (rounds: more pairs than 3 rounds)
                        assert_eq!((scratch[2].lane_threads.len(), scratch[3].lane_threads.len()), (2, 3));
                        assert!(b.0.walk.pairs > 3 * 3 * 1000, "{} pairs", b.0.walk.pairs);
                        assert!(b.0.walk.contacts > BLOCK as u64, "{} contacts", b.0.walk.contacts);
                        refused += b.0.too_large + b.0.coulomb;
                        learned += b.0.walk.contacts - b.0.fallback;
                        fallback += b.0.fallback;
                        blended += b.0.blended;
                        for (p, vel) in xs.iter_mut().zip(&sc.v) {
                            for d in 0..3 {
                                p[d] += 2e-3 * vel[d];
                            }
                        }
                    }
                    assert!(learned > 0 && fallback > 0 && blended > 0, "{learned} learned, {fallback} fallback and {blended} blended contacts");
                }
            }
            if trust.max_ratio == tight.max_ratio {
                assert!(refused > 0, "configuration {c}: the tight guards refused no learned force");
            }
        }
    }
}
