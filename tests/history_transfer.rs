//! Contact history survives re-neighbouring (new local indices, swapped pair order) and is
//! dropped once a contact has opened; a history-free model stores nothing.

use lammps_gnn::history::{ContactHistory, ListShape};

/// A neighbour list given as (owner, [neighbours]) rows over local indices.
struct List {
    ilist: Vec<i32>,
    numneigh: Vec<i32>,
    rows: Vec<Vec<i32>>,
    first: Vec<*const i32>,
}

impl List {
    fn new(natoms: usize, rows: &[(i32, Vec<i32>)]) -> List {
        let mut numneigh = vec![0; natoms];
        let mut store = vec![Vec::new(); natoms];
        let mut ilist = Vec::new();
        for (i, js) in rows {
            ilist.push(*i);
            numneigh[*i as usize] = js.len() as i32;
            store[*i as usize] = js.clone();
        }
        let first = store.iter().map(|r| r.as_ptr()).collect();
        List { ilist, numneigh, rows: store, first }
    }
    fn shape(&self) -> ListShape<'_> {
        let _ = &self.rows;
        ListShape { ilist: &self.ilist, numneigh: &self.numneigh, firstneigh: &self.first }
    }
}

#[test]
fn history_follows_atom_ids_across_rebuilds() {
    let mut h = ContactHistory::new(3);
    // atoms with IDs 10, 20, 30 at local indices 0, 1, 2; pairs (10,20) and (10,30)
    let tags = [10, 20, 30];
    let l1 = List::new(3, &[(0, vec![1, 2]), (1, vec![]), (2, vec![])]);
    unsafe { h.sync(1, &l1.shape(), &tags) };
    h.row_mut(0)[..3].copy_from_slice(&[1.0, 2.0, 3.0]); // (10,20)
    h.row_mut(0)[3..6].copy_from_slice(&[0.0, 0.0, 0.0]); // (10,30): not in contact
    // same build: nothing moves
    unsafe { h.sync(1, &l1.shape(), &tags) };
    assert_eq!(&h.row_mut(0)[..3], &[1.0, 2.0, 3.0]);

    // rebuild: atoms re-sorted (ID 20 now local 0, ID 10 local 2) and the pair listed as (20,10)
    let tags2 = [20, 30, 10];
    let l2 = List::new(3, &[(0, vec![2]), (1, vec![2]), (2, vec![])]);
    unsafe { h.sync(2, &l2.shape(), &tags2) };
    assert_eq!(h.row_mut(0), &[-1.0, -2.0, -3.0], "(20,10) takes the negated history of (10,20)");
    assert_eq!(h.row_mut(1), &[0.0, 0.0, 0.0], "(30,10) never touched");
    assert_eq!(h.active_contacts(), 1);

    // the contact opens (the force loop zeroes it), then a rebuild drops it for good
    h.row_mut(0).fill(0.0);
    let l3 = List::new(3, &[(2, vec![0, 1]), (0, vec![]), (1, vec![])]);
    let tags3 = [20, 30, 10];
    unsafe { h.sync(3, &l3.shape(), &tags3) };
    assert_eq!(h.active_contacts(), 0);
}

#[test]
fn same_orientation_wins_over_reversed_pair() {
    // newton off across a periodic boundary: both (A,B') and (B,A') exist with their own history
    let mut h = ContactHistory::new(3);
    let tags = [1, 2, 2, 1]; // locals A=0, B=1; ghosts B'=2, A'=3
    let l = List::new(4, &[(0, vec![2]), (1, vec![3])]);
    unsafe { h.sync(1, &l.shape(), &tags) };
    h.row_mut(0).copy_from_slice(&[1.0, 0.0, 0.0]);
    h.row_mut(1).copy_from_slice(&[-1.1, 0.0, 0.0]);
    unsafe { h.sync(2, &l.shape(), &tags) };
    assert_eq!(h.row_mut(0), &[1.0, 0.0, 0.0]);
    assert_eq!(h.row_mut(1), &[-1.1, 0.0, 0.0]);
}

#[test]
fn history_free_models_store_nothing() {
    let mut h = ContactHistory::new(0);
    let tags = [1, 2];
    let l = List::new(2, &[(0, vec![1]), (1, vec![])]);
    unsafe { h.sync(1, &l.shape(), &tags) };
    assert!(h.row_mut(0).is_empty());
    assert_eq!(h.memory_bytes(), 0);
}
