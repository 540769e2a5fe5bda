//! The force loop of `pair_style gnn MODEL`: every touching pair of the neighbour list is first
//! evaluated by its analytic model (which also advances the contact history, so a contact can
//! move between the two at any step), then all contacts go through the network at once, and each
//! contact takes the learned force unless it is untrusted, in which case it keeps the analytic
//! one (the fallback). Untrusted means: a feature outside the training envelope (widened by
//! `margin`) or an overlap below the model's accuracy floor, a non-finite prediction, a tangential force above (1 + coulomb_tol) mu |F_n|, or a
//! force above `max_ratio` times the analytic one.
//!
//! The graph: nodes are particles; on one MPI rank a ghost atom is mapped to the owned atom with
//! its ID (periodic images are the same particle), so the node features and messages are those
//! of the periodic contact network; on several ranks a ghost is its own node.

use super::accumulate::accumulate;
use super::atoms::{AtomArrays, ForceCall, StepOutputs, StepSettings};
use super::contacts::{for_each_contact, AnalyticContact, StepStats};
use super::table::TypePairTable;
use crate::contact::vec3::*;
use crate::contact::ContactForces;
use crate::history::ContactHistory;
use crate::model::features::{edge_features, n_edge_features, EDGE_DELTA_OVER_R};
use crate::model::graph::{node_features, Graph};
use crate::model::Model;
use ndarray::Array2;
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
}

impl Default for TrustSettings {
    fn default() -> Self {
        TrustSettings { margin: 0.05, coulomb_tol: 0.05, max_ratio: 3.0, shadow: false, load_floor: true }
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
    /// Seconds spent in the network.
    pub inference_seconds: f64,
    /// Shadow: mean and maximum of |F_learned - F_analytic| / |F_analytic| over trusted contacts.
    pub shadow_mean: f64,
    pub shadow_max: f64,
}

/// What the learned loop keeps from one force call to the next.
#[derive(Debug, Default)]
pub struct LearnedScratch {
    /// The graph node of every atom (on one rank a ghost is the owned atom with its ID), and the
    /// (list build, nlocal, nall, one rank) it was made for: ghosts change only with the list.
    node_of: Vec<u32>,
    node_of_for: Option<(i64, usize, usize, bool)>,
}

impl LearnedScratch {
    /// The node of every atom of this call, rebuilt only when the neighbour list was.
    fn node_of(&mut self, atoms: &AtomArrays, build: i64, single_rank: bool) -> &[u32] {
        let nall = atoms.x.len();
        let key = (build, atoms.nlocal, nall, single_rank);
        if self.node_of_for != Some(key) {
            self.node_of.clear();
            if single_rank {
                let mut by_tag: FxHashMap<i32, u32> = FxHashMap::default();
                for a in 0..atoms.nlocal {
                    by_tag.insert(atoms.tag[a], a as u32);
                }
                self.node_of.extend((0..nall).map(|a| if a < atoms.nlocal { a as u32 } else { *by_tag.get(&atoms.tag[a]).unwrap_or(&(a as u32)) }));
            } else {
                self.node_of.extend(0..nall as u32);
            }
            self.node_of_for = Some(key);
        }
        &self.node_of
    }
}

/// A touching contact as the analytic pass leaves it for the network and the trust checks.
struct Contact<'m> {
    analytic: AnalyticContact<'m>,
    /// The tangential history xi the learned force takes [length] (0 without history).
    xi: Vec3,
    /// Force scale F_s of the contact's analytic normal model [force].
    fs: f64,
}

/// Computes every contact with the learned model and its analytic fallback, in three phases:
/// the analytic pass ([`analytic_pass`]), the graph ([`contact_graph`]) and the network, and
/// trust, fallback and accumulation ([`trust_and_accumulate`]).
///
/// # Safety
/// As [`super::compute_analytic`].
#[allow(clippy::too_many_arguments)]
pub unsafe fn compute_learned(
    table: &TypePairTable,
    history: &mut ContactHistory,
    model: &Model,
    trust: &TrustSettings,
    single_rank: bool,
    scratch: &mut LearnedScratch,
    call: &ForceCall,
    out: &mut StepOutputs,
) -> LearnedStats {
    let (contacts, walk) = analytic_pass(table, history, call, out);
    let mut stats = LearnedStats { walk, ..Default::default() };
    let (atoms, step) = (&call.atoms, &call.step);
    let node_of = scratch.node_of(atoms, call.list.build, single_rank);
    let (graph, eligible) = contact_graph(&contacts, model, trust, single_rank, node_of, atoms, step);
    let t0 = Instant::now();
    let pred = model.predict_needed(&graph, &eligible);
    stats.inference_seconds = t0.elapsed().as_secs_f64();
    trust_and_accumulate(&contacts, &pred, &eligible, model.meta.friction, trust, atoms.nlocal, step, out, &mut stats);
    stats
}

