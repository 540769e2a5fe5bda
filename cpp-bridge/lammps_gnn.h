#ifndef LAMMPS_GNN_H
#define LAMMPS_GNN_H

/* Generated from src/ffi by cbindgen; do not edit. Regenerate: UPDATE_HEADER=1 cargo test --test c_header */

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

/*
 Version of this C ABI; the plugin refuses a library with another version.
 */
#define GNN_API_VERSION 16

/*
 Status of a call: success.
 */
#define GNN_OK 0

/*
 Status of a call: refused (bad input, call out of order, unreadable file); see
 [`gnn_last_error`].
 */
#define GNN_ERROR 1

/*
 Status of a call: the handle is null.
 */
#define GNN_NULL_HANDLE 2

/*
 Status of a call: an internal error (a caught panic: a bug); see [`gnn_last_error`].
 */
#define GNN_INTERNAL_ERROR 3

/*
 [`gnn_option_kind`]: the keyword takes a number (LAMMPS `utils::numeric`).
 */
#define GNN_OPTION_NUMBER 1

/*
 [`gnn_option_kind`]: the keyword takes yes/no (LAMMPS `utils::logical`, passed as 1 or 0).
 */
#define GNN_OPTION_LOGICAL 2

/*
 Opaque state of one pair style instance.
 */
typedef struct gnn_handle gnn_handle;

/*
 A half neighbour list (LAMMPS `NeighList`).
 */
typedef struct GnnNeighList {
  int inum;
  const int *ilist;
  /*
   Indexed by atom index.
   */
  const int *numneigh;
  /*
   Indexed by atom index; entries carry the special-bond bits above bit 29.
   */
  const int *const *firstneigh;
  /*
   Changes whenever the list may have been rebuilt (equal values: same list, same order).
   */
  int64_t build;
} GnnNeighList;

/*
 Per-atom arrays for one force call; `nall` = owned + ghost atoms. Vectors are `nall` rows of 3.
 */
typedef struct GnnAtoms {
  int nlocal;
  int nall;
  const double *x;
  const double *v;
  const double *omega;
  const double *radius;
  const double *rmass;
  /*
   Atom types, 1-based.
   */
  const int *type_;
  /*
   Atom IDs (LAMMPS `tagint`, 32-bit with -DLAMMPS_SMALLBIG).
   */
  const int *tag;
  const int *mask;
  /*
   Group bit of `fix freeze`, 0 if none.
   */
  int freeze_groupbit;
  /*
   Rigid-body mass per atom (0 if not in a body), or null without a rigid fix.
   */
  const double *mass_rigid;
  /*
   Temperature per atom [temperature] (LAMMPS's `atom->temperature`, of `fix property/atom
   temperature`), required when [`gnn_conducts_heat`](crate::ffi::gnn_conducts_heat) is 1;
   may be null otherwise (it is then not read).
   */
  const double *temperature;
} GnnAtoms;

/*
 Communicates `width` values per atom of `data` [nall * width] through LAMMPS: forward copies
 each owned atom's values to its ghosts (`comm->forward_comm`), reverse adds each ghost's values
 into its owner's (`comm->reverse_comm`). `ctx` is the step's `comm_ctx`. Called by the library
 during a message-passing model's pass on several ranks, on the thread that runs the network
 while the plugin's compute waits.
 */
typedef void (*GnnCommFn)(void *ctx, double *data, int width);

/*
 Settings of one force call.
 */
typedef struct GnnStep {
  double dt;
  /*
   0 during the setup force call of a run (`update->setupflag`).
   */
  int history_update;
  int newton_pair;
  double special_lj[4];
  int vflag_global;
  int vflag_atom;
  /*
   MPI ranks of the run (1: ghost atoms are mapped to their owned atoms in the graph).
   */
  int nprocs;
  /*
   On several ranks, the plugin's communication of per-atom values for a message-passing
   model or the implicit step (see [`GnnCommFn`]); null on one rank or when neither needs it.
   */
  void *comm_ctx;
  GnnCommFn comm_forward;
  GnnCommFn comm_reverse;
  /*
   On several ranks with `implicit yes`: sums `width` values of `data` over the ranks, in
   place (MPI_Allreduce); null otherwise.
   */
  GnnCommFn comm_sum;
} GnnStep;

