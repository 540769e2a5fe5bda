//! The C ABI of the library, used by the LAMMPS plugin in `cpp-bridge/`.
//!
//! Style of DeePMD-kit's C API: an opaque handle made by [`gnn_new`] and released by
//! [`gnn_free`]; every call returns [`GNN_OK`] on success and another status on error, with the
//! message polled by [`gnn_last_error`]; all arrays are allocated by the caller (LAMMPS); no
//! panic crosses the ABI (each exported body runs under `catch_unwind`). The calls only turn C
//! pointers into slices and strings: what they do is [`crate::pair::style::PairStyle`]'s. The
//! header `cpp-bridge/lammps_gnn.h` is generated from this folder alone by cbindgen and checked
//! by a test.

mod types;

pub use types::*;

use crate::contact::vec3::Vec3;
use crate::error::{GnnError, Result};
use crate::pair::options::OptionKind;
use crate::model::network::NodeExchange;
use crate::pair::style::PairStyle;
use crate::pair::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings, SINGLE_EXTRA};
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Version of this C ABI; the plugin refuses a library with another version.
pub const GNN_API_VERSION: c_int = 16;

/// Status of a call: success.
pub const GNN_OK: c_int = 0;
/// Status of a call: refused (bad input, call out of order, unreadable file); see
/// [`gnn_last_error`].
pub const GNN_ERROR: c_int = 1;
/// Status of a call: the handle is null.
pub const GNN_NULL_HANDLE: c_int = 2;
/// Status of a call: an internal error (a caught panic: a bug); see [`gnn_last_error`].
pub const GNN_INTERNAL_ERROR: c_int = 3;

/// [`gnn_option_kind`]: the keyword takes a number (LAMMPS `utils::numeric`).
pub const GNN_OPTION_NUMBER: c_int = 1;
/// [`gnn_option_kind`]: the keyword takes yes/no (LAMMPS `utils::logical`, passed as 1 or 0).
pub const GNN_OPTION_LOGICAL: c_int = 2;

/// Opaque state of one pair style instance.
pub struct GnnHandle {
    style: PairStyle,
    error: CString,
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".into()
    }
}

/// Runs `f` on the handle's pair style, turning errors and panics into a status and a message.
fn guarded(h: *mut GnnHandle, f: impl FnOnce(&mut PairStyle) -> Result<()>) -> c_int {
    let Some(handle) = (unsafe { h.as_mut() }) else { return GNN_NULL_HANDLE };
    let (code, err) = match catch_unwind(AssertUnwindSafe(|| f(&mut handle.style))) {
        Ok(Ok(())) => (GNN_OK, None),
        Ok(Err(e)) => (GNN_ERROR, Some(e)),
        Err(p) => (GNN_INTERNAL_ERROR, Some(GnnError::Internal(panic_text(p)))),
    };
    let msg = err.map_or_else(String::new, |e| e.to_string().replace('\0', " "));
    handle.error = CString::new(msg).unwrap_or_default();
    code
}

fn abi<T>(msg: impl Into<String>) -> Result<T> {
    Err(GnnError::Abi(msg.into()))
}

unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return abi(format!("{what} is null"));
    }
    Ok(std::slice::from_raw_parts(p, n))
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return abi(format!("{what} is null"));
    }
    Ok(std::slice::from_raw_parts_mut(p, n))
}

unsafe fn c_str<'a>(p: *const c_char, what: &str) -> Result<&'a str> {
    if p.is_null() {
        return abi(format!("{what} is null"));
    }
    CStr::from_ptr(p).to_str().or_else(|_| abi(format!("{what} is not UTF-8")))
}

/// Copies `text` into the caller's buffer of `len` bytes, NUL-terminated, truncated if needed.
fn copy_out(text: &str, buf: *mut c_char, len: c_int) -> Result<()> {
    if buf.is_null() || len <= 0 {
        return abi("output buffer is null or empty");
    }
    let bytes = text.as_bytes();
    let n = bytes.len().min(len as usize - 1);
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf as *mut u8, n);
        *buf.add(n) = 0;
    }
    Ok(())
}

fn index(x: c_int) -> usize {
    x.max(0) as usize
}

/// The C ABI version of this library ([`GNN_API_VERSION`]).
#[no_mangle]
pub extern "C" fn gnn_api_version() -> c_int {
    GNN_API_VERSION
}

