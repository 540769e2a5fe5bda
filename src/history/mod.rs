//! Per-contact history (tangential spring displacement) owned by the library, kept only when a
//! sub-model needs it.
//!
//! Between re-neighbourings the history lives in slots aligned with the LAMMPS neighbour list
//! (one slot per (i, j) entry, in list order), so the force loop indexes it directly. When the
//! list is rebuilt, atoms have been re-sorted and ghosts re-created, so the old slots are matched
//! to the new list by the atom IDs of the pair: the same ordered pair (i, j) keeps its values,
//! a pair that now appears as (j, i) takes them negated (the history of j relative to i), as
//! LAMMPS `fix neigh/history` transfers it. Contacts that opened have zero history and are
//! dropped at the rebuild, so storage follows the contacts.

mod store;

pub use store::{ContactHistory, ListShape};