/*
 Output arrays, accumulated into: `f`, `torque` (`nall` x 3), `virial` (6), `vatom`
 (`nall` x 6, may be null unless `vflag_atom`), `heatflow` (`nall` [power]: LAMMPS's
 `atom->heatflow`, of `fix property/atom heatflow`; required when `gnn_conducts_heat` is 1,
 may be null otherwise).
 */
typedef struct GnnOutputs {
  double *f;
  double *torque;
  double *virial;
  double *vatom;
  double *heatflow;
} GnnOutputs;

/*
 Counts of one force call.
 */
typedef struct GnnStats {
  int64_t pairs;
  int64_t contacts;
  /*
   Bytes of history storage.
   */
  int64_t history_bytes;
  /*
   With a learned model: contacts computed by the analytic fallback, and why (a contact
   counts once, for the first reason found).
   */
  int64_t fallback;
  int64_t outside_envelope;
  int64_t non_finite;
  int64_t coulomb;
  int64_t too_large;
  /*
   Seconds in the network this call.
   */
  double inference_seconds;
  /*
   With `shadow yes`: mean and maximum relative deviation of the learned from the analytic
   force over the contacts that used the learned force.
   */
  double shadow_mean;
  double shadow_max;
  /*
   Contacts in a blend band this call (part learned, part analytic; counted in `contacts`,
   not in `fallback`).
   */
  int64_t blended;
  /*
   Work of this call [energy] of the applied forces relative to the analytic law's, over the
   contacts in a blend band and over the fully learned contacts (dt times the power of
   F_applied - F_analytic at the call's velocities; positive: energy put in).
   */
  double blend_work;
  double learned_work;
  /*
   With `implicit yes`: conjugate-gradient iterations of this call's solve and the relative
   residual it reached (0 without).
   */
  int64_t implicit_iterations;
  double implicit_residual;
  /*
   With a learned model: learned contacts whose tangential force is (part) the Coulomb limit
   of the learned normal force, where the law slides (`slip yes`, `pair::slip`).
   */
  int64_t slipping;
} GnnStats;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

/*
 The C ABI version of this library ([`GNN_API_VERSION`]).
 */
int gnn_api_version(void);

/*
 Creates a handle; never returns null unless allocation fails.
 */
struct gnn_handle *gnn_new(void);

/*
 Frees a handle made by [`gnn_new`]; null is ignored.

 # Safety
 `h` must come from [`gnn_new`] and not be used afterwards.
 */
void gnn_free(struct gnn_handle *h);

/*
 The message of the last failed call on `h` (empty after a successful call). The pointer
 stays valid until the next call on `h`.

 # Safety
 `h` must be a live handle or null.
 */
const char *gnn_last_error(const struct gnn_handle *h);

/*
 Declares the number of atom types (resets all coefficients).

 # Safety
 `h` must be a live handle.
 */
int gnn_set_ntypes(struct gnn_handle *h, int ntypes);

/*
 Sets the analytic model of type pairs ilo..ihi x jlo..jhi from the arguments of a
 `pair granular` pair_coeff line after the two type ranges (`narg` C strings).

 # Safety
 `args` must point to `narg` NUL-terminated strings.
 */
int gnn_pair_coeff(struct gnn_handle *h,
                   int ilo,
                   int ihi,
                   int jlo,
                   int jhi,
                   int narg,
                   const char *const *args);

/*
 Forgets the analytic model given to type pair (i, j) (either order), so that `gnn_init`
 mixes it from (i, i) and (j, j) again, as for a pair no pair_coeff named.

 # Safety
 `h` must be a live handle.
 */
int gnn_pair_unset(struct gnn_handle *h, int i, int j);

/*
 Resolves all type pairs (mixing the unset ones) and sets up history storage.

 # Safety
 `h` must be a live handle.
 */
int gnn_init(struct gnn_handle *h);

/*
 As [`gnn_init`], for pair gnn as a sub-style of `pair_style hybrid`: a type pair without
 pair_coeff that cannot be mixed is left to the other sub-styles (no model, its contacts
 skipped) instead of being an error.

 # Safety
 `h` must be a live handle.
 */
int gnn_init_sub_style(struct gnn_handle *h);

/*
 History values per contact (0: the models keep no history), -1 for a null handle. Valid
 after [`gnn_init`].

 # Safety
 `h` must be a live handle.
 */