/// Creates a handle; never returns null unless allocation fails.
#[no_mangle]
pub extern "C" fn gnn_new() -> *mut GnnHandle {
    catch_unwind(|| Box::into_raw(Box::new(GnnHandle { style: PairStyle::default(), error: CString::default() }))).unwrap_or(std::ptr::null_mut())
}

/// Frees a handle made by [`gnn_new`]; null is ignored.
///
/// # Safety
/// `h` must come from [`gnn_new`] and not be used afterwards.
#[no_mangle]
pub unsafe extern "C" fn gnn_free(h: *mut GnnHandle) {
    if !h.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(h))));
    }
}

/// The message of the last failed call on `h` (empty after a successful call). The pointer
/// stays valid until the next call on `h`.
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_last_error(h: *const GnnHandle) -> *const c_char {
    match h.as_ref() {
        Some(handle) => handle.error.as_ptr(),
        None => c"null gnn handle".as_ptr(),
    }
}


/// Declares the number of atom types (resets all coefficients).
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_set_ntypes(h: *mut GnnHandle, ntypes: c_int) -> c_int {
    guarded(h, |s| s.set_ntypes(ntypes as i64))
}

/// Sets the analytic model of type pairs ilo..ihi x jlo..jhi from the arguments of a
/// `pair granular` pair_coeff line after the two type ranges (`narg` C strings).
///
/// # Safety
/// `args` must point to `narg` NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn gnn_pair_coeff(h: *mut GnnHandle, ilo: c_int, ihi: c_int, jlo: c_int, jhi: c_int, narg: c_int, args: *const *const c_char) -> c_int {
    guarded(h, |s| {
        if narg < 0 || (narg > 0 && args.is_null()) {
            return abi("null or negative argument list");
        }
        let strs = (0..narg as usize).map(|k| c_str(*args.add(k), &format!("argument {k}"))).collect::<Result<Vec<_>>>()?;
        s.pair_coeff(index(ilo), index(ihi), index(jlo), index(jhi), &strs)
    })
}

/// Forgets the analytic model given to type pair (i, j) (either order), so that `gnn_init`
/// mixes it from (i, i) and (j, j) again, as for a pair no pair_coeff named.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_pair_unset(h: *mut GnnHandle, i: c_int, j: c_int) -> c_int {
    guarded(h, |s| s.pair_unset(index(i), index(j)))
}

/// Resolves all type pairs (mixing the unset ones) and sets up history storage.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_init(h: *mut GnnHandle) -> c_int {
    guarded(h, |s| s.init(false))
}

/// As [`gnn_init`], for pair gnn as a sub-style of `pair_style hybrid`: a type pair without
/// pair_coeff that cannot be mixed is left to the other sub-styles (no model, its contacts
/// skipped) instead of being an error.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_init_sub_style(h: *mut GnnHandle) -> c_int {
    guarded(h, |s| s.init(true))
}

/// History values per contact (0: the models keep no history), -1 for a null handle. Valid
/// after [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_history_len(h: *const GnnHandle) -> c_int {
    h.as_ref().map(|s| s.style.history_len() as c_int).unwrap_or(-1)
}

/// 1 when some type pair's model conducts heat (a `heat radius` or `heat area` sub-model): the
/// per-atom `temperature` ([`GnnAtoms`]) and `heatflow` ([`GnnOutputs`]) must then be passed to
/// every force call; 0 otherwise or for a null handle. Valid after [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_conducts_heat(h: *const GnnHandle) -> c_int {
    catch_unwind(AssertUnwindSafe(|| h.as_ref().map_or(0, |s| s.style.conducts_heat() as c_int))).unwrap_or(0)
}

/// 1 when the global virial is LAMMPS's sum of F . r over owned and ghost atoms rather than
/// the pair-by-pair tally (every type pair is `classic/hooke`, no learned model: LAMMPS's
/// gran/hooke computes it that way with newton on), 0 otherwise or for a null handle. Valid
/// after [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_virial_fdotr(h: *const GnnHandle) -> c_int {
    h.as_ref().map_or(0, |s| s.style.virial_fdotr() as c_int)
}

/// Contacts that hold non-zero history (a scan of the storage: call it when needed, not per
/// step), -1 for a null handle.
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_history_contacts(h: *const GnnHandle) -> i64 {
    h.as_ref().map_or(-1, |s| s.style.history_contacts() as i64)
}

