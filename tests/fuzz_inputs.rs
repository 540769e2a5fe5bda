//! Property-test fuzzing (bounded, runs in CI) of what reads outside input: the model-file
//! loader, the data-set reader, the C ABI's argument checks, and the command lines
//! (`scripts/generate`, `scripts/report`, `gnn-train`). Whatever the bytes or arguments, the
//! answer is a value or an error message: never a panic, never a crash; a mutated model file that
//! still loads is the original model, and the C ABI's size checks answer for a valid model. A
//! command line with an argument it cannot use ends within 30 s with a non-zero exit and a message
//! naming an argument, never a traceback or a panic.
//! `scripts/fuzz --minutes 10` runs the same properties for a fixed time outside CI.

mod common;
use common::{root, run_bounded};
use lammps_gnn::dataset::RunData;
use lammps_gnn::ffi::*;
use lammps_gnn::model::features::EdgeFrame;
use lammps_gnn::model::file::{save_model, Model};
use lammps_gnn::model::graph::Graph;
use lammps_gnn::model::network::Architecture;
use ndarray::Array2;
use proptest::prelude::*;
use std::ffi::CString;
use std::panic::catch_unwind;
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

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
        let parts = common::random_weight_parts(arch, "f32", "hooke 1000 0.5 tangential linear_nohistory 0 0");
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
    let frame = EdgeFrame::new([1.0, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.2, 0.0], 1.0);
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

    /// The reach check takes any numbers: it passes, or refuses with a message; it passes only
    /// a finite range, and only one within 3 widths of every periodic dimension it counts.
    #[test]
    fn c_abi_reach_check_takes_any_numbers(
        source in -2i32..5, cutoff in length(), skin in length(),
        width in prop::array::uniform3(length()), periodic in prop::array::uniform3(-1i32..3), dimension in -2i32..6,
    ) {
        unsafe {
            let h = gnn_new();
            let rc = gnn_check_reach(h, 1, 2, source, cutoff, skin, width.as_ptr(), periodic.as_ptr(), dimension);
            let msg = std::ffi::CStr::from_ptr(gnn_last_error(h)).to_string_lossy().to_string();
            gnn_free(h);
            if !(0..=2).contains(&source) {
                prop_assert_eq!(rc, GNN_ERROR);
                prop_assert!(msg.contains(&format!("source {source} is not 0, 1 or 2")), "{}", msg);
            } else if rc == GNN_OK {
                let reach = cutoff + skin;
                prop_assert!(reach.is_finite(), "a range that is not finite passed");
                for d in 0..(dimension.clamp(0, 3) as usize) {
                    prop_assert!(periodic[d] == 0 || !(width[d] > 0.0) || reach / width[d] <= 3.0, "{reach} passed in {d} of width {}", width[d]);
                }
            } else {
                prop_assert_eq!(rc, GNN_ERROR);
                prop_assert!(msg.contains(" plus the skin "), "{}", msg);
            }
        }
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
                type_: std::ptr::null(), tag: std::ptr::null(), mask: std::ptr::null(), freeze_groupbit: 0, mass_rigid: std::ptr::null(), temperature: std::ptr::null() };
            let list = GnnNeighList { inum, ilist: std::ptr::null(), numneigh: std::ptr::null(), firstneigh: std::ptr::null(), build: 0 };
            let step = GnnStep { dt: 1e-6, history_update: 1, newton_pair: 1, special_lj: [1.0; 4], vflag_global: 0, vflag_atom: 0, nprocs: 1, comm_ctx: std::ptr::null_mut(), comm_forward: None, comm_reverse: None, comm_sum: None };
            let mut virial = [0.0f64; 6];
            let mut out = GnnOutputs { f: std::ptr::null_mut(), torque: std::ptr::null_mut(), virial: virial.as_mut_ptr(), vatom: std::ptr::null_mut(), heatflow: std::ptr::null_mut() };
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

/// Any f64 or, as often, a length of 0 to 10 mm (so that ranges of a few box widths, on both
/// sides of the reach check's limit, come up).
fn length() -> impl Strategy<Value = f64> {
    prop_oneof![prop::num::f64::ANY, 0.0f64..0.01]
}

/// Cases per command-line property: a tenth of [`cases`] (each case starts a process).
fn cli_cases() -> u32 {
    (cases() / 10).max(1)
}

