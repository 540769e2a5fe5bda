//! The pair style as one Rust value: the type-pair table, the contact history, the learned model
//! with its trust settings and thread pool, and the rules that pair gnn applies to a deck (the
//! run check, the fallback-mismatch warning, the keywords, the descriptions). The C ABI
//! (`crate::ffi`) only turns C pointers into slices and calls these methods.

use super::atoms::{first_non_finite, AtomArrays, ForceCall, NeighborList, StepOutputs};
use super::implicit::{self, ImplicitScratch, ImplicitStats};
use super::learned::{compute_learned, LearnedScratch, LearnedSetup, LearnedStats, TrustSettings};
use super::options::{self, OptionKind, StyleSettings, Threads};
use super::ranges;
use super::single::single_applied;
use super::{compute_analytic, single_pair, stable_timestep, SinglePair, StableTimestep, TypePairTable};
use crate::contact::parse::parse_pair_coeff;
use crate::contact::registry;
use crate::contact::spec::ContactSpec;
use crate::error::{GnnError, Result};
use crate::history::ContactHistory;
use crate::model::network::NodeExchange;
use crate::model::Model;
use std::path::Path;

/// A loaded model with what pair gnn derives from it once, at load.
struct Learned {
    model: Model,
    /// The analytic model its training data came from (`meta.analytic`, parsed).
    training: ContactSpec,
    /// Threads the network runs on: OMP_NUM_THREADS at load, then the `threads` keyword.
    threads: Threads,
    /// The pool built for `threads` at init, and the request it was built for (built there, not
    /// at each keyword, so that no replaced pool's threads are still ending during a run).
    pool: Option<(Threads, Option<rayon::ThreadPool>)>,
    scratch: LearnedScratch,
    /// The warning of the type pairs outside the trained ranges, made at init.
    outside_ranges: Option<String>,
}

/// Counts of one force call (what `compute pair gnn` shows).
#[derive(Clone, Copy, Debug, Default)]
pub struct ComputeReport {
    /// The walk's counts and, with a learned model, its fallback and timing.
    pub stats: LearnedStats,
    /// Bytes the contact history holds.
    pub history_bytes: u64,
    /// The implicit step's solve (`implicit yes`), else zeros.
    pub implicit: ImplicitStats,
}

/// One `pair_style gnn` instance.
#[derive(Default)]
pub struct PairStyle {
    table: Option<TypePairTable>,
    history: ContactHistory,
    initialized: bool,
    /// List entry of the last [`PairStyle::single`] call.
    single_hint: usize,
    learned: Option<Learned>,
    trust: TrustSettings,
    settings: StyleSettings,
    /// MPI ranks on this node (1 until the plugin says), which share its cores.
    node_ranks: usize,
    implicit: ImplicitScratch,
}

fn abi<T>(msg: impl Into<String>) -> Result<T> {
    Err(GnnError::Abi(msg.into()))
}

/// The table once [`PairStyle::init`] has succeeded, else the refusal of `call` (a function of
/// the two fields, so that callers can borrow the history mutably beside it).
fn initialized_table<'t>(table: &'t Option<TypePairTable>, initialized: bool, call: &str) -> Result<&'t TypePairTable> {
    match (table, initialized) {
        (Some(t), true) => Ok(t),
        _ => abi(format!("gnn_init must succeed before {call}")),
    }
}

/// Refuses `classic/hertz/history` in the unit styles where LAMMPS's gran/hertz/history
/// converts kn and kt from pressure units (`force->nktv2p` != 1: real, metal, electron); the
/// others (lj, si, cgs, micro, nano) need no conversion.
fn classic_units(table: &TypePairTable, units: &str) -> Result<()> {
    use crate::contact::classic::ClassicKind;
    if matches!(units, "lj" | "si" | "cgs" | "micro" | "nano") {
        return Ok(());
    }
    for i in 1..=table.ntypes() {
        for j in i..=table.ntypes() {
            if table.model(i, j).and_then(|m| m.classic).is_some_and(|c| c.kind == ClassicKind::HertzHistory) {
                return Err(GnnError::Coeff(format!(
                    "types {i} {j}: classic/hertz/history in units {units} is not supported (gran/hertz/history converts kn and kt \
                     by nktv2p there); use units lj, si, cgs, micro or nano"
                )));
            }
        }
    }
    Ok(())
}

