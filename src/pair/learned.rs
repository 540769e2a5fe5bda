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

use super::kernel::{assert_equal_lengths, pair_state, tally_virial, AtomArrays, NeighborList, StepOutputs, StepSettings, NEIGHMASK, SBBITS};
use crate::contact::vec3::*;
use crate::contact::{contact_geometry, evaluate, separation, ContactForces, ContactGeometry, ContactModel};
use crate::history::{ContactHistory, ListShape};
use crate::model::features::{edge_features, n_edge_features};
use crate::model::graph::{node_features, Graph};
use crate::model::accuracy::LOAD_FLOOR_KEY;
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
    pub contacts: u64,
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

struct Contact {
    i: usize,
    j: usize,
    factor_lj: f64,
    g: ContactGeometry,
    analytic: ContactForces,
    mu: f64,
    /// Force scale F_s of the contact's analytic normal model.
    fs: f64,
}

/// Computes every contact with the learned model and its analytic fallback.
///
/// # Safety
/// As [`super::compute_analytic`].
#[allow(clippy::too_many_arguments)]
pub unsafe fn compute_learned(
    models: &[Option<ContactModel>],
    ntypes: usize,
    history: &mut ContactHistory,
    model: &Model,
    trust: &TrustSettings,
    single_rank: bool,
    atoms: &AtomArrays,
    list: &NeighborList,
    step: &StepSettings,
    out: &mut StepOutputs,
) -> LearnedStats {
    let hlen = history.len_per_contact();
    let shape = ListShape { ilist: list.ilist, numneigh: list.numneigh, firstneigh: list.firstneigh };
    history.sync(list.build, &shape, atoms.tag);
    let nall = atoms.x.len();
    assert_equal_lengths(atoms, out);
    let stride = ntypes + 1;
    let friction = model.meta.friction;

    // 1. analytic pass: geometry, analytic force, history update; the learned inputs
    let mut contacts: Vec<Contact> = Vec::new();
    let mut xi_used: Vec<Vec3> = Vec::new();
    for (ii, &i) in list.ilist.iter().enumerate() {
        let i = i as usize;
        let itype = atoms.type_[i] as usize;
        let jnum = list.numneigh[i] as usize;
        let jlist = std::slice::from_raw_parts(list.firstneigh[i], jnum);
        let hrow = history.row_mut(ii);
        for (jj, &jraw) in jlist.iter().enumerate() {
            let factor_lj = step.special_lj[((jraw >> SBBITS) & 3) as usize];
            let j = (jraw & NEIGHMASK) as usize;
            if factor_lj == 0.0 {
                continue;
            }
            assert!(j < nall, "neighbour index {j} beyond nall {nall}");
            let jtype = atoms.type_[j] as usize;
            let Some(m) = &models[itype * stride + jtype] else { continue };
            let sep = separation(&atoms.x[i], &atoms.x[j], atoms.radius[i], atoms.radius[j]);
            let hist = &mut hrow[jj * hlen..(jj + 1) * hlen];
            if !sep.touching() {
                hist.iter_mut().for_each(|h| *h = 0.0);
                continue;
            }
            let state = pair_state(atoms, i, j);
            let g = contact_geometry(&state, &sep, m.geometry);
            let c = evaluate(m, &g, &mut hist[..m.history_len()], step.history_update, step.dt);
            // the learned force takes the history as stored after this step's update (a sliding
            // contact's reset onto the Coulomb limit included): the state the training records
            // hold (x, v, stored history) and from which the analytic force follows exactly
            xi_used.push(if hist.len() >= 3 { [hist[0], hist[1], hist[2]] } else { [0.0; 3] });
            contacts.push(Contact { i, j, factor_lj, g, analytic: c, mu: m.tangential.mu(), fs: m.normal.force_scale(g.reff) });
        }
    }
    let mut stats = LearnedStats { contacts: contacts.len() as u64, ..Default::default() };

    // 2. the graph and the network
    let node_of: Vec<u32> = if single_rank {
        let mut by_tag: FxHashMap<i32, u32> = FxHashMap::default();
        for a in 0..atoms.nlocal {
            by_tag.insert(atoms.tag[a], a as u32);
        }
        (0..nall).map(|a| if a < atoms.nlocal { a as u32 } else { *by_tag.get(&atoms.tag[a]).unwrap_or(&(a as u32)) }).collect()
    } else {
        (0..nall as u32).collect()
    };
    let nf = n_edge_features(friction);
    let mut edge_x = Array2::zeros((contacts.len(), nf));
    let mut frames = Vec::with_capacity(contacts.len());
    let (mut ei, mut ej) = (Vec::with_capacity(contacts.len()), Vec::with_capacity(contacts.len()));
    let mut fx = vec![0.0; nf];
    for (k, c) in contacts.iter().enumerate() {
        let frame = edge_features(&c.g, friction.then_some(&xi_used[k]), c.fs, &mut fx);
        edge_x.row_mut(k).assign(&ndarray::ArrayView1::from(&fx[..]));
        frames.push(frame);
        ei.push(node_of[c.i]);
        ej.push(node_of[c.j]);
    }
    // newton off lists a contact across a periodic boundary twice (once from each owner):
    // it sends its messages once
    let agg: Option<Vec<bool>> = (!step.newton_pair && single_rank)
        .then(|| contacts.iter().map(|c| c.j < atoms.nlocal || atoms.tag[c.i] < atoms.tag[c.j]).collect());
    let node_x = node_features(nall, &ei, &ej, atoms.radius, agg.as_deref());
    let graph = Graph { n_nodes: nall, edge_i: ei, edge_j: ej, edge_x, node_x, frames, target_fn: None, target_ft: None, agg };
    // contacts outside the envelope or below the accuracy floor fall back whatever the network
    // says: it runs on the receptive field of the others only
    let floor = if trust.load_floor { model.meta.metrics.get(LOAD_FLOOR_KEY).copied().unwrap_or(0.0) } else { 0.0 };
    let mut eligible = model.inside_envelope(&graph, trust.margin);
    for (k, e) in eligible.iter_mut().enumerate() {
        *e &= graph.edge_x[[k, 0]] >= floor;
    }
    let t0 = Instant::now();
    let pred = model.predict_needed(&graph, &eligible);
    stats.inference_seconds = t0.elapsed().as_secs_f64();

    // 3. trust, fallback, accumulation
    let (mut dev_sum, mut dev_n) = (0.0, 0u64);
    for (k, c) in contacts.iter().enumerate() {
        let (fnl, ftl) = pred[k].unwrap_or((f64::NAN, [f64::NAN; 3]));
        let learned = add3(&scale3(fnl, &c.g.nx), &ftl);
        let a = &c.analytic;
        let mut trusted = true;
        if !eligible[k] {
            stats.outside_envelope += 1;
            trusted = false;
        } else if !(fnl.is_finite() && learned.iter().all(|v| v.is_finite())) {
            stats.non_finite += 1;
            trusted = false;
        } else if friction && len3(&ftl) > (1.0 + trust.coulomb_tol) * c.mu * fnl.abs() + 1e-300 {
            stats.coulomb += 1;
            trusted = false;
        } else if len3(&learned) > trust.max_ratio * len3(&a.force).max(1e-300) {
            stats.too_large += 1;
            trusted = false;
        }
        let (force, ft) = if trusted { (learned, ftl) } else { (a.force, a.ft) };
        if !trusted {
            stats.fallback += 1;
        } else if trust.shadow {
            let d = len3(&sub3(&learned, &a.force)) / len3(&a.force).max(1e-300);
            dev_sum += d;
            dev_n += 1;
            stats.shadow_max = stats.shadow_max.max(d);
        }
        let t = scale3(-1.0, &cross3(&c.g.nx, &ft));
        let half_delta = 0.5 * c.g.delta;
        let (ti, tj) = (scale3(c.g.radi - half_delta, &t), scale3(c.g.radj - half_delta, &t));
        let f = scale3(c.factor_lj, &force);
        for d in 0..3 {
            out.f[c.i][d] += f[d];
            out.torque[c.i][d] += c.factor_lj * ti[d];
        }
        if step.newton_pair || c.j < atoms.nlocal {
            for d in 0..3 {
                out.f[c.j][d] -= f[d];
                out.torque[c.j][d] += c.factor_lj * tj[d];
            }
        }
        if step.vflag_global || step.vflag_atom {
            tally_virial(c.i, c.j, atoms.nlocal, step, f, &c.g.dx, out);
        }
    }
    if dev_n > 0 {
        stats.shadow_mean = dev_sum / dev_n as f64;
    }
    stats
}