/// Phase 1: every touching contact evaluated by its analytic model, which also advances the
/// contact history (so a contact can move between learned and analytic at any step).
unsafe fn analytic_pass<'m>(table: &'m TypePairTable, history: &mut ContactHistory, call: &ForceCall, out: &mut StepOutputs) -> (Vec<Contact<'m>>, StepStats) {
    let mut contacts = Vec::new();
    let walk = for_each_contact(table, history, call, out, |c, hist, _| {
        // the learned force takes the history as stored after this step's update (a sliding
        // contact's reset onto the Coulomb limit included): the state the training records
        // hold (x, v, stored history) and from which the analytic force follows exactly
        let xi = if hist.len() >= 3 { [hist[0], hist[1], hist[2]] } else { [0.0; 3] };
        contacts.push(Contact { analytic: *c, xi, fs: c.model.normal.force_scale(c.g.reff) });
    });
    (contacts, walk)
}

/// Phase 2: the contact graph (nodes are particles; on one rank a ghost is the owned atom with
/// its ID) with its features, and which contacts may take a learned force: inside the envelope
/// widened by the margin and, with `load_floor`, at or above the model's accuracy floor.
fn contact_graph(contacts: &[Contact], model: &Model, trust: &TrustSettings, single_rank: bool, node_of: &[u32], atoms: &AtomArrays, step: &StepSettings) -> (Graph, Vec<bool>) {
    let nall = atoms.x.len();
    let friction = model.meta.friction;
    let nf = n_edge_features(friction);
    let mut edge_x = Array2::zeros((contacts.len(), nf));
    let mut frames = Vec::with_capacity(contacts.len());
    let (mut ei, mut ej) = (Vec::with_capacity(contacts.len()), Vec::with_capacity(contacts.len()));
    for (k, c) in contacts.iter().enumerate() {
        let row = edge_x.row_mut(k).into_slice().expect("rows of a standard-layout array are contiguous");
        frames.push(edge_features(&c.analytic.g, friction.then_some(&c.xi), c.fs, row));
        ei.push(node_of[c.analytic.i]);
        ej.push(node_of[c.analytic.j]);
    }
    // newton off lists a contact across a periodic boundary twice (once from each owner):
    // it sends its messages once
    let agg: Option<Vec<bool>> = (!step.newton_pair && single_rank)
        .then(|| contacts.iter().map(|c| c.analytic.j < atoms.nlocal || atoms.tag[c.analytic.i] < atoms.tag[c.analytic.j]).collect());
    let node_x = node_features(nall, &ei, &ej, atoms.radius, agg.as_deref());
    let graph = Graph { n_nodes: nall, edge_i: ei, edge_j: ej, edge_x, node_x, frames, agg };
    // contacts outside the envelope or below the accuracy floor fall back whatever the network
    // says: it runs on the receptive field of the others only
    let floor = if trust.load_floor { model.meta.accuracy_floor.map_or(0.0, |f| f.delta_over_r_min) } else { 0.0 };
    let mut eligible = model.inside_envelope(&graph, trust.margin);
    for (k, e) in eligible.iter_mut().enumerate() {
        *e &= graph.edge_x[[k, EDGE_DELTA_OVER_R]] >= floor;
    }
    (graph, eligible)
}

/// Phase 3: each contact takes its learned force unless it is untrusted (not eligible, a
/// non-finite prediction, above the Coulomb bound, above `max_ratio` times the analytic force),
/// then its force goes into LAMMPS's arrays.
#[allow(clippy::too_many_arguments)]
unsafe fn trust_and_accumulate(
    contacts: &[Contact],
    pred: &[Option<(f64, Vec3)>],
    eligible: &[bool],
    friction: bool,
    trust: &TrustSettings,
    nlocal: usize,
    step: &StepSettings,
    out: &mut StepOutputs,
    stats: &mut LearnedStats,
) {
    let (mut dev_sum, mut dev_n) = (0.0, 0u64);
    for (k, c) in contacts.iter().enumerate() {
        let a = &c.analytic;
        let (fnl, ftl) = pred[k].unwrap_or((f64::NAN, [f64::NAN; 3]));
        let learned = ContactForces::from_normal_tangential(fnl, ftl, &a.g);
        let mut trusted = true;
        if !eligible[k] {
            stats.outside_envelope += 1;
            trusted = false;
        } else if !(fnl.is_finite() && learned.force.iter().all(|v| v.is_finite())) {
            stats.non_finite += 1;
            trusted = false;
        } else if friction && len3(&ftl) > (1.0 + trust.coulomb_tol) * a.model.tangential.mu() * fnl.abs() + 1e-300 {
            stats.coulomb += 1;
            trusted = false;
        } else if len3(&learned.force) > trust.max_ratio * len3(&a.forces.force).max(1e-300) {
            stats.too_large += 1;
            trusted = false;
        }
        if !trusted {
            stats.fallback += 1;
        } else if trust.shadow {
            let d = len3(&sub3(&learned.force, &a.forces.force)) / len3(&a.forces.force).max(1e-300);
            dev_sum += d;
            dev_n += 1;
            stats.shadow_max = stats.shadow_max.max(d);
        }
        accumulate(a.i, a.j, nlocal, a.factor_lj, if trusted { &learned } else { &a.forces }, &a.g.dx, step, out);
    }
    if dev_n > 0 {
        stats.shadow_mean = dev_sum / dev_n as f64;
    }
}
