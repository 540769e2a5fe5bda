//! The C ABI refuses misuse with an error code and a message, and never panics across it.

use lammps_gnn::ffi::*;
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

fn last_error(h: *const GnnHandle) -> String {
    unsafe { CStr::from_ptr(gnn_last_error(h)).to_string_lossy().into_owned() }
}

fn coeff(h: *mut GnnHandle, args: &str) -> i32 {
    let owned: Vec<CString> = args.split_whitespace().map(|a| CString::new(a).unwrap()).collect();
    let ptrs: Vec<*const std::ffi::c_char> = owned.iter().map(|c| c.as_ptr()).collect();
    unsafe { gnn_pair_coeff(h, 1, 1, 1, 1, ptrs.len() as i32, ptrs.as_ptr()) }
}

#[test]
fn misuse_is_reported_not_fatal() {
    assert_eq!(gnn_api_version(), GNN_API_VERSION);
    let h = gnn_new();
    assert!(!h.is_null());
    unsafe {
        assert_ne!(gnn_init(h), 0);
        assert!(last_error(h).contains("gnn_set_ntypes must be called"), "{}", last_error(h));
        assert_ne!(gnn_set_ntypes(h, 0), 0);
        assert!(last_error(h).contains("number of atom types 0"));
        assert_eq!(gnn_set_ntypes(h, 1), 0);
        assert_eq!(last_error(h), "");
        assert_ne!(gnn_pair_coeff(h, 1, 1, 1, 1, 3, null()), 0);
        assert_ne!(gnn_pair_coeff(h, 1, 5, 1, 1, 0, null()), 0);
        assert_ne!(gnn_compute(h, null(), null(), null(), null_mut(), null_mut()), 0);
        assert!(last_error(h).contains("gnn_init must succeed"), "{}", last_error(h));
        assert_eq!(coeff(h, "hooke 1000 0.5 tangential linear_nohistory 0.5 0.5"), 0);
        assert_eq!(gnn_init(h), 0);
        assert_eq!(gnn_history_len(h), 0, "a history-free model stores no history");
        assert_ne!(gnn_compute(h, null(), null(), null(), null_mut(), null_mut()), 0);
        assert!(last_error(h).contains("null argument"));
        assert_ne!(gnn_pair_cutoff(h, 1, 1, null_mut()), 0);
        // no contact beyond touching for hooke: -1; a null pointer or an unset pair is refused
        let mut d = 0.0;
        assert_eq!(gnn_pulloff_distance(h, 1, 1, 1e-3, 1e-3, &mut d), 0);
        assert_eq!(d, -1.0);
        assert_ne!(gnn_pulloff_distance(h, 1, 1, 1e-3, 1e-3, null_mut()), 0);
        assert_ne!(gnn_pulloff_distance(h, 3, 3, 1e-3, 1e-3, &mut d), 0);
        assert_ne!(gnn_describe(h, 3, 3, null_mut(), 0), 0);
        // without a model there is nothing to differ from; a null buffer is refused
        let mut buf = [1 as std::ffi::c_char; 64];
        assert_eq!(gnn_fallback_mismatch(h, buf.as_mut_ptr(), 64), 0);
        assert_eq!(buf[0], 0, "empty text");
        assert_ne!(gnn_fallback_mismatch(h, null_mut(), 64), 0);
        // JKR: cbrt(3 pi^2/16) cbrt(R* gamma^2/E*^2), E* = E/(2 (1 - nu^2)), R* = R/2
        assert_eq!(coeff(h, "jkr 1e7 0.5 0.3 2.0 tangential linear_nohistory 0.5 0.5"), 0);
        assert_eq!(gnn_init(h), 0);
        assert_eq!(gnn_history_len(h), 1, "a JKR contact keeps its flag");
        assert_eq!(gnn_pulloff_distance(h, 1, 1, 1e-3, 1e-3, &mut d), 0);
        let estar = 1e7 / (2.0 * (1.0 - 0.09));
        let want = 1.2277228507842888 * (0.5e-3 * 4.0 / (estar * estar) as f64).cbrt();
        assert!((d - want).abs() <= 1e-14 * want, "{d} vs {want}");
        // the reach of a range across a periodic box: null arrays and an unknown source are
        // refused; 3 widths pass, more are refused naming the axis
        let (width, periodic) = ([1.0, 1.0, 1.0], [1, 1, 1]);
        assert_eq!(gnn_check_reach(h, 1, 1, 2, 2.0, 1.0, width.as_ptr(), periodic.as_ptr(), 3), 0);
        assert_ne!(gnn_check_reach(h, 1, 1, 2, 2.5, 1.0, width.as_ptr(), periodic.as_ptr(), 3), 0);
        assert!(last_error(h).starts_with("types 1 1: the largest contact distance of their particles, 2.5, plus the skin 1 is 3.50 widths of the periodic box in x"), "{}", last_error(h));
        assert_ne!(gnn_check_reach(h, 1, 1, 3, 0.1, 0.0, width.as_ptr(), periodic.as_ptr(), 3), 0);
        assert!(last_error(h).contains("source 3 is not 0, 1 or 2"), "{}", last_error(h));
        assert_ne!(gnn_check_reach(h, 1, 1, 0, 0.1, 0.0, null(), periodic.as_ptr(), 3), 0);
        assert_ne!(gnn_check_reach(h, 1, 1, 0, 0.1, 0.0, width.as_ptr(), null(), 3), 0);
        assert!(last_error(h).contains("periodic is null"), "{}", last_error(h));
        // a null handle is an error code, not a crash
        assert_ne!(gnn_init(null_mut()), 0);
        assert_eq!(gnn_history_len(null()), -1);
        gnn_free(h);
        gnn_free(null_mut());
    }
}

