//! Property-test fuzzing (bounded, runs in CI) of what reads outside input: the model-file
//! loader, the data-set reader, and the C ABI's argument checks. Whatever the bytes or
//! arguments, the answer is a value or an error message: never a panic, never a crash; a mutated
//! model file that still loads is the original model, and the C ABI's size checks answer for a
//! valid model.
//! `scripts/fuzz --minutes 10` runs the same properties for a fixed time outside CI.

use lammps_gnn::dataset::RunData;
use lammps_gnn::ffi::*;
use lammps_gnn::model::envelope::Envelope;
use lammps_gnn::model::features::{EdgeFrame, EDGE_FEATURES_FRICTION, NODE_FEATURES, OUTPUTS_FRICTION};
use lammps_gnn::model::file::{save_model, Model, ModelMeta, ModelParts};
use lammps_gnn::model::graph::Graph;
use lammps_gnn::model::network::Architecture;
use lammps_gnn::model::normalization::{Normalizer, OutputScale};
use ndarray::{Array1, Array2};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::ffi::CString;
use std::panic::catch_unwind;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/lammps-tests/fuzz");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bytes of a small valid model file.
fn model_bytes() -> &'static Vec<u8> {
    static B: OnceLock<Vec<u8>> = OnceLock::new();
    B.get_or_init(|| {
        let arch = Architecture { latent: 4, depth: 1, message_passing: 1, edge_in: 6, node_in: 2, out: 3 };
        let weights = arch.weight_shapes().into_iter().map(|(n, s)| {
            let len = s.iter().product();
            (n, s, (0..len).map(|k| ((k % 7) as f64 - 3.0) * 0.1).collect())
        }).collect();
        let meta = ModelMeta {
            arch,
            dtype: "f32".into(),
            dim: 3,
            units: "si".into(),
            friction: true,
            edge_features: EDGE_FEATURES_FRICTION.iter().map(|s| s.to_string()).collect(),
            node_features: NODE_FEATURES.iter().map(|s| s.to_string()).collect(),
            outputs: OUTPUTS_FRICTION.iter().map(|s| s.to_string()).collect(),
            basis_eps: [1e-3, 1e-3],
            analytic: "hooke 1000 0.5 tangential linear_nohistory 0 0".into(),
            dt: 1e-6,
            integrator: "verlet".into(),
            rollout: None,
        accuracy_floor: None,
            noise: 0.0,
            dataset_manifest_sha256: String::new(),
            code_version: String::new(),
            train_config: String::new(),
            metrics: BTreeMap::new(),
        };
        let parts = ModelParts {
            meta,
            weights,
            edge_norm: Normalizer { mean: Array1::zeros(6), std: Array1::ones(6) },
            node_norm: Normalizer { mean: Array1::zeros(2), std: Array1::ones(2) },
            out: OutputScale { shift: Array1::zeros(3), scale: Array1::ones(3) },
            envelope: Envelope { min: Array1::zeros(6), max: Array1::ones(6) },
        };
        let p = dir().join("valid.gnn");
        save_model(&p, &parts).unwrap();
        std::fs::read(p).unwrap()
    })
}

/// The unmutated model of [`model_bytes`].
fn original() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(|| {
        let p = dir().join("valid.gnn");
        model_bytes();
        Model::load(&p).unwrap()
    })
}

/// One contact with features inside the model's range, to compare predictions.
fn probe_graph() -> Graph {
    let x = Array2::from_shape_vec((1, 6), vec![0.01, -0.1, 0.2, 0.001, 0.0, 0.0]).unwrap();
    let node_x = Array2::from_shape_vec((2, 2), vec![1.0 / 6.0, 1.0, 1.0 / 6.0, 1.0]).unwrap();
    let frame = EdgeFrame { n: [1.0, 0.0, 0.0], xi: [0.0, 1e-3, 0.0], vt: [0.0, 0.2, 0.0], fs: 1.0 };
    Graph { n_nodes: 2, edge_i: vec![0], edge_j: vec![1], edge_x: x, node_x, frames: vec![frame], agg: None }
}

