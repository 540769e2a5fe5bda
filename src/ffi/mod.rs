//! The C ABI of the library, used by the LAMMPS plugin in `cpp-bridge/`.
//!
//! Style of DeePMD-kit's C API: an opaque handle made by [`gnn_new`] and released by
//! [`gnn_free`]; every call returns 0 on success and non-zero on error, with the message polled
//! by [`gnn_last_error`]; all arrays are allocated by the caller (LAMMPS); no panic crosses the
//! ABI (each exported body runs under `catch_unwind`). The header `cpp-bridge/lammps_gnn.h` is
//! generated from this module by cbindgen and checked by a test.

mod types;

pub use types::*;

use crate::error::{GnnError, Result};
use crate::history::ContactHistory;
use crate::model::Model;
use crate::pair::{compute_analytic, compute_learned, single_pair, stable_timestep, TrustSettings, AtomArrays, NeighborList, StepOutputs, StepSettings, TypePairTable, SINGLE_EXTRA};
use crate::contact::parse::parse_pair_coeff;
use crate::contact::vec3::Vec3;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Version of this C ABI; the plugin refuses a library with another version.
pub const GNN_API_VERSION: c_int = 4;

/// Opaque state of one pair style instance.
pub struct GnnHandle {
    table: Option<TypePairTable>,
    history: ContactHistory,
    initialized: bool,
    error: CString,
    /// List entry of the last `gnn_single` call.
    single_hint: usize,
    /// The learned model, its trust settings and its thread pool (None: analytic only).
    model: Option<Model>,
    trust: TrustSettings,
    pool: Option<rayon::ThreadPool>,
}

impl GnnHandle {
    fn set_error(&mut self, e: &GnnError) {
        let msg = e.to_string().replace('\0', " ");
        self.error = CString::new(msg).unwrap_or_default();
    }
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

/// Runs `f` on the handle, turning errors and panics into a return code and a message.
fn guarded(h: *mut GnnHandle, f: impl FnOnce(&mut GnnHandle) -> Result<()>) -> c_int {
    let Some(handle) = (unsafe { h.as_mut() }) else { return 2 };
    let r = catch_unwind(AssertUnwindSafe(|| f(&mut *handle)));
    match r {
        Ok(Ok(())) => {
            handle.error = CString::default();
            0
        }
        Ok(Err(e)) => {
            handle.set_error(&e);
            1
        }
        Err(p) => {
            handle.set_error(&GnnError::Internal(panic_text(p)));
            3
        }
    }
}

/// A closure run on a rayon pool while its caller blocks in `install` (it borrows LAMMPS's
/// arrays through raw pointers, which are not `Send`).
struct OnCallerBehalf<F>(F);
unsafe impl<F> Send for OnCallerBehalf<F> {}
impl<R, F: FnOnce() -> R> OnCallerBehalf<F> {
    fn call(self) -> R {
        (self.0)()
    }
}

fn abi<T>(msg: impl Into<String>) -> Result<T> {
    Err(GnnError::Abi(msg.into()))
}

/// The C ABI version of this library ([`GNN_API_VERSION`]).
#[no_mangle]
pub extern "C" fn gnn_api_version() -> c_int {
    GNN_API_VERSION
}

/// Creates a handle; never returns null unless allocation fails.
#[no_mangle]
pub extern "C" fn gnn_new() -> *mut GnnHandle {
    catch_unwind(|| {
        Box::into_raw(Box::new(GnnHandle {
            table: None,
            history: ContactHistory::new(0),
            initialized: false,
            error: CString::default(),
            single_hint: 0,
            model: None,
            trust: TrustSettings::default(),
            pool: None,
        }))
    })
    .unwrap_or(std::ptr::null_mut())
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
    guarded(h, |s| {
        if ntypes < 1 {
            return abi(format!("number of atom types {ntypes} must be >= 1"));
        }
        s.table = Some(TypePairTable::new(ntypes as usize));
        s.initialized = false;
        s.history.clear();
        Ok(())
    })
}

/// Sets the analytic model of type pairs ilo..ihi x jlo..jhi from the arguments of a
/// `pair granular` pair_coeff line after the two type ranges (`narg` C strings).
///
/// # Safety
/// `args` must point to `narg` NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn gnn_pair_coeff(
    h: *mut GnnHandle,
    ilo: c_int,
    ihi: c_int,
    jlo: c_int,
    jhi: c_int,
    narg: c_int,
    args: *const *const c_char,
) -> c_int {
    guarded(h, |s| {
        let Some(table) = s.table.as_mut() else { return abi("gnn_set_ntypes must be called before gnn_pair_coeff") };
        if narg < 0 || (narg > 0 && args.is_null()) {
            return abi("null or negative argument list");
        }
        let mut strs = Vec::with_capacity(narg as usize);
        for k in 0..narg as usize {
            let p = *args.add(k);
            if p.is_null() {
                return abi(format!("argument {k} is null"));
            }
            match CStr::from_ptr(p).to_str() {
                Ok(x) => strs.push(x),
                Err(_) => return abi(format!("argument {k} is not UTF-8")),
            }
        }
        let spec = parse_pair_coeff(&strs)?;
        let to_u = |x: c_int| x.max(0) as usize;
        table.set(to_u(ilo), to_u(ihi), to_u(jlo), to_u(jhi), &spec)?;
        s.initialized = false;
        Ok(())
    })
}