#[test]
fn compute_on_two_touching_spheres() {
    let h = gnn_new();
    unsafe {
        assert_eq!(gnn_set_ntypes(h, 1), 0);
        assert_eq!(coeff(h, "hooke 1000 0 damping velocity tangential linear_history 100 0 0.5"), 0);
        assert_eq!(gnn_init(h), 0);
        assert_eq!(gnn_history_len(h), 3);
        let x = [0.0, 0.0, 0.0, 1.9, 0.0, 0.0];
        let v = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        let w = [0.0; 6];
        let radius = [1.0, 1.0];
        let rmass = [1.0, 1.0];
        let types = [1, 1];
        let tags = [1, 2];
        let mask = [1, 1];
        let atoms = GnnAtoms {
            nlocal: 2,
            nall: 2,
            x: x.as_ptr(),
            v: v.as_ptr(),
            omega: w.as_ptr(),
            radius: radius.as_ptr(),
            rmass: rmass.as_ptr(),
            type_: types.as_ptr(),
            tag: tags.as_ptr(),
            mask: mask.as_ptr(),
            freeze_groupbit: 0,
            mass_rigid: null(),
            temperature: null(),
        };
        let ilist = [0, 1];
        let numneigh = [1, 0];
        let row0 = [1i32];
        let row1: [i32; 0] = [];
        let first = [row0.as_ptr(), row1.as_ptr()];
        let list = GnnNeighList { inum: 2, ilist: ilist.as_ptr(), numneigh: numneigh.as_ptr(), firstneigh: first.as_ptr(), build: 1 };
        let step = GnnStep { dt: 1e-3, history_update: 1, newton_pair: 1, special_lj: [1.0; 4], vflag_global: 1, vflag_atom: 0, nprocs: 1, comm_ctx: std::ptr::null_mut(), comm_forward: None, comm_reverse: None, comm_sum: None };
        let mut f = [0.0; 6];
        let mut t = [0.0; 6];
        let mut virial = [0.0; 6];
        let mut out = GnnOutputs { f: f.as_mut_ptr(), torque: t.as_mut_ptr(), virial: virial.as_mut_ptr(), vatom: null_mut(), heatflow: null_mut() };
        let mut stats = GnnStats::default();
        assert_eq!(gnn_compute(h, &atoms, &list, &step, &mut out, &mut stats), 0, "{}", last_error(h));
        assert_eq!(stats.contacts, 1);
        assert_eq!(gnn_history_contacts(h), 1);
        // normal: k delta = 1000 * 0.1 pushes i (at x = 0) towards -x; Newton's third law
        assert!((f[0] + 100.0).abs() < 1e-9, "{f:?}");
        for k in 0..3 {
            assert_eq!(f[k], -f[3 + k]);
        }
        // tangential spring opposes v_i (along +y): F_t,y = -k_t dt v = -0.1
        assert!((f[1] + 0.1).abs() < 1e-12, "{f:?}");
        // virial xx = dx fx = (0 - 1.9) * (-100)
        assert!((virial[0] - 190.0).abs() < 1e-9, "{virial:?}");
        // an atom type outside the table is refused
        let bad_types = [1, 7];
        let bad = GnnAtoms { type_: bad_types.as_ptr(), ..atoms };
        assert_ne!(gnn_compute(h, &bad, &list, &step, &mut out, &mut stats), 0);
        assert!(last_error(h).contains("atom type 7 outside 1..1"), "{}", last_error(h));
        gnn_free(h);
    }
}