/// The neighbour list of `nall` atoms, its entries checked ([`borrow_inputs`] borrows it so).
unsafe fn borrow_list<'a>(l: &'a GnnNeighList, nall: usize) -> Result<NeighborList<'a>> {
    if l.inum < 0 {
        return abi(format!("inconsistent list size inum {}", l.inum));
    }
    let ilist = slice(l.ilist, l.inum as usize, "ilist")?;
    if ilist.iter().any(|&i| i < 0) {
        return abi("ilist holds a negative atom index");
    }
    let nrows = ilist.iter().map(|&i| i as usize + 1).max().unwrap_or(0);
    if nrows > nall {
        return abi("ilist refers to atoms beyond nall");
    }
    Ok(NeighborList {
        ilist,
        numneigh: slice(l.numneigh, nrows, "numneigh")?,
        firstneigh: slice(l.firstneigh, nrows, "firstneigh")?,
        build: l.build,
    })
}

/// The contacts that hold history, for the plugin's per-atom storage (`fix gnn/history`) before
/// atoms migrate, a restart file is written or a run ends. For each contact, in list order:
/// the atom indices `i[k]` (owned) and `j[k]` (owned or ghost) of its list entry, its
/// [`gnn_history_len`] values relative to i in `values_ij[k * len ..]` and the same history
/// passed to (j, i) in `values_ji[k * len ..]`. `count` receives the number of contacts; when it
/// exceeds `capacity` nothing is written and the caller calls again with larger buffers
/// (`capacity` 0 and null buffers ask for the count alone). `nall` is the number of atoms the
/// list may refer to. Refused when the stored history belongs to another list build than
/// `list->build`.
///
/// # Safety
/// The list's pointers must be valid; the buffers must hold `capacity` (times len) entries.
#[no_mangle]
pub unsafe extern "C" fn gnn_history_export(
    h: *mut GnnHandle,
    list: *const GnnNeighList,
    nall: c_int,
    capacity: i64,
    i: *mut c_int,
    j: *mut c_int,
    values_ij: *mut f64,
    values_ji: *mut f64,
    count: *mut i64,
) -> c_int {
    guarded(h, |s| {
        let (Some(l), Some(count)) = (list.as_ref(), count.as_mut()) else { return abi("null argument to gnn_history_export") };
        let nl = borrow_list(l, index(nall))?;
        let len = s.history_len();
        let n = s.history_export(&nl, |_, _, _, _| {})?;
        *count = n as i64;
        if n as i64 > capacity || n == 0 {
            return Ok(());
        }
        let (io, jo) = (slice_mut(i, n, "i")?, slice_mut(j, n, "j")?);
        let (vij, vji) = (slice_mut(values_ij, n * len, "values_ij")?, slice_mut(values_ji, n * len, "values_ji")?);
        let mut k = 0;
        s.history_export(&nl, |a, b, v, back| {
            io[k] = a as c_int;
            jo[k] = b as c_int;
            vij[k * len..(k + 1) * len].copy_from_slice(v);
            vji[k * len..(k + 1) * len].copy_from_slice(back);
            k += 1;
        })?;
        Ok(())
    })
}

/// Fills the history of a freshly built neighbour list from the plugin's per-atom records
/// (`fix gnn/history` after a list build, as LAMMPS `fix neigh/history` does): list entry
/// (i, j) takes the values of atom i's record whose partner key equals `key[j]`, if the pair
/// touches at the build (or a model is in contact beyond touching), or zeros. Atom i (owned) has
/// `nrecords[i]` records at `records[i]`, each `1 + len` values: the partner's key, then the
/// history relative to i. `key` (the ID each atom had when the records were written) covers all
/// `atoms->nall` atoms, owned and ghost. The list's `build` is the one the next force calls will
/// pass.
///
/// # Safety
/// As [`gnn_compute`] for `atoms` and `list`; `nrecords` and `records` must cover every owned
/// atom of the list, and `records[i]` must hold `nrecords[i] * (1 + len)` values.
#[no_mangle]
pub unsafe extern "C" fn gnn_history_import(
    h: *mut GnnHandle,
    atoms: *const GnnAtoms,
    list: *const GnnNeighList,
    key: *const c_int,
    nrecords: *const c_int,
    records: *const *const f64,
) -> c_int {
    guarded(h, |s| {
        s.check_initialized("gnn_history_import")?;
        let (Some(a), Some(l)) = (atoms.as_ref(), list.as_ref()) else { return abi("null argument to gnn_history_import") };
        let (atoms_arr, nl) = borrow_inputs(s, a, l)?;
        let key = slice(key, atoms_arr.x.len(), "key")?;
        let nrows = nl.numneigh.len();
        let (counts, recs) = (slice(nrecords, nrows, "nrecords")?, slice(records, nrows, "records")?);
        let stride = 1 + s.history_len();
        for &i in nl.ilist {
            let i = i as usize;
            if counts[i] < 0 || (counts[i] > 0 && recs[i].is_null()) {
                return abi(format!("atom {i} has {} history records at a null pointer", counts[i]));
            }
        }
        s.history_import(&atoms_arr, &nl, key, |i| if counts[i] > 0 { std::slice::from_raw_parts(recs[i], counts[i] as usize * stride) } else { &[] })
    })
}