int gnn_history_len(const struct gnn_handle *h);

/*
 1 when some type pair's model conducts heat (a `heat radius` or `heat area` sub-model): the
 per-atom `temperature` ([`GnnAtoms`]) and `heatflow` ([`GnnOutputs`]) must then be passed to
 every force call; 0 otherwise or for a null handle. Valid after [`gnn_init`].

 # Safety
 `h` must be a live handle or null.
 */
int gnn_conducts_heat(const struct gnn_handle *h);

/*
 1 when the global virial is LAMMPS's sum of F . r over owned and ghost atoms rather than
 the pair-by-pair tally (every type pair is `classic/hooke`, no learned model: LAMMPS's
 gran/hooke computes it that way with newton on), 0 otherwise or for a null handle. Valid
 after [`gnn_init`].

 # Safety
 `h` must be a live handle or null.
 */
int gnn_virial_fdotr(const struct gnn_handle *h);

/*
 Contacts that hold non-zero history (a scan of the storage: call it when needed, not per
 step), -1 for a null handle.

 # Safety
 `h` must be a live handle or null.
 */
int64_t gnn_history_contacts(const struct gnn_handle *h);

/*
 The contacts that hold history, for the plugin's per-atom storage (`fix gnn/history`) before
 atoms migrate, a restart file is written or a run ends. For each contact, in list order:
 the atom indices `i[k]` (owned) and `j[k]` (owned or ghost) of its list entry, its
 [`gnn_history_len`] values relative to i in `values_ij[k * len ..]` and the same history
 passed to (j, i) in `values_ji[k * len ..]`. `count` receives the number of contacts; when it
 exceeds `capacity` nothing is written and the caller calls again with larger buffers
 (`capacity` 0 and null buffers ask for the count alone). `nall` is the number of atoms the
 list may refer to. Refused when the stored history belongs to another list build than
 `list->build`.

 # Safety
 The list's pointers must be valid; the buffers must hold `capacity` (times len) entries.
 */
int gnn_history_export(struct gnn_handle *h,
                       const struct GnnNeighList *list,
                       int nall,
                       int64_t capacity,
                       int *i,
                       int *j,
                       double *values_ij,
                       double *values_ji,
                       int64_t *count);

/*
 Fills the history of a freshly built neighbour list from the plugin's per-atom records
 (`fix gnn/history` after a list build, as LAMMPS `fix neigh/history` does): list entry
 (i, j) takes the values of atom i's record whose partner key equals `key[j]`, if the pair
 touches at the build (or a model is in contact beyond touching), or zeros. Atom i (owned) has
 `nrecords[i]` records at `records[i]`, each `1 + len` values: the partner's key, then the
 history relative to i. `key` (the ID each atom had when the records were written) covers all
 `atoms->nall` atoms, owned and ghost. The list's `build` is the one the next force calls will
 pass.

 # Safety
 As [`gnn_compute`] for `atoms` and `list`; `nrecords` and `records` must cover every owned
 atom of the list, and `records[i]` must hold `nrecords[i] * (1 + len)` values.
 */
int gnn_history_import(struct gnn_handle *h,
                       const struct GnnAtoms *atoms,
                       const struct GnnNeighList *list,
                       const int *key,
                       const int *nrecords,
                       const double *const *records);

/*
 The per-pair `cutoff` keyword of types (i, j) after [`gnn_init`], or -1 if none was given.

 # Safety
 `h` must be a live handle and `cutoff` a valid pointer.
 */
int gnn_pair_cutoff(struct gnn_handle *h, int i, int j, double *cutoff);

/*
 Refuses an interaction range of types (i, j) of `cutoff` (`source`: 0 the global cutoff, 1
 the pair's `cutoff`, 2 the largest contact distance of the pair's particles) plus `skin`
 [length] that reaches more than `crate::pair::reach::MAX_REACH` widths of a
 periodic dimension of the box: `width` holds the 3 widths [length] (for a triclinic box, the
 distances between opposite faces), `periodic` the 3 periodicity flags (non-zero: periodic),
 of which the first `dimension` count. Does not need [`gnn_init`].

 # Safety
 `h` must be a live handle; `width` and `periodic` hold 3 values each.
 */
int gnn_check_reach(struct gnn_handle *h,
                    int i,
                    int j,
                    int source,
                    double cutoff,
                    double skin,
                    const double *width,
                    const int *periodic,
                    int dimension);

