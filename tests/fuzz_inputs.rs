//! Property-test fuzzing (bounded, runs in CI) of what reads outside input: the model-file
//! loader, the data-set reader, and the C ABI's argument checks. Whatever the bytes or
//! arguments, the answer is a value or an error message: never a panic, never a crash.
//! `scripts/fuzz --minutes 10` runs the same properties for a fixed time outside CI.

use lammps_gnn::dataset::RunData;
use lammps_gnn::ffi::*;
use lammps_gnn::model::envelope::Envelope;
use lammps_gnn::model::features::{EDGE_FEATURES_FRICTION, NODE_FEATURES, OUTPUTS_FRICTION};
use lammps_gnn::model::file::{save_model, Model, ModelMeta, ModelParts};
use lammps_gnn::model::network::Architecture;
use lammps_gnn::model::normalization::{Normalizer, OutputScale};
use ndarray::Array1;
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
        let r = catch_unwind(|| Model::load(&p).map(|_| ()).map_err(|e| e.to_string()));
        prop_assert!(r.is_ok(), "Model::load panicked");
        if let Ok(Err(msg)) = r {
            prop_assert!(msg.contains("mut_"), "the error names the file: {msg}");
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
            let _ = gnn_set_option(h, name.as_ptr(), val);
            let _ = gnn_init(h);
            // sizes that do not fit the (null) arrays: refused, not read
            let atoms = GnnAtoms { nlocal, nall, x: std::ptr::null(), v: std::ptr::null(), omega: std::ptr::null(), radius: std::ptr::null(), rmass: std::ptr::null(),
                type_: std::ptr::null(), tag: std::ptr::null(), mask: std::ptr::null(), freeze_groupbit: 0, mass_rigid: std::ptr::null() };
            let list = GnnNeighList { inum, ilist: std::ptr::null(), numneigh: std::ptr::null(), firstneigh: std::ptr::null(), build: 0 };
            let step = GnnStep { dt: 1e-6, history_update: 1, newton_pair: 1, special_lj: [1.0; 4], vflag_global: 0, vflag_atom: 0, nprocs: 1 };
            let mut virial = [0.0f64; 6];
            let mut out = GnnOutputs { f: std::ptr::null_mut(), torque: std::ptr::null_mut(), virial: virial.as_mut_ptr(), vatom: std::ptr::null_mut() };
            let rc = gnn_compute(h, &atoms, &list, &step, &mut out, std::ptr::null_mut());
            if nall > 0 || inum > 0 {
                prop_assert_ne!(rc, 0, "non-empty sizes with null arrays are refused");
            }
            gnn_free(h);
        }
    }
}