/// The per-pair `cutoff` keyword of types (i, j) after [`gnn_init`], or -1 if none was given.
///
/// # Safety
/// `h` must be a live handle and `cutoff` a valid pointer.
#[no_mangle]
pub unsafe extern "C" fn gnn_pair_cutoff(h: *mut GnnHandle, i: c_int, j: c_int, cutoff: *mut f64) -> c_int {
    guarded(h, |s| {
        let Some(c) = cutoff.as_mut() else { return abi("null cutoff pointer") };
        *c = s.pair_cutoff(index(i), index(j))?.unwrap_or(-1.0);
        Ok(())
    })
}

/// Refuses an interaction range of types (i, j) of `cutoff` (`source`: 0 the global cutoff, 1
/// the pair's `cutoff`, 2 the largest contact distance of the pair's particles) plus `skin`
/// [length] that reaches more than `crate::pair::reach::MAX_REACH` widths of a
/// periodic dimension of the box: `width` holds the 3 widths [length] (for a triclinic box, the
/// distances between opposite faces), `periodic` the 3 periodicity flags (non-zero: periodic),
/// of which the first `dimension` count. Does not need [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle; `width` and `periodic` hold 3 values each.
#[no_mangle]
pub unsafe extern "C" fn gnn_check_reach(
    h: *mut GnnHandle,
    i: c_int,
    j: c_int,
    source: c_int,
    cutoff: f64,
    skin: f64,
    width: *const f64,
    periodic: *const c_int,
    dimension: c_int,
) -> c_int {
    use crate::pair::reach::{check_periodic_reach, RangeSource};
    guarded(h, |_| {
        let (w, p) = (slice(width, 3, "width")?, slice(periodic, 3, "periodic")?);
        let source = match source {
            0 => RangeSource::Global,
            1 => RangeSource::Pair(i, j),
            2 => RangeSource::Radii(i, j),
            _ => return abi(format!("gnn_check_reach: source {source} is not 0, 1 or 2")),
        };
        check_periodic_reach(source, cutoff, skin, [w[0], w[1], w[2]], [p[0] != 0, p[1] != 0, p[2] != 0], index(dimension))
    })
}

/// The distance beyond touching [length] up to which a contact of types (i, j) between
/// particles of radii `radi` and `radj` stays in contact, after [`gnn_init`]: the JKR pull-off
/// distance (pair granular's `pulloff_distance`, which widens the neighbour cutoff), or -1 when
/// the pair's model has no contact beyond touching (every normal model but jkr).
///
/// # Safety
/// `h` must be a live handle and `distance` a valid pointer.
#[no_mangle]
pub unsafe extern "C" fn gnn_pulloff_distance(h: *mut GnnHandle, i: c_int, j: c_int, radi: f64, radj: f64, distance: *mut f64) -> c_int {
    guarded(h, |s| {
        let Some(d) = distance.as_mut() else { return abi("null distance pointer") };
        *d = s.pulloff_distance(index(i), index(j), radi, radj)?.unwrap_or(-1.0);
        Ok(())
    })
}

/// Writes a one-line description of the model of types (i, j) (pair_coeff syntax) into `buf`
/// (`len` bytes, NUL-terminated, truncated if needed).
///
/// # Safety
/// `buf` must hold `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_describe(h: *mut GnnHandle, i: c_int, j: c_int, buf: *mut c_char, len: c_int) -> c_int {
    guarded(h, |s| copy_out(&s.describe_pair(index(i), index(j))?, buf, len))
}