/// Resolves all type pairs (mixing the unset ones) and sets up history storage.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_init(h: *mut GnnHandle) -> c_int {
    guarded(h, |s| {
        let Some(table) = s.table.as_mut() else { return abi("gnn_set_ntypes must be called before gnn_init") };
        table.init()?;
        let len = table.history_len();
        if len != s.history.len_per_contact() {
            s.history = ContactHistory::new(len);
        }
        s.initialized = true;
        Ok(())
    })
}

/// History values per contact (0: the models keep no history). Valid after [`gnn_init`].
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn gnn_history_len(h: *const GnnHandle) -> c_int {
    h.as_ref().map(|s| s.history.len_per_contact() as c_int).unwrap_or(-1)
}

/// The per-pair `cutoff` keyword of types (i, j) after [`gnn_init`], or -1 if none was given.
///
/// # Safety
/// `h` must be a live handle and `cutoff` a valid pointer.
#[no_mangle]
pub unsafe extern "C" fn gnn_pair_cutoff(h: *mut GnnHandle, i: c_int, j: c_int, cutoff: *mut f64) -> c_int {
    guarded(h, |s| {
        if cutoff.is_null() {
            return abi("null cutoff pointer");
        }
        let Some(spec) = s.table.as_ref().and_then(|t| t.spec(i.max(0) as usize, j.max(0) as usize)) else {
            return abi(format!("type pair {i} {j} is not initialised"));
        };
        *cutoff = spec.cutoff.unwrap_or(-1.0);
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
    guarded(h, |s| {
        if buf.is_null() || len < 1 {
            return abi("null or empty description buffer");
        }
        let Some(spec) = s.table.as_ref().and_then(|t| t.spec(i.max(0) as usize, j.max(0) as usize)) else {
            return abi(format!("type pair {i} {j} is not initialised"));
        };
        let text = format!("{}{}", spec.to_args(), if spec.mixed { " (mixed)" } else { "" });
        let bytes = text.as_bytes();
        let n = bytes.len().min(len as usize - 1);
        std::ptr::copy_nonoverlapping(bytes.as_ptr() as *const c_char, buf, n);
        *buf.add(n) = 0;
        Ok(())
    })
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

/// Loads a learned model file (replacing any loaded one). The error names the file and says
/// what is wrong with it (missing, empty, truncated, corrupt, other format or version).
///
/// # Safety
/// `h` must be a live handle, `path` a C string.
#[no_mangle]
pub unsafe extern "C" fn gnn_load_model(h: *mut GnnHandle, path: *const c_char) -> c_int {
    guarded(h, |s| {
        let p = c_str(path, "model path")?;
        s.model = Some(Model::load(std::path::Path::new(p))?);
        Ok(())
    })
}

/// Writes the loaded model's analytic pair_coeff arguments (the default fallback) to `buf`.
///
/// # Safety
/// `h` must be a live handle; `buf` holds `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_model_analytic(h: *mut GnnHandle, buf: *mut c_char, len: c_int) -> c_int {
    guarded(h, |s| match &s.model {
        Some(m) => copy_out(&m.meta.analytic, buf, len),
        None => abi("no model loaded"),
    })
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
    guarded(h, |s| {
        let (Some(m), Some(table)) = (&s.model, &s.table) else { return copy_out("", buf, len) };
        let words: Vec<&str> = m.meta.analytic.split_whitespace().collect();
        let training = parse_pair_coeff(&words)?;
        let diff = table.sub_models_differing_from(&training);
        if diff.is_empty() {
            return copy_out("", buf, len);
        }
        let text = format!(
            "the fallback differs from the model the learned forces were trained on ({}): {}; \
             contacts that take learned forces follow the training model",
            m.meta.analytic,
            diff.join("; ")
        );
        copy_out(&text, buf, len)
    })
}

/// Writes a one-line description of the loaded model to `buf`.
///
/// # Safety
/// `h` must be a live handle; `buf` holds `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gnn_model_describe(h: *mut GnnHandle, buf: *mut c_char, len: c_int) -> c_int {
    guarded(h, |s| match &s.model {
        Some(m) => {
            let a = &m.meta.arch;
            let text = format!(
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
            );
            copy_out(&text, buf, len)
        }
        None => abi("no model loaded"),
    })
}

/// Sets a keyword of the learned model: margin, coulomb_tol, max_ratio (values >= 0), shadow, load_floor
/// (0 or 1), threads (>= 1; 0 keeps rayon's default).
///
/// # Safety
/// `h` must be a live handle, `name` a C string.
#[no_mangle]
pub unsafe extern "C" fn gnn_set_option(h: *mut GnnHandle, name: *const c_char, value: f64) -> c_int {
    guarded(h, |s| {
        let n = c_str(name, "option name")?;
        if !value.is_finite() || value < 0.0 {
            return Err(GnnError::Coeff(format!("keyword {n} = {value} must be finite and >= 0")));
        }
        match n {
            "margin" => s.trust.margin = value,
            "coulomb_tol" => s.trust.coulomb_tol = value,
            "max_ratio" if value >= 1.0 => s.trust.max_ratio = value,
            "max_ratio" => return Err(GnnError::Coeff(format!("keyword max_ratio = {value} must be >= 1"))),
            "shadow" => s.trust.shadow = value != 0.0,
            "load_floor" => s.trust.load_floor = value != 0.0,
            "threads" if value >= 1.0 && value.fract() == 0.0 => {
                s.pool = Some(rayon::ThreadPoolBuilder::new().num_threads(value as usize).build().map_err(|e| GnnError::Internal(e.to_string()))?);
            }
            "threads" if value == 0.0 => s.pool = None,
            "threads" => return Err(GnnError::Coeff(format!("keyword threads = {value} must be a whole number >= 1"))),
            other => return Err(GnnError::Coeff(format!("unknown keyword '{other}' (valid: margin, coulomb_tol, max_ratio, shadow, load_floor, threads)"))),
        }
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
    guarded(h, |s| {
        let Some(m) = &s.model else { return Ok(()) };
        let u = c_str(units, "units")?;
        if dimension as usize != m.meta.dim {
            return Err(GnnError::Coeff(format!("the model was trained in {}D; this run has dimension {dimension}", m.meta.dim)));
        }
        if u != m.meta.units {
            return Err(GnnError::Coeff(format!("the model was trained in units {}; this run uses units {u} (no conversion is applied)", m.meta.units)));
        }
        if m.meta.rollout_trained {
            // the range of the training windows' timesteps, or the data's timestep
            let lo = m.meta.metrics.get("rollout_dt_min").copied().unwrap_or(m.meta.dt);
            let hi = m.meta.metrics.get("rollout_dt_max").copied().unwrap_or(m.meta.dt);
            if dt < lo * (1.0 - 1e-6) || dt > hi * (1.0 + 1e-6) {
                let range = if lo == hi { format!("timestep {lo}") } else { format!("timesteps {lo} to {hi}") };
                return Err(GnnError::Coeff(format!("the model was trained with rollouts at {range}; this run uses {dt}")));
            }
        }
        Ok(())
    })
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
        if !s.initialized {
            return abi("gnn_init must succeed before gnn_stable_timestep");
        }
        if nlocal < 0 || dt_limit.is_null() {
            return abi(format!("gnn_stable_timestep: nlocal {nlocal} or a null dt_limit"));
        }
        let n = nlocal as usize;
        let (r, m, t) = (slice(radius, n, "radius")?, slice(rmass, n, "rmass")?, slice(type_, n, "type")?);
        let table = s.table.as_ref().expect("initialised");
        let limit = stable_timestep(table.dense(), table.ntypes(), r, m, t);
        *dt_limit = limit.map_or(f64::INFINITY, |l| l.dt);
        copy_out(&limit.map_or_else(|| "no particle's model has a timestep limit".to_string(), |l| l.describe()), buf, len)
    })
}

/// Borrows LAMMPS's per-atom arrays and neighbour list, checking sizes and atom types.
///
/// # Safety
/// The pointers must be valid for the sizes they state (`nall` atoms, `inum` list entries).
unsafe fn borrow_inputs<'a>(a: &'a GnnAtoms, l: &'a GnnNeighList, ntypes: usize) -> Result<(AtomArrays<'a>, NeighborList<'a>)> {
    if a.nlocal < 0 || a.nall < a.nlocal || l.inum < 0 {
        return abi(format!("inconsistent sizes nlocal {} nall {} inum {}", a.nlocal, a.nall, l.inum));
    }
    let nall = a.nall as usize;
    let ilist = slice(l.ilist, l.inum as usize, "ilist")?;
    let nrows = ilist.iter().map(|&i| i as usize + 1).max().unwrap_or(0);
    if nrows > nall {
        return abi("ilist refers to atoms beyond nall");
    }
    let type_ = slice(a.type_, nall, "type")?;
    if let Some(bad) = type_.iter().find(|&&t| t < 1 || t as usize > ntypes) {
        return abi(format!("atom type {bad} outside 1..{ntypes}"));
    }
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
    };
    let nl = NeighborList {
        ilist,
        numneigh: slice(l.numneigh, nrows, "numneigh")?,
        firstneigh: slice(l.firstneigh, nrows, "firstneigh")?,
        build: l.build,
    };
    Ok((atoms_arr, nl))
}