/// A pool of `threads` threads (None: rayon's global pool), returned once every thread runs: a
/// worker lays out its task queue when it starts, which would otherwise fall into some later
/// force call.
fn pool(threads: Threads) -> Result<Option<rayon::ThreadPool>> {
    let Some(n) = threads else { return Ok(None) };
    let p = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| GnnError::Internal(e.to_string()))?;
    p.broadcast(|_| ());
    Ok(Some(p))
}

/// The threads of the network's pool: the `threads` keyword or OMP_NUM_THREADS if given, else
/// (None: rayon's pool of one thread per core) on one rank per node; with several ranks on a
/// node, its cores shared among them (at least 1 each), so that ranks times threads do not
/// oversubscribe the cores by default.
pub fn default_threads(asked: Threads, node_ranks: usize) -> Threads {
    match asked {
        Some(n) => Some(n),
        None if node_ranks > 1 => Some((options::cores() / node_ranks).max(1)),
        None => None,
    }
}

/// A closure run on a rayon pool while its caller blocks in `install` (it borrows LAMMPS's
/// arrays through raw pointers, which are not `Send`).
pub(crate) struct OnCallerBehalf<F>(pub(crate) F);
unsafe impl<F> Send for OnCallerBehalf<F> {}
impl<R, F: FnOnce() -> R> OnCallerBehalf<F> {
    pub(crate) fn call(self) -> R {
        (self.0)()
    }
}

impl PairStyle {
    /// Whether the run reads the work sums of `compute pair gnn` (see
    /// [`TrustSettings::work_stats`]); without a reader they are not computed.
    pub fn set_work_stats(&mut self, on: bool) {
        self.trust.work_stats = on;
    }

    /// Declares how many MPI ranks share this node's cores (for the default thread count).
    pub fn set_node_ranks(&mut self, n: usize) {
        self.node_ranks = n.max(1);
        self.initialized = false;
    }

    /// The threads the network runs on after [`PairStyle::init`] (None: one per core).
    pub fn network_threads(&self) -> Option<Threads> {
        self.learned.as_ref().and_then(|l| l.pool.as_ref().map(|(t, _)| *t))
    }

    /// Declares the number of atom types (resets all coefficients and the history).
    pub fn set_ntypes(&mut self, ntypes: i64) -> Result<()> {
        if ntypes < 1 {
            return abi(format!("number of atom types {ntypes} must be >= 1"));
        }
        self.table = Some(TypePairTable::new(ntypes as usize));
        self.initialized = false;
        self.history.clear();
        Ok(())
    }

    /// Sets the analytic model of type pairs ilo..ihi x jlo..jhi from the arguments of a
    /// `pair granular` pair_coeff line after the two type ranges.
    pub fn pair_coeff(&mut self, ilo: usize, ihi: usize, jlo: usize, jhi: usize, args: &[&str]) -> Result<()> {
        let Some(table) = self.table.as_mut() else { return abi("gnn_set_ntypes must be called before gnn_pair_coeff") };
        let spec = parse_pair_coeff(args)?;
        table.set(ilo, ihi, jlo, jhi, &spec)?;
        self.initialized = false;
        Ok(())
    }

    /// Forgets the analytic model given to type pair (i, j), which `init` then mixes again.
    pub fn pair_unset(&mut self, i: usize, j: usize) -> Result<()> {
        let Some(table) = self.table.as_mut() else { return abi("gnn_set_ntypes must be called before gnn_pair_unset") };
        table.unset(i, j)?;
        self.initialized = false;
        Ok(())
    }

