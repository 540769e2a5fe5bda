//! Allocations of a force call in the steady state, counted by a global allocator: after the
//! first call on a neighbour list (which lays out the contact history and sizes the learned
//! model's buffers), a force call of pair gnn none, of a per-contact learned model and of a
//! message-passing one (M = 1, 2) allocates nothing.

mod common;

use lammps_gnn::contact::vec3::Vec3;
use lammps_gnn::model::envelope::Envelope;
use lammps_gnn::model::file::save_model;
use lammps_gnn::model::network::Architecture;
use ndarray::Array1;
use lammps_gnn::pair::style::PairStyle;
use lammps_gnn::pair::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations of this thread (const-initialised: reading it allocates nothing).
    static THREAD_ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count() {
    ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// Whose allocations a force call is charged with.
#[derive(Clone, Copy, PartialEq)]
enum Counted {
    /// The calling thread's only: the call runs there (pair gnn none, a per-contact model on
    /// one thread), and an idle worker of some pool or the test harness may allocate meanwhile.
    Caller,
    /// Every thread's: the call runs on a pool's threads.
    All,
}

// SAFETY: every call is forwarded to the system allocator; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;


const HERTZ: &str = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";

/// A per-contact model (M = 0, latent width `latent`) with deterministic pseudo-random weights, whose
/// envelope admits the separating contacts only (v_n >= 0), in `dtype` (an f64 model runs the
/// row-major kernels instead of the lane kernels).
fn per_contact_model(path: &std::path::Path, dtype: &str, latent: usize) {
    model_of(path, dtype, 0, latent);
}

/// As [`per_contact_model`], with `m` message-passing steps.
fn model_with_message_passing(path: &std::path::Path, dtype: &str, m: usize) {
    model_of(path, dtype, m, 16);
}

/// As [`model_with_message_passing`], with latent width `latent`.
fn model_of(path: &std::path::Path, dtype: &str, m: usize, latent: usize) {
    let arch = Architecture { latent, depth: 2, message_passing: m, edge_in: 6, node_in: 2, out: 3 };
    let mut parts = common::random_weight_parts(arch, dtype, HERTZ);
    parts.meta.dt = 1e-7;
    parts.envelope = Envelope { min: Array1::from_elem(6, -1e9), max: Array1::from_elem(6, 1e9) };
    parts.envelope.min[1] = 0.0;
    save_model(path, &parts).unwrap();
}

/// A cubic lattice of n^3 spheres of radius 0.5 mm at spacing 0.99 mm (every nearest-neighbour
/// pair overlaps) with varied velocities and spins, and its half list by brute force.
struct Lattice {
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    omega: Vec<Vec3>,
    radius: Vec<f64>,
    rmass: Vec<f64>,
    type_: Vec<i32>,
    tag: Vec<i32>,
    mask: Vec<i32>,
    neigh: Vec<Vec<i32>>,
}

impl Lattice {
    fn new(n: usize) -> Lattice {
        let mut x: Vec<Vec3> = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    x.push([i as f64 * 0.99e-3, j as f64 * 0.99e-3, k as f64 * 0.99e-3]);
                }
            }
        }
        let na = x.len();
        let v: Vec<Vec3> = (0..na).map(|a| [1e-3 * (a % 3) as f64, -1e-3 * (a % 5) as f64, 0.0]).collect();
        let omega: Vec<Vec3> = (0..na).map(|a| [0.0, 0.0, 10.0 * (a % 2) as f64]).collect();
        let neigh: Vec<Vec<i32>> = (0..na).map(|a| ((a + 1)..na).filter(|&b| (0..3).map(|d| (x[a][d] - x[b][d]).powi(2)).sum::<f64>() < 1.1e-6).map(|b| b as i32).collect()).collect();
        Lattice { x, v, omega, radius: vec![0.5e-3; na], rmass: vec![1.3e-6; na], type_: vec![1; na], tag: (1..=na as i32).collect(), mask: vec![0; na], neigh }
    }

    /// Allocations of each of `calls` force calls of `style` on the lattice (one list build),
    /// counted as `counted` says, and the counts of the last call (pairs in contact, fallbacks).
    fn allocations_per_call(&self, style: &mut PairStyle, calls: usize, counted: Counted) -> (Vec<usize>, u64, u64) {
        let na = self.x.len();
        let ilist: Vec<i32> = (0..na as i32).collect();
        let numneigh: Vec<i32> = self.neigh.iter().map(|l| l.len() as i32).collect();
        let firstneigh: Vec<*const i32> = self.neigh.iter().map(|l| l.as_ptr()).collect();
        let (mut f, mut torque, mut virial) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6]);
        let (mut counts, mut contacts, mut fallback) = (vec![], 0, 0);
        for call in 0..calls {
            let atoms = AtomArrays { nlocal: na, x: &self.x, v: &self.v, omega: &self.omega, radius: &self.radius, rmass: &self.rmass, type_: &self.type_, tag: &self.tag, mask: &self.mask, freeze_groupbit: 0, mass_rigid: None, temperature: None };
            let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
            let step = StepSettings { dt: 1e-7, history_update: call > 0, newton_pair: true, special_lj: [1.0; 4], vflag_global: true, vflag_atom: false };
            let fc = ForceCall { atoms, list, step };
            let mut out = StepOutputs { f: &mut f, torque: &mut torque, virial: &mut virial, vatom: None, heatflow: None };
            let read = || match counted {
                Counted::Caller => THREAD_ALLOCATIONS.with(|c| c.get()),
                Counted::All => ALLOCATIONS.load(Ordering::Relaxed),
            };
            let before = read();
            // SAFETY: firstneigh points to numneigh valid indices below na for every atom.
            let r = unsafe { style.compute(&fc, 1, &mut out, None) }.unwrap();
            counts.push(read() - before);
            assert_eq!(r.stats.walk.contacts, numneigh.iter().sum::<i32>() as u64, "every listed pair touches");
            (contacts, fallback) = (r.stats.walk.contacts, r.stats.fallback);
        }
        (counts, contacts, fallback)
    }
}