/// Files and folders the command-line cases point at: (an existing file, a folder without a
/// manifest, a folder that looks like a data set to the argument checks, a fresh folder name, a
/// path that neither exists nor can be made: it goes through the file). Every path is in the
/// scratch folder, or /proc/x.
fn cli_paths() -> &'static [String; 5] {
    static P: OnceLock<[String; 5]> = OnceLock::new();
    P.get_or_init(|| {
        let d = dir().join("cli");
        std::fs::create_dir_all(d.join("empty")).unwrap();
        std::fs::create_dir_all(d.join("dataset")).unwrap();
        std::fs::write(d.join("dataset/manifest.json"), "{}").unwrap();
        std::fs::write(d.join("a_file.gnn"), "not a model").unwrap();
        let s = |p: PathBuf| p.display().to_string();
        [s(d.join("a_file.gnn")), s(d.join("empty")), s(d.join("dataset")), s(d.join("fresh")), s(d.join("a_file.gnn/x.toml"))]
    })
}

/// One argument or option of a case: a word from `good` (which may or may not be usable) or a
/// value from a list of values that no option takes.
fn cli_word(good: &'static [&'static str]) -> impl Strategy<Value = String> {
    let p = cli_paths();
    let paths = vec![p[0].clone(), p[1].clone(), p[2].clone(), format!("{}/{}", p[3], std::process::id()), p[4].clone(), "/proc/x".into()];
    prop_oneof![
        prop::sample::select(good).prop_map(String::from),
        prop::sample::select(vec!["0", "-1", "2", "nan", "inf", "1e999", "x", "", "3.5", "1,3"]).prop_map(String::from),
        prop::sample::select(paths),
    ]
}

/// Runs a command line; the properties every case must have. The first `fixed` arguments (a
/// command word that every message of that command repeats) do not count as named.
fn cli_case(cmd: &mut Command, args: &[String], fixed: usize) -> Result<(), TestCaseError> {
    let b = run_bounded(cmd.args(args), Duration::from_secs(30));
    let shown = format!("{args:?}:\n{}", b.output);
    prop_assert!(!b.timed_out, "still running after 30 s (killed): {}", shown);
    prop_assert!(b.code.is_some() && b.code != Some(0), "exit {:?}: {}", b.code, shown);
    prop_assert!(!b.output.contains("Traceback") && !b.output.contains("panicked"), "{}", shown);
    // the message names an argument: one of the words given is a word of the error line (quotes,
    // colons and brackets around it aside; an empty one is named as '' or ""), not only of the
    // usage line, which names every option
    let error = b.output.lines().filter(|l| l.to_lowercase().contains("error")).collect::<Vec<_>>().join(" ");
    let words: std::collections::HashSet<&str> = error.split_whitespace().map(|w| w.trim_matches(|c: char| "'\"`:,;()[]{}".contains(c))).collect();
    let named = args[fixed..].iter().any(|a| if a.is_empty() { error.contains("''") || error.contains("\"\"") } else { words.contains(a.as_str()) });
    prop_assert!(named, "no argument named: {}", shown);
    Ok(())
}

/// Inserts `bad` (words that make the command line unusable) at `at` among `words`. A bad item
/// of one word is unusable in every place (as an option's value too); one of several words
/// starts with its option, which no option takes as its value.
fn with_bad(mut words: Vec<String>, bad: Vec<String>, at: prop::sample::Index) -> Vec<String> {
    let k = at.index(words.len() + 1);
    for (j, w) in bad.into_iter().enumerate() {
        words.insert(k + j, w);
    }
    words
}

/// What makes a generate command line unusable, whatever else it holds.
fn generate_bad() -> impl Strategy<Value = Vec<String>> {
    let p = cli_paths();
    prop_oneof![
        prop::sample::select(vec!["0", "-1", "x", "nan", "1e999", ""]).prop_map(|v| vec!["--jobs".to_string(), v.to_string()]),
        prop::sample::select(vec![p[0].clone(), p[4].clone(), "/proc/x".to_string()]).prop_map(|v| vec!["--out".to_string(), v]),
        prop::sample::select(vec![p[0].clone(), p[4].clone(), "/proc/x".to_string()]).prop_map(|v| vec![v]), // no sweep, no folder
        Just(vec!["--frobnicate".to_string()]),
    ]
}

/// What makes a report command line unusable.
fn report_bad() -> impl Strategy<Value = Vec<String>> {
    let p = cli_paths();
    prop_oneof![
        Just(vec!["--models".to_string(), p[4].replace("x.toml", "typo.gnn")]),
        prop::sample::select(vec!["1", "0", "-3", "x"]).prop_map(|v| vec!["--n".to_string(), v.to_string()]),
        prop::sample::select(vec!["0", "1", "2", "nan", "-0.1"]).prop_map(|v| vec!["--strain".to_string(), v.to_string()]),
        prop::sample::select(vec!["3", "1,x", "", "0"]).prop_map(|v| vec!["--scale".to_string(), v.to_string()]),
        prop::sample::select(vec!["--repeats", "--scale-steps", "--scale-repeats"]).prop_map(|f| vec![f.to_string(), "0".to_string()]),
        prop::sample::select(vec![p[0].clone(), p[4].clone(), "/proc/x".to_string()]).prop_map(|v| vec!["--out".to_string(), v]),
        Just(vec!["--frobnicate".to_string()]),
        Just(vec![p[4].clone()]), // a stray word: no model, no folder, no number
    ]
}