/// Loads a learned model file (replacing any loaded one). The error names the file and says
/// what is wrong with it (missing, empty, truncated, corrupt, other format or version).
///
/// # Safety
/// `h` must be a live handle, `path` a C string.
#[no_mangle]
pub unsafe extern "C" fn gnn_load_model(h: *mut GnnHandle, path: *const c_char) -> c_int {
    guarded(h, |s| s.load_model(std::path::Path::new(c_str(path, "model path")?)))
}

/// Writes the loaded model's analytic pair_coeff arguments (the default fallback) to `buf`.
///
/// # Safety
/// `h` must be a live handle; `buf` holds `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_model_analytic(h: *mut GnnHandle, buf: *mut c_char, len: c_int) -> c_int {
    guarded(h, |s| copy_out(s.model_analytic()?, buf, len))
}

/// Writes to `buf` why the fallback's sub-models are not those the loaded model was trained on
/// (the type pairs and slots that differ, one sentence), or an empty string when they are the
/// same or no model is loaded. The learned forces follow the training model whatever the
/// fallback is; the caller warns. Valid after [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle; `buf` holds `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_fallback_mismatch(h: *mut GnnHandle, buf: *mut c_char, len: c_int) -> c_int {
    guarded(h, |s| copy_out(&s.fallback_mismatch().unwrap_or_default(), buf, len))
}

/// Writes a one-line description of the loaded model to `buf`.
///
/// # Safety
/// `h` must be a live handle; `buf` holds `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_model_describe(h: *mut GnnHandle, buf: *mut c_char, len: c_int) -> c_int {
    guarded(h, |s| copy_out(&s.describe_model()?, buf, len))
}

/// Declares how many MPI ranks share this node's cores (`MPI_COMM_TYPE_SHARED`): without the
/// `threads` keyword or OMP_NUM_THREADS, each rank's network then runs on its share of the cores
/// (at least one thread), so that ranks times threads do not oversubscribe them. Call before
/// [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_set_node_ranks(h: *mut GnnHandle, ranks: c_int) -> c_int {
    guarded(h, |s| {
        if ranks < 1 {
            return abi(format!("{ranks} ranks on this node"));
        }
        s.set_node_ranks(ranks as usize);
        Ok(())
    })
}

/// Whether the run has a reader of the work sums of `compute pair gnn` (values 14 and 15: the
/// work of the blended and of the learned forces relative to the analytic law): 0 leaves them
/// out of the force loop (they stay 0), 1 (the default) sums them. The plugin sets it at each
/// run's init from whether a `compute pair` exists.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_set_work_stats(h: *mut GnnHandle, on: c_int) -> c_int {
    guarded(h, |s| {
        s.set_work_stats(on != 0);
        Ok(())
    })
}

/// The threads the loaded model's network runs on after [`gnn_init`] (0: one per core, rayon's
/// default), -1 without a model or for a null handle.
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_network_threads(h: *const GnnHandle) -> c_int {
    h.as_ref().and_then(|s| s.style.network_threads()).map_or(-1, |t| t.map_or(0, |n| n as c_int))
}

/// Message-passing steps M of the loaded model (0: per contact), or -1 without a model or for a
/// null handle. A model with M >= 1 reads the neighbourhood of each contact, which on several MPI
/// ranks is cut at the sub-domain: a ghost atom is a node of its own.
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_model_message_passing(h: *const GnnHandle) -> c_int {
    h.as_ref().map_or(-1, |s| s.style.model_message_passing().map_or(-1, |m| m as c_int))
}

/// Starts a `pair_style gnn` command: forgets a loaded model and the keywords of an earlier one
/// (the coefficients stay).
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_begin_settings(h: *mut GnnHandle) -> c_int {
    guarded(h, |s| {
        s.begin_settings();
        Ok(())
    })
}

/// Writes to `kind` how the value of `pair_style gnn` keyword `name` is given:
/// [`GNN_OPTION_NUMBER`] or [`GNN_OPTION_LOGICAL`]. An unknown keyword (or one that needs a
/// model, after `pair_style gnn none`) fails with the valid keywords in the message. Call after
/// [`gnn_load_model`] for a learned model.
///
/// # Safety
/// `h` must be a live handle, `name` a C string, `kind` writable.
#[no_mangle]
pub unsafe extern "C" fn gnn_option_kind(h: *mut GnnHandle, name: *const c_char, kind: *mut c_int) -> c_int {
    guarded(h, |s| {
        let Some(k) = kind.as_mut() else { return abi("null kind pointer") };
        *k = match s.option_kind(c_str(name, "option name")?)? {
            OptionKind::Number => GNN_OPTION_NUMBER,
            OptionKind::Logical => GNN_OPTION_LOGICAL,
        };
        Ok(())
    })
}