/*
 The distance beyond touching [length] up to which a contact of types (i, j) between
 particles of radii `radi` and `radj` stays in contact, after [`gnn_init`]: the JKR pull-off
 distance (pair granular's `pulloff_distance`, which widens the neighbour cutoff), or -1 when
 the pair's model has no contact beyond touching (every normal model but jkr).

 # Safety
 `h` must be a live handle and `distance` a valid pointer.
 */
int gnn_pulloff_distance(struct gnn_handle *h,
                         int i,
                         int j,
                         double radi,
                         double radj,
                         double *distance);

/*
 Writes a one-line description of the model of types (i, j) (pair_coeff syntax) into `buf`
 (`len` bytes, NUL-terminated, truncated if needed).

 # Safety
 `buf` must hold `len` bytes.
 */
int gnn_describe(struct gnn_handle *h, int i, int j, char *buf, int len);

/*
 Loads a learned model file (replacing any loaded one). The error names the file and says
 what is wrong with it (missing, empty, truncated, corrupt, other format or version).

 # Safety
 `h` must be a live handle, `path` a C string.
 */
int gnn_load_model(struct gnn_handle *h, const char *path);

/*
 Writes the loaded model's analytic pair_coeff arguments (the default fallback) to `buf`.

 # Safety
 `h` must be a live handle; `buf` holds `len` bytes.
 */
int gnn_model_analytic(struct gnn_handle *h, char *buf, int len);

/*
 Writes to `buf` why the fallback's sub-models are not those the loaded model was trained on
 (the type pairs and slots that differ, one sentence), or an empty string when they are the
 same or no model is loaded. The learned forces follow the training model whatever the
 fallback is; the caller warns. Valid after [`gnn_init`].

 # Safety
 `h` must be a live handle; `buf` holds `len` bytes.
 */
int gnn_fallback_mismatch(struct gnn_handle *h, char *buf, int len);

/*
 Writes a one-line description of the loaded model to `buf`.

 # Safety
 `h` must be a live handle; `buf` holds `len` bytes.
 */
int gnn_model_describe(struct gnn_handle *h, char *buf, int len);

/*
 Declares how many MPI ranks share this node's cores (`MPI_COMM_TYPE_SHARED`): without the
 `threads` keyword or OMP_NUM_THREADS, each rank's network then runs on its share of the cores
 (at least one thread), so that ranks times threads do not oversubscribe them. Call before
 [`gnn_init`].

 # Safety
 `h` must be a live handle.
 */
int gnn_set_node_ranks(struct gnn_handle *h, int ranks);

/*
 Whether the run has a reader of the work sums of `compute pair gnn` (values 14 and 15: the
 work of the blended and of the learned forces relative to the analytic law): 0 leaves them
 out of the force loop (they stay 0), 1 (the default) sums them. The plugin sets it at each
 run's init from whether a `compute pair` exists.

 # Safety
 `h` must be a live handle.
 */
int gnn_set_work_stats(struct gnn_handle *h, int on);

/*
 The threads the loaded model's network runs on after [`gnn_init`] (0: one per core, rayon's
 default), -1 without a model or for a null handle.

 # Safety
 `h` must be a live handle or null.
 */
int gnn_network_threads(const struct gnn_handle *h);

/*
 Message-passing steps M of the loaded model (0: per contact), or -1 without a model or for a
 null handle. A model with M >= 1 reads the neighbourhood of each contact, which on several MPI
 ranks is cut at the sub-domain: a ghost atom is a node of its own.

 # Safety
 `h` must be a live handle or null.
 */
int gnn_model_message_passing(const struct gnn_handle *h);

/*
 Starts a `pair_style gnn` command: forgets a loaded model and the keywords of an earlier one
 (the coefficients stay).

 # Safety
 `h` must be a live handle.
 */
int gnn_begin_settings(struct gnn_handle *h);

/*
 Writes to `kind` how the value of `pair_style gnn` keyword `name` is given:
 [`GNN_OPTION_NUMBER`] or [`GNN_OPTION_LOGICAL`]. An unknown keyword (or one that needs a
 model, after `pair_style gnn none`) fails with the valid keywords in the message. Call after
 [`gnn_load_model`] for a learned model.

 # Safety
 `h` must be a live handle, `name` a C string, `kind` writable.
 */