/// Cases per property: 200 in the test suite; `scripts/fuzz` raises it (GNN_FUZZ_CASES) and loops
/// with fresh random seeds for a fixed time.
fn cases() -> u32 {
    std::env::var("GNN_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(200)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn model_loader_never_panics_on_mutated_files(edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8), cut in any::<prop::sample::Index>(), truncate in any::<bool>()) {
        let mut b = model_bytes().clone();
        for (at, v) in edits {
            let i = at.index(b.len());
            b[i] = v;
        }
        if truncate {
            b.truncate(cut.index(b.len()));
        }
        let p = dir().join(format!("mut_{}.gnn", std::process::id()));
        std::fs::write(&p, &b).unwrap();
        let r = catch_unwind(|| Model::load(&p).map_err(|e| e.to_string()));
        prop_assert!(r.is_ok(), "Model::load panicked");
        match r.unwrap() {
            Err(msg) => prop_assert!(msg.contains("mut_"), "the error names the file: {msg}"),
            // the sha256 covers the metadata and every tensor: a file that still loads holds the
            // original model, and predicts exactly its forces
            Ok(m) => {
                let orig = original();
                prop_assert_eq!(&m.meta, &orig.meta, "a mutated file loaded with other metadata");
                let g = probe_graph();
                let (a, b) = (m.predict(&g), orig.predict(&g));
                prop_assert!(a.y == b.y, "a mutated file loaded with other weights: {:?} vs {:?}", a.y, b.y);
            }
        }
    }

    #[test]
    fn a_changed_digit_in_the_metadata_is_refused(at in any::<prop::sample::Index>(), by in 1u8..10) {
        // the digits of the header (the metadata JSON: timestep, basis scales, architecture, ...)
        let b = model_bytes();
        let header_len = u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
        let digits: Vec<usize> = (8..8 + header_len).filter(|&k| b[k].is_ascii_digit()).collect();
        let k = digits[at.index(digits.len())];
        let mut m = b.clone();
        m[k] = b'0' + (m[k] - b'0' + by) % 10;
        let p = dir().join(format!("digit_{}.gnn", std::process::id()));
        std::fs::write(&p, &m).unwrap();
        match Model::load(&p) {
            Err(e) => prop_assert!(e.to_string().contains("digit_"), "the error names the file: {e}"),
            Ok(loaded) => {
                let orig = original();
                prop_assert_eq!(&loaded.meta, &orig.meta, "a changed digit at byte {} loaded as other metadata", k);
                prop_assert!(loaded.predict(&probe_graph()).y == orig.predict(&probe_graph()).y, "a changed digit at byte {} loaded as other weights", k);
            }
        }
    }

    #[test]
    fn dataset_reader_never_panics_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..512), header in 0u64..400) {
        let mut b = header.to_le_bytes().to_vec();
        b.extend(bytes);
        let p = dir().join(format!("rand_{}.safetensors", std::process::id()));
        std::fs::write(&p, &b).unwrap();
        prop_assert!(catch_unwind(|| RunData::open(&p).is_ok()).is_ok(), "RunData::open panicked");
    }

    #[test]
    fn c_abi_rejects_bad_arguments_without_crashing(
        words in prop::collection::vec("[a-z/_]{0,12}|[-+0-9.eE]{1,8}|NULL", 0..12),
        ilo in -3i32..6, ihi in -3i32..6, ntypes in -2i32..5,
        opt in "[a-z_]{0,12}", val in prop::num::f64::ANY,
        nlocal in -5i32..5, nall in -5i32..5, inum in -5i32..5,
    ) {
        unsafe {
            let h = gnn_new();
            prop_assert!(!h.is_null());
            let _ = gnn_set_ntypes(h, ntypes);
            let owned: Vec<CString> = words.iter().map(|w| CString::new(w.as_str()).unwrap()).collect();
            let ptrs: Vec<*const std::ffi::c_char> = owned.iter().map(|c| c.as_ptr()).collect();
            let rc = gnn_pair_coeff(h, ilo, ihi, ilo, ihi, ptrs.len() as i32, ptrs.as_ptr());
            if rc != 0 {
                prop_assert!(!std::ffi::CStr::from_ptr(gnn_last_error(h)).to_bytes().is_empty(), "an error has a message");
            }
            let name = CString::new(opt).unwrap();
            let rc = gnn_set_option(h, name.as_ptr(), val);
            if rc != GNN_OK {
                prop_assert!(!std::ffi::CStr::from_ptr(gnn_last_error(h)).to_bytes().is_empty(), "an error has a message");
            }
            let _ = gnn_init(h);
            // whatever the words did, a valid model for every type, so that what follows reaches
            // the size checks of gnn_compute
            let n = ntypes.max(1);
            prop_assert_eq!(gnn_set_ntypes(h, n), GNN_OK);
            let valid: Vec<CString> = "hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5".split(' ').map(|w| CString::new(w).unwrap()).collect();
            let vp: Vec<*const std::ffi::c_char> = valid.iter().map(|c| c.as_ptr()).collect();
            prop_assert_eq!(gnn_pair_coeff(h, 1, n, 1, n, vp.len() as i32, vp.as_ptr()), GNN_OK);
            prop_assert_eq!(gnn_init(h), GNN_OK, "{:?}", std::ffi::CStr::from_ptr(gnn_last_error(h)));
            // sizes that do not fit the (null) arrays: refused, not read
            let atoms = GnnAtoms { nlocal, nall, x: std::ptr::null(), v: std::ptr::null(), omega: std::ptr::null(), radius: std::ptr::null(), rmass: std::ptr::null(),
                type_: std::ptr::null(), tag: std::ptr::null(), mask: std::ptr::null(), freeze_groupbit: 0, mass_rigid: std::ptr::null() };
            let list = GnnNeighList { inum, ilist: std::ptr::null(), numneigh: std::ptr::null(), firstneigh: std::ptr::null(), build: 0 };
            let step = GnnStep { dt: 1e-6, history_update: 1, newton_pair: 1, special_lj: [1.0; 4], vflag_global: 0, vflag_atom: 0, nprocs: 1 };
            let mut virial = [0.0f64; 6];
            let mut out = GnnOutputs { f: std::ptr::null_mut(), torque: std::ptr::null_mut(), virial: virial.as_mut_ptr(), vatom: std::ptr::null_mut() };
            let rc = gnn_compute(h, &atoms, &list, &step, &mut out, std::ptr::null_mut());
            let msg = std::ffi::CStr::from_ptr(gnn_last_error(h)).to_string_lossy().to_string();
            if nlocal < 0 || nall < nlocal || inum < 0 {
                prop_assert_eq!(rc, GNN_ERROR);
                prop_assert!(msg.contains(&format!("inconsistent sizes nlocal {nlocal} nall {nall} inum {inum}")), "{}", msg);
            } else if nall > 0 || inum > 0 {
                prop_assert_eq!(rc, GNN_ERROR, "non-empty sizes with null arrays are refused");
                prop_assert!(msg.ends_with(" is null"), "the null array is named: {}", msg);
            } else {
                prop_assert_eq!(rc, GNN_OK, "an empty step computes nothing: {}", msg);
            }
            gnn_free(h);
        }
    }
}