/// Sets `pair_style gnn` keyword `name` (a logical one as 1 or 0), validated where it is parsed
/// (`src/pair/options.rs`): cutoff (> 0), implicit, implicit_tol (> 0), implicit_iter (>= 1),
/// implicit_damping (in [0, 1]), implicit_filter (>= 0), implicit_friction (>= 0), margin, coulomb_tol (>= 0), max_ratio
/// (>= 1), shadow, load_floor, blend, blend_floor (>= 0), threads (a whole number >= 1; 0 keeps
/// rayon's default), warn_fraction (in [0, 1]).
///
/// # Safety
/// `h` must be a live handle, `name` a C string.
#[no_mangle]
pub unsafe extern "C" fn gnn_set_option(h: *mut GnnHandle, name: *const c_char, value: f64) -> c_int {
    guarded(h, |s| s.set_option(c_str(name, "option name")?, value))
}

/// Writes the global `cutoff` keyword (-1 if not given) and the `warn_fraction` keyword.
///
/// # Safety
/// `h` must be a live handle; both pointers writable.
#[no_mangle]
pub unsafe extern "C" fn gnn_style_settings(h: *mut GnnHandle, cutoff: *mut f64, warn_fraction: *mut f64) -> c_int {
    guarded(h, |s| {
        let (Some(c), Some(w)) = (cutoff.as_mut(), warn_fraction.as_mut()) else { return abi("null output pointer") };
        let st = s.settings();
        *c = st.cutoff.unwrap_or(-1.0);
        *w = st.warn_fraction;
        Ok(())
    })
}

/// Checks the loaded model against the run: dimension, units, and the timestep of a model
/// trained with a rollout loss. Succeeds trivially without a model.
///
/// # Safety
/// `h` must be a live handle, `units` a C string.
#[no_mangle]
pub unsafe extern "C" fn gnn_check_run(h: *mut GnnHandle, dimension: c_int, units: *const c_char, dt: f64) -> c_int {
    guarded(h, |s| s.check_run(index(dimension), c_str(units, "units")?, dt))
}

/// The largest stable timestep of this rank's `nlocal` particles with their contact models
/// (see `crate::pair::timestep` for the formulas: the Rayleigh time for `hertz/material`, the
/// Verlet limit sqrt(2 m/k_n) for `hooke`, none for `hertz`). Writes it to `dt_limit`
/// (+infinity if no particle's model has a limit) and a one-line description to `buf`
/// (`len` bytes). The caller reduces over MPI ranks and warns when the timestep is above it.
///
/// # Safety
/// `h` must be a live, initialised handle; `radius`, `rmass`, `type_` hold `nlocal` values;
/// `dt_limit` is writable; `buf` holds `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_stable_timestep(
    h: *mut GnnHandle,
    nlocal: c_int,
    radius: *const f64,
    rmass: *const f64,
    type_: *const c_int,
    dt_limit: *mut f64,
    buf: *mut c_char,
    len: c_int,
) -> c_int {
    guarded(h, |s| {
        if nlocal < 0 || dt_limit.is_null() {
            return abi(format!("gnn_stable_timestep: nlocal {nlocal} or a null dt_limit"));
        }
        let n = nlocal as usize;
        let (r, m, t) = (slice(radius, n, "radius")?, slice(rmass, n, "rmass")?, slice(type_, n, "type")?);
        let limit = s.stable_timestep(r, m, t)?;
        *dt_limit = limit.map_or(f64::INFINITY, |l| l.dt);
        copy_out(&limit.map_or_else(|| "no particle's model has a timestep limit".to_string(), |l| l.describe()), buf, len)
    })
}