/// What makes a gnn-train command line unusable (after the command word).
#[cfg(feature = "train")]
fn gnn_train_bad() -> impl Strategy<Value = Vec<String>> {
    let p = cli_paths();
    prop_oneof![
        prop::sample::select(vec!["--model", "--config", "--init", "--run"]).prop_map(move |f| vec![f.to_string(), p[4].clone()]),
        prop::sample::select(vec!["0", "-1", "x", ""]).prop_map(|v| vec!["--runs".to_string(), v.to_string()]),
        prop::sample::select(vec!["0", "-1", "nan", "inf"]).prop_map(|v| vec!["--tol".to_string(), v.to_string()]),
        Just(vec!["--split".to_string(), "everything".to_string()]),
        prop::sample::select(vec!["--pressure", "--gap", "--noise", "--step"]).prop_map(|f| vec![f.to_string(), "-1".to_string()]),
        Just(vec!["--units".to_string(), "furlongs".to_string()]),
        Just(vec!["--data".to_string(), p[1].clone()]),
        Just(vec!["--frobnicate".to_string()]),
        Just(vec![p[4].clone()]), // a stray word: no file, no folder, no number
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cli_cases()))]

    #[test]
    fn cli_generate_refuses_unusable_arguments(
        words in prop::collection::vec(cli_word(&["--out", "--jobs", "--verify", "--drop-raw", "1", "2", "tests/data/tiny_sweep.toml"]), 0..6),
        bad in generate_bad(), at in any::<prop::sample::Index>(),
    ) {
        let args = with_bad(words, bad, at);
        cli_case(Command::new(root().join("scripts/generate")).current_dir(root()), &args, 0)?;
    }

    #[test]
    fn cli_report_refuses_unusable_arguments(
        words in prop::collection::vec(cli_word(&["--models", "--n", "--strain", "--repeats", "--scale", "--scale-steps", "--scale-repeats", "--out", "1", "100", "0.001"]), 0..6),
        bad in report_bad(), at in any::<prop::sample::Index>(),
    ) {
        let args = with_bad(words, bad, at);
        cli_case(Command::new(root().join("scripts/report")).current_dir(root()), &args, 0)?;
    }
}

#[cfg(feature = "train")]
proptest! {
    #![proptest_config(ProptestConfig::with_cases(cli_cases()))]

    #[test]
    fn cli_gnn_train_refuses_unusable_arguments(
        command in prop::sample::select(vec!["train", "eval", "calibrate", "bench", "predict"]),
        words in prop::collection::vec(cli_word(&["--data", "--config", "--out", "--init", "--model", "--run", "--split", "--tol", "--runs", "--atoms", "--step", "--pressure", "val", "3"]), 0..6),
        bad in gnn_train_bad(), at in any::<prop::sample::Index>(),
    ) {
        let mut args = vec![command.to_string()];
        args.extend(with_bad(words, bad, at));
        cli_case(&mut Command::new(env!("CARGO_BIN_EXE_gnn-train")), &args, 1)?;
    }
}

/// Sweep files mutated at random (lines dropped, repeated, cut short; keys, values and table
/// headers added; a sweep extending itself or another): each is read by `gnndata.sweep.load`,
/// and is either a valid sweep or refused with a SweepError naming the file, never another
/// exception (tests/python/fuzz_sweep.py; 5 times [`cases`] mutants, the seed printed).
#[test]
fn sweep_reader_refuses_mutated_sweep_files_naming_them() {
    let seed = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos() % 100_000;
    let scratch = dir().join("sweeps");
    let o = Command::new(root().join(".venv/bin/python"))
        .arg(root().join("tests/python/fuzz_sweep.py"))
        .args([scratch.to_str().unwrap(), &(5 * cases()).to_string(), &seed.to_string()])
        .env("PYTHONPATH", root().join("scripts"))
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "seed {seed} (python tests/python/fuzz_sweep.py DIR {} {seed} repeats it):\n{text}", 5 * cases());
    assert!(text.contains(" valid, ") && text.contains(" refused with a message naming the file"), "{text}");
}