fn analytic_style() -> PairStyle {
    let mut style = PairStyle::default();
    style.set_ntypes(1).unwrap();
    let words: Vec<&str> = HERTZ.split(' ').collect();
    style.pair_coeff(1, 1, 1, 1, &words).unwrap();
    style
}

/// One test, so that no other test's threads (a pool's workers ending, say) allocate while a
/// call is counted; every pair style lives to the end.
/// The analytic style with the model at `path` on `threads` inference threads and envelope
/// margin 0 (so that the approaching contacts of the lattice fall back), initialised.
fn learned_style(path: &std::path::Path, threads: usize) -> PairStyle {
    let mut style = analytic_style();
    style.load_model(path).unwrap();
    style.set_option("threads", threads as f64).unwrap();
    style.set_option("margin", 0.0).unwrap();
    style.init(false).unwrap();
    style
}

/// Whose allocations a call is charged with: on one thread the model runs on the calling
/// thread; on two, on the pool's threads too.
fn counted_for(threads: usize) -> Counted {
    if threads == 1 { Counted::Caller } else { Counted::All }
}

#[test]
fn steady_force_calls_allocate_nothing() {
    // a model's pool follows OMP_NUM_THREADS until the threads keyword says otherwise; a pool
    // replaced after load must not leave threads ending during the counted calls
    // SAFETY: set before this test's (the binary's only test) threads start.
    unsafe { std::env::set_var("OMP_NUM_THREADS", "3") };
    let mut styles = Vec::new();

    // pair gnn none
    let lattice = Lattice::new(4);
    let mut style = analytic_style();
    style.init(false).unwrap();
    let (counts, contacts, _) = lattice.allocations_per_call(&mut style, 5, Counted::Caller);
    assert!(contacts > 100, "a packed lattice");
    assert!(counts[0] > 0, "the first call lays out the history: {counts:?}");
    assert_eq!(&counts[1..], &[0, 0, 0, 0], "pair gnn none: allocations per force call after the first: {counts:?}");
    styles.push(style);

    // a per-contact model on 12^3 spheres: 4752 contacts, more than one block of the learned
    // loop (2048 contacts, each block more than one chunk of the network, 1024 rows), so that the
    // blocks and the parallel path run too; the envelope sends the approaching contacts to the
    // fallback
    let lattice = Lattice::new(12);
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/lammps-tests/allocations");
    std::fs::create_dir_all(&dir).unwrap();
    // (H 16: each lane block through the network at once; H 64: contact records, blocks of
    // 2048 contacts)
    // (f64: the row-major kernels, records)
    for (dtype, latent, threads) in [("f32", 16, 1), ("f32", 16, 2), ("f32", 64, 1), ("f32", 64, 2), ("f64", 16, 1), ("f64", 64, 2)] {
        let path = dir.join(format!("m0_h{latent}_{dtype}.gnn"));
        per_contact_model(&path, dtype, latent);
        let mut style = learned_style(&path, threads);
        let (counts, contacts, fallback) = lattice.allocations_per_call(&mut style, 10, counted_for(threads));
        assert!(contacts > 2 * 2048, "more contacts than two blocks: {contacts}");
        assert!(fallback > 0 && fallback < contacts, "some contacts fall back, not all: {fallback} of {contacts}");
        assert!(counts[0] > 0, "H {latent} {dtype}, {threads} threads: the first call sizes the buffers: {counts:?}");
        assert!(counts[1..].iter().all(|&c| c == 0), "per-contact model (H {latent}, {dtype}), {threads} threads: allocations per force call after the first: {counts:?}");
        styles.push(style);
    }

    // message-passing models (M = 1 and 2, f32; M = 1, f64): the graph, its receptive field
    // and the network's buffers are kept from call to call
    for (dtype, m) in [("f32", 1), ("f32", 2), ("f64", 1)] {
        for threads in [1, 2] {
            let path = dir.join(format!("m{m}_{dtype}.gnn"));
            model_with_message_passing(&path, dtype, m);
            let mut style = learned_style(&path, threads);
            let (counts, contacts, fallback) = lattice.allocations_per_call(&mut style, 10, counted_for(threads));
            assert!(fallback > 0 && fallback < contacts, "M = {m} {dtype}: some contacts fall back, not all: {fallback} of {contacts}");
            assert!(counts[0] > 0, "M = {m} {dtype}, {threads} threads: the first call sizes the buffers: {counts:?}");
            assert!(counts[1..].iter().all(|&c| c == 0), "M = {m} {dtype}, {threads} threads: allocations per force call after the first: {counts:?}");
            styles.push(style);
        }
    }
}