/// Borrows LAMMPS's per-atom arrays and neighbour list, checking sizes and atom types.
///
/// # Safety
/// The pointers must be valid for the sizes they state (`nall` atoms, `inum` list entries).
unsafe fn borrow_inputs<'a>(s: &PairStyle, a: &'a GnnAtoms, l: &'a GnnNeighList) -> Result<(AtomArrays<'a>, NeighborList<'a>)> {
    if a.nlocal < 0 || a.nall < a.nlocal || l.inum < 0 {
        return abi(format!("inconsistent sizes nlocal {} nall {} inum {}", a.nlocal, a.nall, l.inum));
    }
    let nall = a.nall as usize;
    let nl = borrow_list(l, nall)?;
    let type_ = slice(a.type_, nall, "type")?;
    s.check_types(type_)?;
    let atoms_arr = AtomArrays {
        nlocal: a.nlocal as usize,
        x: slice(a.x as *const Vec3, nall, "x")?,
        v: slice(a.v as *const Vec3, nall, "v")?,
        omega: slice(a.omega as *const Vec3, nall, "omega")?,
        radius: slice(a.radius, nall, "radius")?,
        rmass: slice(a.rmass, nall, "rmass")?,
        type_,
        tag: slice(a.tag, nall, "tag")?,
        mask: slice(a.mask, nall, "mask")?,
        freeze_groupbit: a.freeze_groupbit,
        mass_rigid: if a.mass_rigid.is_null() { None } else { Some(slice(a.mass_rigid, nall, "mass_rigid")?) },
        temperature: if a.temperature.is_null() { None } else { Some(slice(a.temperature, nall, "temperature")?) },
    };
    Ok((atoms_arr, nl))
}

/// The plugin's communication as a message-passing pass needs it ([`GnnCommFn`]).
struct PluginExchange {
    ctx: *mut std::ffi::c_void,
    forward: unsafe extern "C" fn(*mut std::ffi::c_void, *mut f64, c_int),
    reverse: unsafe extern "C" fn(*mut std::ffi::c_void, *mut f64, c_int),
    sum: GnnCommFn,
    nall: usize,
    sum_ghosts: bool,
}

// The plugin's compute waits while the network runs, and only that thread calls these.
unsafe impl Sync for PluginExchange {}

impl NodeExchange for PluginExchange {
    fn reverse_sum(&self, data: &mut [f64], width: usize) {
        assert!(data.len() >= self.nall * width, "one row of values per atom");
        unsafe { (self.reverse)(self.ctx, data.as_mut_ptr(), width as c_int) }
    }
    fn forward(&self, data: &mut [f64], width: usize) {
        assert!(data.len() >= self.nall * width, "one row of values per atom");
        unsafe { (self.forward)(self.ctx, data.as_mut_ptr(), width as c_int) }
    }
    fn sum_ghosts(&self) -> bool {
        self.sum_ghosts
    }
    fn sum_over_ranks(&self, values: &mut [f64]) {
        let sum = self.sum.expect("the plugin gives a sum over the ranks with implicit yes");
        unsafe { sum(self.ctx, values.as_mut_ptr(), values.len() as c_int) }
    }
}

/// The widest per-atom exchange [values] the loaded model needs on several MPI ranks: its latent
/// width plus one for a message-passing model, 0 for a per-contact model or without a model (-1
/// for a null handle). The plugin sizes LAMMPS's communication buffers by it.
///
/// # Safety
/// `h` must be a live handle or null.
#[no_mangle]
pub unsafe extern "C" fn gnn_comm_width(h: *const GnnHandle) -> c_int {
    h.as_ref().map_or(-1, |s| s.style.comm_width() as c_int)
}

/// Number of extra values `gnn_single` writes (compute pair/local p1 ... pN).
#[no_mangle]
pub extern "C" fn gnn_single_extra() -> c_int {
    SINGLE_EXTRA as c_int
}

