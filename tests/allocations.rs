//! Allocations of pair gnn none's force call in the steady state, counted by a global
//! allocator: after the first call on a neighbour list (which lays out the contact history),
//! a force call allocates nothing.

use lammps_gnn::contact::vec3::Vec3;
use lammps_gnn::pair::style::PairStyle;
use lammps_gnn::pair::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded to the system allocator; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

#[test]
fn a_steady_force_call_of_pair_gnn_none_allocates_nothing() {
    // a 4 x 4 x 4 lattice of spheres of radius 0.5 mm at spacing 0.99 mm: every neighbour pair
    // overlaps; a half list by brute force
    let n = 4;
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
    let (radius, rmass) = (vec![0.5e-3; na], vec![1.3e-6; na]);
    let (type_, tag, mask) = (vec![1; na], (1..=na as i32).collect::<Vec<_>>(), vec![0; na]);
    let neigh: Vec<Vec<i32>> = (0..na).map(|a| ((a + 1)..na).filter(|&b| (0..3).map(|d| (x[a][d] - x[b][d]).powi(2)).sum::<f64>() < 1.1e-6).map(|b| b as i32).collect()).collect();
    let ilist: Vec<i32> = (0..na as i32).collect();
    let numneigh: Vec<i32> = neigh.iter().map(|l| l.len() as i32).collect();
    let firstneigh: Vec<*const i32> = neigh.iter().map(|l| l.as_ptr()).collect();
    assert!(numneigh.iter().sum::<i32>() > 100, "a packed lattice");

    let mut style = PairStyle::default();
    style.set_ntypes(1).unwrap();
    let words: Vec<&str> = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5".split(' ').collect();
    style.pair_coeff(1, 1, 1, 1, &words).unwrap();
    style.init().unwrap();
    let (mut f, mut torque, mut virial) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6]);
    let mut counts = vec![];
    for call in 0..5 {
        let atoms = AtomArrays { nlocal: na, x: &x, v: &v, omega: &omega, radius: &radius, rmass: &rmass, type_: &type_, tag: &tag, mask: &mask, freeze_groupbit: 0, mass_rigid: None };
        let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
        let step = StepSettings { dt: 1e-7, history_update: call > 0, newton_pair: true, special_lj: [1.0; 4], vflag_global: true, vflag_atom: false };
        let fc = ForceCall { atoms, list, step };
        let mut out = StepOutputs { f: &mut f, torque: &mut torque, virial: &mut virial, vatom: None };
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        // SAFETY: firstneigh points to numneigh valid indices below na for every atom.
        let r = unsafe { style.compute(&fc, 1, &mut out) }.unwrap();
        counts.push(ALLOCATIONS.load(Ordering::Relaxed) - before);
        assert_eq!(r.stats.walk.contacts, numneigh.iter().sum::<i32>() as u64, "every listed pair touches");
    }
    assert!(counts[0] > 0, "the first call lays out the history: {counts:?}");
    assert_eq!(&counts[1..], &[0, 0, 0, 0], "allocations per force call after the first: {counts:?}");
}