#[test]
fn heat_flows_through_two_touching_spheres_and_needs_the_arrays() {
    let h = gnn_new();
    unsafe {
        assert_eq!(gnn_set_ntypes(h, 1), 0);
        assert_eq!(coeff(h, "hooke 1000 0 damping velocity tangential linear_nohistory 0 0.5"), 0);
        assert_eq!(gnn_init(h), 0);
        assert_eq!(gnn_conducts_heat(h), 0, "no heat model");
        assert_eq!(coeff(h, "hooke 1000 0 damping velocity tangential linear_nohistory 0 0.5 heat radius 2.0"), 0);
        assert_eq!(gnn_conducts_heat(h), 0, "not before init");
        assert_eq!(gnn_init(h), 0);
        assert_eq!(gnn_conducts_heat(h), 1);
        assert_eq!(gnn_conducts_heat(null()), 0);
        // overlap 0.1, R_eff 0.5: a = sqrt(delta R_eff); i at 300, j at 350
        let x = [0.0, 0.0, 0.0, 1.9, 0.0, 0.0];
        let zero = [0.0; 6];
        let (radius, rmass, types, tags, mask) = ([1.0, 1.0], [1.0, 1.0], [1, 1], [1, 2], [1, 1]);
        let temperature = [300.0, 350.0];
        let atoms = GnnAtoms {
            nlocal: 2, nall: 2, x: x.as_ptr(), v: zero.as_ptr(), omega: zero.as_ptr(), radius: radius.as_ptr(), rmass: rmass.as_ptr(),
            type_: types.as_ptr(), tag: tags.as_ptr(), mask: mask.as_ptr(), freeze_groupbit: 0, mass_rigid: null(), temperature: temperature.as_ptr(),
        };
        let (ilist, numneigh, row0, row1) = ([0, 1], [1, 0], [1i32], [0i32; 0]);
        let first = [row0.as_ptr(), row1.as_ptr()];
        let list = GnnNeighList { inum: 2, ilist: ilist.as_ptr(), numneigh: numneigh.as_ptr(), firstneigh: first.as_ptr(), build: 1 };
        let step = GnnStep { dt: 1e-3, history_update: 1, newton_pair: 1, special_lj: [1.0; 4], vflag_global: 0, vflag_atom: 0, nprocs: 1, comm_ctx: std::ptr::null_mut(), comm_forward: None, comm_reverse: None, comm_sum: None };
        let (mut f, mut t, mut virial, mut q) = ([0.0; 6], [0.0; 6], [0.0; 6], [1.0, 2.0]);
        let mut out = GnnOutputs { f: f.as_mut_ptr(), torque: t.as_mut_ptr(), virial: virial.as_mut_ptr(), vatom: null_mut(), heatflow: q.as_mut_ptr() };
        assert_eq!(gnn_compute(h, &atoms, &list, &step, &mut out, null_mut()), 0, "{}", last_error(h));
        // Q = 2 k a (T_j - T_i) into i, accumulated into what was there; its negative into j
        let a = ((2.0f64 - 1.9) * 0.5).sqrt();
        let dq = 2.0 * 2.0 * a * (350.0 - 300.0);
        assert_eq!(q, [1.0 + dq, 2.0 - dq]);
        // without the temperature or the heatflow the call is refused, naming what is missing
        let no_t = GnnAtoms { temperature: null(), ..atoms };
        assert_ne!(gnn_compute(h, &no_t, &list, &step, &mut out, null_mut()), 0);
        assert!(last_error(h).contains("the heat model of types 1 1 needs the per-atom temperature"), "{}", last_error(h));
        let mut no_q = GnnOutputs { heatflow: null_mut(), ..out };
        assert_ne!(gnn_compute(h, &atoms, &list, &step, &mut no_q, null_mut()), 0);
        assert!(last_error(h).contains("needs the per-atom heatflow"), "{}", last_error(h));
        gnn_free(h);
    }
}