/// Number of extra values `gnn_single` writes (compute pair/local p1 ... pN).
#[no_mangle]
pub extern "C" fn gnn_single_extra() -> c_int {
    SINGLE_EXTRA as c_int
}

/// One pair (i, j) for LAMMPS `Pair::single()`: writes F_ntot/r to `fforce` and
/// `gnn_single_extra()` values to `extra` (layout in `src/pair/single.rs`: pair granular's 12,
/// then the tangential history). Like pair granular's single(), it resets the history of a
/// sliding contact onto the Coulomb limit.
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
        if !s.initialized {
            return abi("gnn_init must succeed before gnn_single");
        }
        let (Some(a), Some(l), Some(ff)) = (atoms.as_ref(), list.as_ref(), fforce.as_mut()) else {
            return abi("null argument to gnn_single");
        };
        let extra = slice_mut(extra, SINGLE_EXTRA, "extra")?;
        let table = s.table.as_ref().expect("initialised");
        let ntypes = table.ntypes();
        let (atoms_arr, nl) = borrow_inputs(a, l, ntypes)?;
        if i < 0 || j < 0 || i >= a.nall || j >= a.nall {
            return abi(format!("pair ({i}, {j}) outside the {} atoms", a.nall));
        }
        let r = single_pair(table.dense(), ntypes, &mut s.history, &atoms_arr, &nl, i as usize, j as usize, factor_lj, dt, &mut s.single_hint);
        *ff = r.fforce;
        extra.copy_from_slice(&r.extra);
        Ok(())
    })
}