int gnn_option_kind(struct gnn_handle *h, const char *name, int *kind);

/*
 Sets `pair_style gnn` keyword `name` (a logical one as 1 or 0), validated where it is parsed
 (`src/pair/options.rs`): cutoff (> 0), implicit, implicit_tol (> 0), implicit_iter (>= 1),
 implicit_damping (in [0, 1]), implicit_filter (>= 0), implicit_friction (>= 0), margin, coulomb_tol (>= 0), max_ratio
 (>= 1), shadow, load_floor, blend, blend_floor (>= 0), threads (a whole number >= 1; 0 keeps
 rayon's default), warn_fraction (in [0, 1]).

 # Safety
 `h` must be a live handle, `name` a C string.
 */
int gnn_set_option(struct gnn_handle *h,
                   const char *name,
                   double value);

/*
 Writes the global `cutoff` keyword (-1 if not given) and the `warn_fraction` keyword.

 # Safety
 `h` must be a live handle; both pointers writable.
 */
int gnn_style_settings(struct gnn_handle *h, double *cutoff, double *warn_fraction);

/*
 Checks the loaded model against the run: dimension, units, and the timestep of a model
 trained with a rollout loss. Succeeds trivially without a model.

 # Safety
 `h` must be a live handle, `units` a C string.
 */
int gnn_check_run(struct gnn_handle *h, int dimension, const char *units, double dt);

/*
 The largest stable timestep of this rank's `nlocal` particles with their contact models
 (see `crate::pair::timestep` for the formulas: the Rayleigh time for `hertz/material`, the
 Verlet limit sqrt(2 m/k_n) for `hooke`, none for `hertz`). Writes it to `dt_limit`
 (+infinity if no particle's model has a limit) and a one-line description to `buf`
 (`len` bytes). The caller reduces over MPI ranks and warns when the timestep is above it.

 # Safety
 `h` must be a live, initialised handle; `radius`, `rmass`, `type_` hold `nlocal` values;
 `dt_limit` is writable; `buf` holds `len` bytes.
 */
int gnn_stable_timestep(struct gnn_handle *h,
                        int nlocal,
                        const double *radius,
                        const double *rmass,
                        const int *type_,
                        double *dt_limit,
                        char *buf,
                        int len);

/*
 The widest per-atom exchange [values] the loaded model needs on several MPI ranks: its latent
 width plus one for a message-passing model, 0 for a per-contact model or without a model (-1
 for a null handle). The plugin sizes LAMMPS's communication buffers by it.

 # Safety
 `h` must be a live handle or null.
 */
int gnn_comm_width(const struct gnn_handle *h);

/*
 Number of extra values `gnn_single` writes (compute pair/local p1 ... pN).
 */
int gnn_single_extra(void);

/*
 One pair (i, j) for LAMMPS `Pair::single()`: writes F_ntot/r to `fforce` and
 `gnn_single_extra()` values to `extra` (layout in `src/pair/single.rs`: pair granular's 12,
 the tangential history, and 1 for a learned force, 0 for an analytic one). With a learned
 model the values are those of the force the last force call applied to the pair (learned or
 fallback), and a call with another neighbour list than that call's is refused; without one,
 like pair granular's single(), the pair is computed again and the history of a sliding
 contact is reset onto the Coulomb limit.

 # Safety
 As `gnn_compute`; `extra` must hold `gnn_single_extra()` doubles.
 */
int gnn_single(struct gnn_handle *h,
               const struct GnnAtoms *atoms,
               const struct GnnNeighList *list,
               int i,
               int j,
               double factor_lj,
               double dt,
               double *fforce,
               double *extra);

/*
 Computes every contact of the neighbour list (with the learned model if one is loaded,
 else with the analytic models) and accumulates forces, torques and virial into the
 caller's arrays; writes the counts of the call to `stats` (may be null).

 # Safety
 All pointers in the structs must be valid for the sizes they declare (see [`GnnAtoms`],
 [`GnnNeighList`], [`GnnOutputs`]).
 */
int gnn_compute(struct gnn_handle *h,
                const struct GnnAtoms *atoms,
                const struct GnnNeighList *list,
                const struct GnnStep *step,
                struct GnnOutputs *out,
                struct GnnStats *stats);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* LAMMPS_GNN_H */