    /// Resolves all type pairs (mixing the unset ones) and sets up the history storage. As a
    /// sub-style of `pair_style hybrid`, pairs without pair_coeff that cannot be mixed are
    /// another sub-style's (see [`TypePairTable::init`]).
    pub fn init(&mut self, sub_style: bool) -> Result<()> {
        let Some(table) = self.table.as_mut() else { return abi("gnn_set_ntypes must be called before gnn_init") };
        table.init(sub_style)?;
        if self.settings.implicit {
            implicit::check_table(table)?;
        }
        if let Some(l) = self.learned.as_mut() {
            // type pairs whose material lies outside the model's trained ranges never take a
            // learned force (`super::ranges`)
            let mut outside = ranges::outside_trained_ranges(table, &l.model.meta.trained_ranges);
            // a cohesive pair under a model trained without cohesion: likewise (and one pair's
            // reasons together)
            ranges::add_reasons(&mut outside, ranges::cohesive_outside_training(table, registry::cohesive_normal(&l.training)));
            // a pair whose law lacks one of the model's material inputs: likewise
            let (inputs, without) = ranges::TypePairInputs::new(table, &l.model.meta.material_inputs);
            ranges::add_reasons(&mut outside, without);
            l.scratch.material_inputs = inputs;
            l.scratch.untrusted_types = ranges::TypePairMask::new(table.ntypes(), &outside);
            l.outside_ranges = ranges::describe(&outside, l.model.meta.is_coarse());
            let threads = default_threads(l.threads, self.node_ranks);
            if l.pool.as_ref().is_none_or(|(built_for, _)| *built_for != threads) {
                l.pool = Some((threads, pool(threads)?));
            }
        }
        let (len, kept) = (table.history_len(), table.history_kept_signs());
        let kept_now = if kept.iter().any(|&k| k) { &kept[..] } else { &[] };
        if len != self.history.len_per_contact() || kept_now != self.history.kept_signs() {
            self.history = ContactHistory::with_kept_signs(len, kept);
        }
        self.initialized = true;
        Ok(())
    }

    /// Refuses a call that needs [`PairStyle::init`] to have succeeded.
    pub fn check_initialized(&self, call: &str) -> Result<()> {
        initialized_table(&self.table, self.initialized, call).map(|_| ())
    }

    /// Whether LAMMPS should compute the global virial as the sum of F . r (`virial_fdotr_compute`)
    /// instead of the tally pair by pair: when every type pair's model is `classic/hooke` and no
    /// learned model is loaded, as LAMMPS's gran/hooke does (with newton on), so that the virial
    /// agrees bit for bit. False before [`PairStyle::init`].
    pub fn virial_fdotr(&self) -> bool {
        use crate::contact::classic::ClassicKind;
        let Ok(table) = initialized_table(&self.table, self.initialized, "virial_fdotr") else { return false };
        self.learned.is_none()
            && table.dense().iter().flatten().next().is_some()
            && table.dense().iter().flatten().all(|m| m.classic.is_some_and(|c| c.kind == ClassicKind::Hooke))
    }

    /// Whether some type pair's model conducts heat (needs the per-atom temperature and
    /// heatflow). False before [`PairStyle::init`].
    pub fn conducts_heat(&self) -> bool {
        initialized_table(&self.table, self.initialized, "conducts_heat").is_ok_and(|t| t.conducts_heat())
    }

    /// Contacts that hold non-zero history (a scan of the storage: on request, not per step).
    pub fn history_contacts(&self) -> usize {
        self.history.active_contacts()
    }

    /// History values per contact (0: the models keep no history).
    pub fn history_len(&self) -> usize {
        self.history.len_per_contact()
    }

