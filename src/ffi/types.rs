//! `#[repr(C)]` structs of the C ABI. Arrays are LAMMPS's own (contiguous `double **` storage
//! passed as its first row), so nothing is copied.

use std::ffi::{c_int, c_void};

/// Per-atom arrays for one force call; `nall` = owned + ghost atoms. Vectors are `nall` rows of 3.
#[repr(C)]
pub struct GnnAtoms {
    pub nlocal: c_int,
    pub nall: c_int,
    pub x: *const f64,
    pub v: *const f64,
    pub omega: *const f64,
    pub radius: *const f64,
    pub rmass: *const f64,
    /// Atom types, 1-based.
    pub type_: *const c_int,
    /// Atom IDs (LAMMPS `tagint`, 32-bit with -DLAMMPS_SMALLBIG).
    pub tag: *const c_int,
    pub mask: *const c_int,
    /// Group bit of `fix freeze`, 0 if none.
    pub freeze_groupbit: c_int,
    /// Rigid-body mass per atom (0 if not in a body), or null without a rigid fix.
    pub mass_rigid: *const f64,
    /// Temperature per atom [temperature] (LAMMPS's `atom->temperature`, of `fix property/atom
    /// temperature`), required when [`gnn_conducts_heat`](crate::ffi::gnn_conducts_heat) is 1;
    /// may be null otherwise (it is then not read).
    pub temperature: *const f64,
}

/// A half neighbour list (LAMMPS `NeighList`).
#[repr(C)]
pub struct GnnNeighList {
    pub inum: c_int,
    pub ilist: *const c_int,
    /// Indexed by atom index.
    pub numneigh: *const c_int,
    /// Indexed by atom index; entries carry the special-bond bits above bit 29.
    pub firstneigh: *const *const c_int,
    /// Changes whenever the list may have been rebuilt (equal values: same list, same order).
    pub build: i64,
}

/// Settings of one force call.
#[repr(C)]
pub struct GnnStep {
    pub dt: f64,
    /// 0 during the setup force call of a run (`update->setupflag`).
    pub history_update: c_int,
    pub newton_pair: c_int,
    pub special_lj: [f64; 4],
    pub vflag_global: c_int,
    pub vflag_atom: c_int,
    /// MPI ranks of the run (1: ghost atoms are mapped to their owned atoms in the graph).
    pub nprocs: c_int,
    /// On several ranks, the plugin's communication of per-atom values for a message-passing
    /// model or the implicit step (see [`GnnCommFn`]); null on one rank or when neither needs it.
    pub comm_ctx: *mut c_void,
    pub comm_forward: GnnCommFn,
    pub comm_reverse: GnnCommFn,
    /// On several ranks with `implicit yes`: sums `width` values of `data` over the ranks, in
    /// place (MPI_Allreduce); null otherwise.
    pub comm_sum: GnnCommFn,
}

/// Communicates `width` values per atom of `data` [nall * width] through LAMMPS: forward copies
/// each owned atom's values to its ghosts (`comm->forward_comm`), reverse adds each ghost's values
/// into its owner's (`comm->reverse_comm`). `ctx` is the step's `comm_ctx`. Called by the library
/// during a message-passing model's pass on several ranks, on the thread that runs the network
/// while the plugin's compute waits.
pub type GnnCommFn = Option<unsafe extern "C" fn(ctx: *mut c_void, data: *mut f64, width: c_int)>;

/// Output arrays, accumulated into: `f`, `torque` (`nall` x 3), `virial` (6), `vatom`
/// (`nall` x 6, may be null unless `vflag_atom`), `heatflow` (`nall` [power]: LAMMPS's
/// `atom->heatflow`, of `fix property/atom heatflow`; required when `gnn_conducts_heat` is 1,
/// may be null otherwise).
#[repr(C)]
pub struct GnnOutputs {
    pub f: *mut f64,
    pub torque: *mut f64,
    pub virial: *mut f64,
    pub vatom: *mut f64,
    pub heatflow: *mut f64,
}

/// Counts of one force call.
#[repr(C)]
#[derive(Default)]
pub struct GnnStats {
    pub pairs: i64,
    pub contacts: i64,
    /// Bytes of history storage.
    pub history_bytes: i64,
    /// With a learned model: contacts computed by the analytic fallback, and why (a contact
    /// counts once, for the first reason found).
    pub fallback: i64,
    pub outside_envelope: i64,
    pub non_finite: i64,
    pub coulomb: i64,
    pub too_large: i64,
    /// Seconds in the network this call.
    pub inference_seconds: f64,
    /// With `shadow yes`: mean and maximum relative deviation of the learned from the analytic
    /// force over the contacts that used the learned force.
    pub shadow_mean: f64,
    pub shadow_max: f64,
    /// Contacts in a blend band this call (part learned, part analytic; counted in `contacts`,
    /// not in `fallback`).
    pub blended: i64,
    /// Work of this call [energy] of the applied forces relative to the analytic law's, over the
    /// contacts in a blend band and over the fully learned contacts (dt times the power of
    /// F_applied - F_analytic at the call's velocities; positive: energy put in).
    pub blend_work: f64,
    pub learned_work: f64,
    /// With `implicit yes`: conjugate-gradient iterations of this call's solve and the relative
    /// residual it reached (0 without).
    pub implicit_iterations: i64,
    pub implicit_residual: f64,
    /// With a learned model: learned contacts whose tangential force is (part) the Coulomb limit
    /// of the learned normal force, where the law slides (`slip yes`, `pair::slip`).
    pub slipping: i64,
}