/// Computes every contact of the neighbour list with the analytic models and accumulates
/// forces, torques and virial into the caller's arrays.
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
        if !s.initialized {
            return abi("gnn_init must succeed before gnn_compute");
        }
        let (Some(a), Some(l), Some(st), Some(o)) = (atoms.as_ref(), list.as_ref(), step.as_ref(), out.as_mut()) else {
            return abi("null argument to gnn_compute");
        };
        let table = s.table.as_ref().expect("initialised");
        let ntypes = table.ntypes();
        let (atoms_arr, nl) = borrow_inputs(a, l, ntypes)?;
        let nall = atoms_arr.x.len();
        let settings = StepSettings {
            dt: st.dt,
            history_update: st.history_update != 0,
            newton_pair: st.newton_pair != 0,
            special_lj: st.special_lj,
            vflag_global: st.vflag_global != 0,
            vflag_atom: st.vflag_atom != 0,
        };
        if o.virial.is_null() {
            return abi("virial is null");
        }
        let mut outputs = StepOutputs {
            f: slice_mut(o.f as *mut Vec3, nall, "f")?,
            torque: slice_mut(o.torque as *mut Vec3, nall, "torque")?,
            virial: &mut *(o.virial as *mut [f64; 6]),
            vatom: if settings.vflag_atom { Some(slice_mut(o.vatom as *mut [f64; 6], nall, "vatom")?) } else { None },
        };
        if let Some(model) = &s.model {
            let (history, trust) = (&mut s.history, s.trust);
            let single_rank = st.nprocs <= 1;
            let mut run = || compute_learned(table.dense(), ntypes, history, model, &trust, single_rank, &atoms_arr, &nl, &settings, &mut outputs);
            let r = match &s.pool {
                // the calling thread waits inside install, so LAMMPS's arrays stay valid
                Some(p) => {
                    let job = OnCallerBehalf(run);
                    p.install(move || job.call())
                }
                None => run(),
            };
            if let Some(stats) = stats.as_mut() {
                stats.contacts = r.contacts as i64;
                stats.fallback = r.fallback as i64;
                stats.outside_envelope = r.outside_envelope as i64;
                stats.non_finite = r.non_finite as i64;
                stats.coulomb = r.coulomb as i64;
                stats.too_large = r.too_large as i64;
                stats.inference_seconds = r.inference_seconds;
                stats.shadow_mean = r.shadow_mean;
                stats.shadow_max = r.shadow_max;
                stats.history_contacts = s.history.active_contacts() as i64;
                stats.history_bytes = s.history.memory_bytes() as i64;
            }
            return Ok(());
        }
        let r = compute_analytic(table.dense(), ntypes, &mut s.history, &atoms_arr, &nl, &settings, &mut outputs);
        if let Some(stats) = stats.as_mut() {
            stats.pairs = r.pairs as i64;
            stats.contacts = r.contacts as i64;
            stats.history_contacts = s.history.active_contacts() as i64;
            stats.history_bytes = s.history.memory_bytes() as i64;
        }
        Ok(())
    })
}