    /// The contacts that hold history, for per-atom storage before atoms migrate or a run ends
    /// (the plugin's `fix gnn/history`): calls `f(i, j, values_ij, values_ji)` with the list
    /// entry's atom indices, the history relative to i, and the same history passed to (j, i)
    /// (see [`ContactHistory::transferred`]). Returns the number of contacts. Refused when the
    /// slots hold history of another list than this one, which would attach it to the wrong
    /// pairs.
    ///
    /// # Safety
    /// The list's pointers must be valid as in a force call.
    pub unsafe fn history_export(&self, list: &NeighborList, mut f: impl FnMut(usize, usize, &[f64], &[f64])) -> Result<usize> {
        let h = &self.history;
        if h.len_per_contact() == 0 || h.synced_build().is_none() {
            return Ok(0);
        }
        let shape = list.shape();
        if !h.matches(list.build, &shape) {
            return abi(format!(
                "the contact history is aligned with neighbour list build {:?}, not with build {} it was asked for",
                h.synced_build(),
                list.build
            ));
        }
        let mut back = vec![0.0; h.len_per_contact()];
        Ok(h.for_each_stored(&shape, |i, j, v| {
            h.transferred(v, &mut back);
            f(i, j, v, &back);
        }))
    }

    /// Fills the history of a freshly built list from per-atom records (the plugin's `fix
    /// gnn/history` after a list build): see [`ContactHistory::import`]. `key` (one per atom,
    /// owned and ghost) is the ID each atom had when the records were written. As LAMMPS's fix
    /// neigh/history, a pair keeps its record only if it touches at the build (r^2 < (R_i +
    /// R_j)^2 with the positions and radii of the build, in the neighbour builder's arithmetic),
    /// unless a type pair's model is in contact beyond touching (JKR), which keeps all: so that a
    /// radius grown since the last step (fix adapt) starts a reopened contact afresh, as there.
    ///
    /// # Safety
    /// As [`PairStyle::history_export`]; `records(i)` must be valid for every owned atom of the
    /// list.
    pub unsafe fn history_import<'r>(&mut self, atoms: &AtomArrays, list: &NeighborList, key: &[i32], records: impl Fn(usize) -> &'r [f64]) -> Result<()> {
        if key.len() < atoms.x.len() {
            return abi(format!("{} atom keys for {} atoms", key.len(), atoms.x.len()));
        }
        let beyond = self.table.as_ref().is_some_and(|t| t.dense().iter().flatten().any(|m| m.normal.beyond_contact()));
        let (x, radius) = (atoms.x, atoms.radius);
        let touching = |i: usize, j: usize| {
            let (xi, xj) = (x[i], x[j]);
            let (dx, dy, dz) = (xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]);
            let rsq = dx * dx + dy * dy + dz * dz;
            let radsum = radius[i] + radius[j];
            rsq < radsum * radsum
        };
        self.history.import(list.build, &list.shape(), atoms.tag, key, records, |i, j| beyond || touching(i, j));
        Ok(())
    }

    fn resolved_spec(&self, i: usize, j: usize) -> Result<&ContactSpec> {
        match self.table.as_ref().and_then(|t| t.spec(i, j)) {
            Some(s) => Ok(s),
            None => abi(format!("type pair {i} {j} is not initialised")),
        }
    }

    /// The per-pair `cutoff` keyword of types (i, j), if one was given.
    pub fn pair_cutoff(&self, i: usize, j: usize) -> Result<Option<f64>> {
        Ok(self.resolved_spec(i, j)?.cutoff)
    }

    /// How far beyond touching [length] a contact of types (i, j) between particles of radii
    /// `radi` and `radj` stays in contact: JKR's pull-off distance; None for a model without
    /// contact beyond touching (all others; and a pair without a model: another sub-style's).
    pub fn pulloff_distance(&self, i: usize, j: usize, radi: f64, radj: f64) -> Result<Option<f64>> {
        self.resolved_spec(i, j)?;
        let model = self.table.as_ref().and_then(|t| t.model(i, j)).filter(|m| m.normal.beyond_contact());
        Ok(model.map(|m| m.normal.pulloff_distance(radi, radj)))
    }

    /// The model of types (i, j) in pair_coeff syntax, "(mixed)" for a mixed pair.
    pub fn describe_pair(&self, i: usize, j: usize) -> Result<String> {
        let spec = self.resolved_spec(i, j)?;
        Ok(format!("{}{}", spec.to_args(), if spec.mixed { " (mixed)" } else { "" }))
    }

    /// Starts a `pair_style gnn` command: no model, default keywords (the coefficients stay).
    pub fn begin_settings(&mut self) {
        self.learned = None;
        self.trust = TrustSettings::default();
        self.settings = StyleSettings::default();
    }

    /// Loads a learned model file (replacing any loaded one); its thread pool follows
    /// OMP_NUM_THREADS until the `threads` keyword says otherwise.
    pub fn load_model(&mut self, path: &Path) -> Result<()> {
        let model = Model::load(path)?;
        if model.meta.kinematic.is_some() {
            return Err(GnnError::File {
                path: path.display().to_string(),
                msg: "is a kinematic model (contact forces estimated from snapshots, for gnn-train predict), not a contact law: pair gnn needs a model trained on contact features".into(),
            });
        }
        let words: Vec<&str> = model.meta.analytic.split_whitespace().collect();
        let training = parse_pair_coeff(&words).map_err(|e| GnnError::File {
            path: path.display().to_string(),
            msg: format!("the model's analytic model '{}' is not valid: {e}", model.meta.analytic),
        })?;
        let bands = model.meta.blend.unwrap_or_default();
        self.trust.blend = bands.envelope;
        self.trust.blend_floor = bands.floor;
        let threads = std::env::var("OMP_NUM_THREADS").ok().and_then(|v| v.trim().parse::<usize>().ok()).filter(|&n| n >= 1);
        self.learned = Some(Learned { model, training, threads, pool: None, scratch: LearnedScratch::default(), outside_ranges: None });
        Ok(())
    }

    fn learned(&self) -> Result<&Learned> {
        self.learned.as_ref().map_or_else(|| abi("no model loaded"), Ok)
    }

    /// The loaded model's analytic pair_coeff arguments (the default fallback).
    pub fn model_analytic(&self) -> Result<&str> {
        Ok(&self.learned()?.model.meta.analytic)
    }

    /// Why the fallback's sub-models are not those the loaded model was trained on (the type
    /// pairs and slots that differ), or None when they are the same or no model is loaded.
    /// With the type pairs whose coefficients lie outside the model's trained ranges (after
    /// init), which never take learned forces.
    pub fn fallback_mismatch(&self) -> Option<String> {
        let (l, table) = (self.learned.as_ref()?, self.table.as_ref()?);
        let diff = table.sub_models_differing_from(&l.training);
        let slots = (!diff.is_empty()).then(|| {
            format!(
                "the fallback differs from the model the learned forces were trained on ({}): {}; \
                 contacts that take learned forces follow the training model",
                l.model.meta.analytic,
                diff.join("; ")
            )
        });
        match (slots, l.outside_ranges.clone()) {
            (Some(a), Some(b)) => Some(format!("{a}. {b}")),
            (a, b) => a.or(b),
        }
    }

    /// The widest per-atom exchange a message-passing model's pass (latent width + 1: a node's
    /// message sum and its count) or the implicit step (6) needs on several ranks, 0 otherwise.
    pub fn comm_width(&self) -> usize {
        let network = self.learned.as_ref().map_or(0, |l| if l.model.meta.arch.message_passing > 0 { l.model.meta.arch.latent + 1 } else { 0 });
        // the implicit step's rows: velocity and angular velocity changes
        if self.settings.implicit { network.max(6) } else { network }
    }

    /// Message-passing steps M of the loaded model (None without a model).
    pub fn model_message_passing(&self) -> Option<usize> {
        self.learned.as_ref().map(|l| l.model.meta.arch.message_passing)
    }

    /// A one-line description of the loaded model.
    pub fn describe_model(&self) -> Result<String> {
        let m = &self.learned()?.model;
        let a = &m.meta.arch;
        Ok(format!(
            "{}D {} model, M = {} message-passing steps, latent {} x {} layers, {}, units {}, trained on {} (data manifest {}), test normal-force relative RMSE {}",
            m.meta.dim,
            if m.meta.friction { "frictional" } else { "frictionless" },
            a.message_passing,
            a.latent,
            a.depth,
            m.meta.dtype,
            m.meta.units,
            m.meta.analytic,
            &m.meta.dataset_manifest_sha256[..m.meta.dataset_manifest_sha256.len().min(12)],
            m.meta.metrics.get("test_normal_rel_rmse").map_or("n/a".to_string(), |v| format!("{v:.4}")),
        ))
    }

    /// How the value of keyword `name` is parsed; an unknown keyword (or one that needs a model,
    /// for `pair_style gnn none`) is refused with the valid ones.
    pub fn option_kind(&self, name: &str) -> Result<OptionKind> {
        Ok(options::lookup(name, self.learned.is_some())?.kind)
    }

    /// Sets keyword `name` (see `options.rs` for the keywords and their ranges).
    pub fn set_option(&mut self, name: &str, value: f64) -> Result<()> {
        let o = options::lookup(name, self.learned.is_some())?;
        let mut threads = None;
        options::apply(o, value, &mut self.trust, &mut self.settings, &mut threads)?;
        if o.name == "implicit" {
            // init checks the models the implicit step supports
            self.initialized = false;
        }
        if o.name == "threads" {
            self.learned.as_mut().expect("threads needs a model (options::lookup)").threads = threads;
            // the pool is built for the new count at the next init
            self.initialized = false;
        }
        Ok(())
    }

    /// The keywords' values that the plugin needs (cutoff, warn_fraction).
    pub fn settings(&self) -> StyleSettings {
        self.settings
    }

    /// Checks the loaded model against the run: dimension, units, and the timestep of a model
    /// trained with a rollout loss. Succeeds without a model.
    pub fn check_run(&self, dimension: usize, units: &str, dt: f64) -> Result<()> {
        if let Some(t) = &self.table {
            classic_units(t, units)?;
        }
        let Some(l) = &self.learned else { return Ok(()) };
        let meta = &l.model.meta;
        if dimension != meta.dim {
            return Err(GnnError::Coeff(format!("the model was trained in {}D; this run has dimension {dimension}", meta.dim)));
        }
        if units != meta.units {
            return Err(GnnError::Coeff(format!("the model was trained in units {}; this run uses units {units} (no conversion is applied)", meta.units)));
        }
        if let Some(r) = &meta.rollout {
            let (lo, hi) = (r.dt_min, r.dt_max);
            if dt < lo * (1.0 - 1e-6) || dt > hi * (1.0 + 1e-6) {
                let range = if lo == hi { format!("timestep {lo}") } else { format!("timesteps {lo} to {hi}") };
                if r.stride > 1 {
                    return Err(GnnError::Coeff(format!(
                        "the model is a coarse-step model of stride {} (one step spans {} timesteps of its training runs): it runs at {range}; this run uses {dt}",
                        r.stride, r.stride
                    )));
                }
                return Err(GnnError::Coeff(format!("the model was trained with rollouts at {range}; this run uses {dt}")));
            }
        }
        Ok(())
    }

    /// The largest stable timestep of these particles with their contact models (None: no
    /// particle's model has a limit).
    pub fn stable_timestep(&self, radius: &[f64], rmass: &[f64], type_: &[i32]) -> Result<Option<StableTimestep>> {
        let table = initialized_table(&self.table, self.initialized, "gnn_stable_timestep")?;
        if self.settings.implicit {
            // the implicit step has no explicit limit
            return Ok(None);
        }
        Ok(stable_timestep(table.dense(), table.ntypes(), radius, rmass, type_))
    }

    /// Refuses atom types outside the table (checked before any kernel indexes with them).
    pub fn check_types(&self, type_: &[i32]) -> Result<()> {
        let n = self.table.as_ref().map_or(0, |t| t.ntypes());
        // a branch-free pass (it vectorises) over every atom of every call; the search for the
        // message only when it fails. t - 1 as u32 wraps for t < 1.
        let bound = n.min(u32::MAX as usize) as u32;
        if !type_.iter().fold(false, |bad, &t| bad | ((t as u32).wrapping_sub(1) >= bound)) {
            return Ok(());
        }
        match type_.iter().find(|&&t| t < 1 || t as usize > n) {
            Some(bad) => abi(format!("atom type {bad} outside 1..{n}")),
            None => Ok(()),
        }
    }

    /// One pair (i, j) for LAMMPS `Pair::single()` (see `single.rs`): with a learned model, as
    /// the last force call applied it.
    ///
    /// # Safety
    /// As [`super::compute_analytic`]; `i` and `j` below the length of the atom arrays.
    pub unsafe fn single(&mut self, atoms: &AtomArrays, list: &NeighborList, i: usize, j: usize, factor_lj: f64, dt: f64) -> Result<SinglePair> {
        let table = initialized_table(&self.table, self.initialized, "gnn_single")?;
        match &self.learned {
            Some(l) => single_applied(table, &self.history, &l.scratch, atoms, list, i, j, factor_lj, &mut self.single_hint),
            None => Ok(single_pair(table, &mut self.history, atoms, list, i, j, factor_lj, dt, &mut self.single_hint)),
        }
    }

    /// Every contact of the list, with the learned model if one is loaded (on `nprocs` MPI
    /// ranks), else with the analytic models; accumulated into `out`.
    ///
    /// # Safety
    /// As [`super::compute_analytic`].
    pub unsafe fn compute(&mut self, call: &ForceCall, nprocs: i32, out: &mut StepOutputs, exchange: Option<&(dyn NodeExchange + Sync)>) -> Result<ComputeReport> {
        let table = initialized_table(&self.table, self.initialized, "gnn_compute")?;
        if let Some((id, what, v)) = first_non_finite(&call.atoms) {
            return Err(GnnError::State(format!(
                "atom ID {id} has a non-finite {what} ({}, {}, {}): the run has become unstable (a time step too large for the stiffness?) or the input holds NaN",
                v[0], v[1], v[2]
            )));
        }
        if table.conducts_heat() && (call.atoms.temperature.is_none() || out.heatflow.is_none()) {
            let (i, j) = table.first_conducting_pair().unwrap_or((0, 0));
            return Err(GnnError::State(format!(
                "the heat model of types {i} {j} needs the per-atom {} (fix property/atom temperature heatflow, with fix heat/flow)",
                if call.atoms.temperature.is_none() { "temperature" } else { "heatflow" }
            )));
        }
        let history = &mut self.history;
        let stats = match &mut self.learned {
            Some(l) => {
                let trust = self.trust;
                let (model, scratch) = (&l.model, &mut l.scratch);
                // on one thread the model runs on the calling thread: the same work without
                // handing it to the pool's thread and back every step
                let pool = l.pool.as_ref().and_then(|(_, p)| p.as_ref());
                scratch.serial = pool.is_some_and(|p| p.current_num_threads() == 1);
                let serial = scratch.serial;
                let exchange = exchange.map(|x| x as &dyn NodeExchange);
                let mut run = || compute_learned(LearnedSetup { table, model, trust: &trust, single_rank: nprocs <= 1 }, history, scratch, call, out, exchange);
                match pool {
                    Some(_) if serial => run(),
                    // the calling thread waits inside install, so LAMMPS's arrays stay valid
                    Some(p) => {
                        let job = OnCallerBehalf(run);
                        p.install(move || job.call())
                    }
                    None => run(),
                }
            }
            None => LearnedStats { walk: compute_analytic(table, history, call, out), ..Default::default() },
        };
        let implicit = if self.settings.implicit {
            let exchange = exchange.map(|x| x as &dyn NodeExchange);
            if nprocs > 1 && exchange.is_none() {
                return abi(format!("implicit yes on {nprocs} MPI ranks needs the plugin's communication, which this call did not provide"));
            }
            implicit::apply(table, &self.history, call, out, &mut self.implicit, &self.settings.implicit_solve, if nprocs > 1 { exchange } else { None })?
        } else {
            ImplicitStats::default()
        };
        Ok(ComputeReport { stats, history_bytes: self.history.memory_bytes() as u64, implicit })
    }
}