/// One pair (i, j) for LAMMPS `Pair::single()`: writes F_ntot/r to `fforce` and
/// `gnn_single_extra()` values to `extra` (layout in `src/pair/single.rs`: pair granular's 12,
/// the tangential history, and 1 for a learned force, 0 for an analytic one). With a learned
/// model the values are those of the force the last force call applied to the pair (learned or
/// fallback), and a call with another neighbour list than that call's is refused; without one,
/// like pair granular's single(), the pair is computed again and the history of a sliding
/// contact is reset onto the Coulomb limit.
///
/// # Safety
/// As `gnn_compute`; `extra` must hold `gnn_single_extra()` doubles.
#[no_mangle]
pub unsafe extern "C" fn gnn_single(
    h: *mut GnnHandle,
    atoms: *const GnnAtoms,
    list: *const GnnNeighList,
    i: c_int,
    j: c_int,
    factor_lj: f64,
    dt: f64,
    fforce: *mut f64,
    extra: *mut f64,
) -> c_int {
    guarded(h, |s| {
        s.check_initialized("gnn_single")?;
        let (Some(a), Some(l), Some(ff)) = (atoms.as_ref(), list.as_ref(), fforce.as_mut()) else {
            return abi("null argument to gnn_single");
        };
        let extra = slice_mut(extra, SINGLE_EXTRA, "extra")?;
        let (atoms_arr, nl) = borrow_inputs(s, a, l)?;
        if i < 0 || j < 0 || i >= a.nall || j >= a.nall {
            return abi(format!("pair ({i}, {j}) outside the {} atoms", a.nall));
        }
        let r = s.single(&atoms_arr, &nl, i as usize, j as usize, factor_lj, dt)?;
        *ff = r.fforce;
        extra.copy_from_slice(&r.extra);
        Ok(())
    })
}

/// Computes every contact of the neighbour list (with the learned model if one is loaded,
/// else with the analytic models) and accumulates forces, torques and virial into the
/// caller's arrays; writes the counts of the call to `stats` (may be null).
///
/// # Safety
/// All pointers in the structs must be valid for the sizes they declare (see [`GnnAtoms`],
/// [`GnnNeighList`], [`GnnOutputs`]).
#[no_mangle]
pub unsafe extern "C" fn gnn_compute(
    h: *mut GnnHandle,
    atoms: *const GnnAtoms,
    list: *const GnnNeighList,
    step: *const GnnStep,
    out: *mut GnnOutputs,
    stats: *mut GnnStats,
) -> c_int {
    guarded(h, |s| {
        s.check_initialized("gnn_compute")?;
        let (Some(a), Some(l), Some(st), Some(o)) = (atoms.as_ref(), list.as_ref(), step.as_ref(), out.as_mut()) else {
            return abi("null argument to gnn_compute");
        };
        let (atoms_arr, nl) = borrow_inputs(s, a, l)?;
        let nall = atoms_arr.x.len();
        let settings = StepSettings {
            dt: st.dt,
            history_update: st.history_update != 0,
            newton_pair: st.newton_pair != 0,
            special_lj: st.special_lj,
            vflag_global: st.vflag_global != 0,
            vflag_atom: st.vflag_atom != 0,
        };
        let Some(virial) = (o.virial as *mut [f64; 6]).as_mut() else { return abi("virial is null") };
        let mut outputs = StepOutputs {
            f: slice_mut(o.f as *mut Vec3, nall, "f")?,
            torque: slice_mut(o.torque as *mut Vec3, nall, "torque")?,
            virial,
            vatom: if settings.vflag_atom { Some(slice_mut(o.vatom as *mut [f64; 6], nall, "vatom")?) } else { None },
            heatflow: if o.heatflow.is_null() { None } else { Some(slice_mut(o.heatflow, nall, "heatflow")?) },
        };
        let call = ForceCall { atoms: atoms_arr, list: nl, step: settings };
        let exchange = match (st.comm_forward, st.comm_reverse) {
            (Some(forward), Some(reverse)) if st.nprocs > 1 => Some(PluginExchange { ctx: st.comm_ctx, forward, reverse, sum: st.comm_sum, nall, sum_ghosts: st.newton_pair != 0 }),
            _ => None,
        };
        let r = s.compute(&call, st.nprocs, &mut outputs, exchange.as_ref().map(|x| x as &(dyn NodeExchange + Sync)))?;
        if let Some(stats) = stats.as_mut() {
            let l = &r.stats;
            *stats = GnnStats {
                pairs: l.walk.pairs as i64,
                contacts: l.walk.contacts as i64,
                fallback: l.fallback as i64,
                outside_envelope: l.outside_envelope as i64,
                non_finite: l.non_finite as i64,
                coulomb: l.coulomb as i64,
                too_large: l.too_large as i64,
                inference_seconds: l.inference_seconds,
                shadow_mean: l.shadow_mean,
                shadow_max: l.shadow_max,
                blended: l.blended as i64,
                blend_work: l.blend_work,
                learned_work: l.learned_work,
                history_bytes: r.history_bytes as i64,
                implicit_iterations: r.implicit.iterations as i64,
                implicit_residual: r.implicit.residual,
                slipping: l.slipping as i64,
            };
        }
        Ok(())
    })
}
