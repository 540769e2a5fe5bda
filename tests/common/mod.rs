//! Helpers for tests that run the real LAMMPS of the pip wheel (`.venv/bin/lmp`, installed by
//! scripts/setup.sh) with the real plugin (`build/plugin/gnnplugin.so`).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The larger of `m` and `x`, NaN if either is NaN: the fold of the tests' largest deviations
/// (`f64::max` returns the other argument for a NaN, so a NaN deviation would pass a bar).
pub fn nan_max(m: f64, x: f64) -> f64 {
    if m.is_nan() || x.is_nan() {
        f64::NAN
    } else {
        m.max(x)
    }
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn lmp() -> PathBuf {
    let p = root().join(".venv/bin/lmp");
    assert!(p.exists(), "{} missing: run scripts/setup.sh first", p.display());
    p
}

pub fn plugin_dir() -> PathBuf {
    let p = root().join("build/plugin");
    assert!(p.join("gnnplugin.so").exists(), "plugin missing in {}: run scripts/setup.sh", p.display());
    p
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join("target/lammps-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub struct LammpsRun {
    pub ok: bool,
    /// Screen output (stdout + stderr).
    pub output: String,
}

/// Runs `lmp -in deck` in `dir` with `-var name value` pairs, the plugin on LAMMPS_PLUGIN_PATH.
pub fn run_lammps(dir: &Path, deck: &Path, vars: &[(&str, &str)]) -> LammpsRun {
    run_lammps_ranks(1, dir, deck, vars)
}

/// The command that runs `deck` in `dir` with `-var` for each of `vars`, on `ranks` MPI ranks
/// (the wheel's mpirun) when `ranks > 1`, with the plugin, one OpenMP thread and GNN_ROOT set.
pub fn lammps_command(ranks: usize, dir: &Path, deck: &Path, vars: &[(&str, &str)]) -> Command {
    let mut cmd = if ranks > 1 {
        let mut c = Command::new(root().join(".venv/bin/mpirun"));
        c.arg("-np").arg(ranks.to_string()).arg(lmp());
        c
    } else {
        Command::new(lmp())
    };
    cmd.current_dir(dir).arg("-in").arg(deck).arg("-log").arg("log.lammps").arg("-nocite");
    for (k, v) in vars {
        cmd.arg("-var").arg(k).arg(v);
    }
    cmd.env("LAMMPS_PLUGIN_PATH", plugin_dir()).env("OMP_NUM_THREADS", "1").env("GNN_ROOT", root());
    cmd
}

/// As [`run_lammps`], on `ranks` MPI ranks (the wheel's mpirun) when `ranks > 1`.
pub fn run_lammps_ranks(ranks: usize, dir: &Path, deck: &Path, vars: &[(&str, &str)]) -> LammpsRun {
    output_of(&mut lammps_command(ranks, dir, deck, vars))
}

/// Runs `cmd`: whether it succeeded, and its stdout followed by its stderr.
pub fn output_of(cmd: &mut Command) -> LammpsRun {
    let out = cmd.output().expect("lmp runs");
    let mut output = String::from_utf8_lossy(&out.stdout).into_owned();
    output.push_str(&String::from_utf8_lossy(&out.stderr));
    LammpsRun { ok: out.status.success(), output }
}

/// Writes `text` as a deck in `dir` and runs it.
pub fn run_deck_text(dir: &Path, text: &str, vars: &[(&str, &str)]) -> LammpsRun {
    let deck = dir.join("in.test");
    std::fs::write(&deck, text).unwrap();
    run_lammps(dir, &deck, vars)
}

/// One frame of a LAMMPS custom dump: column names and rows (sorted by id in our decks).
pub struct Frame {
    pub cols: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Frame {
    pub fn col(&self, name: &str) -> Vec<f64> {
        let k = self.cols.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[k]).collect()
    }
}

/// Largest per-atom relative difference of the vector columns `cols`, relative to each atom's
/// own magnitude (floored at 1e-12 of the largest magnitude, for atoms with no contact).
pub fn max_rel_diff(a: &Frame, b: &Frame, cols: [&str; 3]) -> f64 {
    let ca: Vec<Vec<f64>> = cols.iter().map(|c| a.col(c)).collect();
    let cb: Vec<Vec<f64>> = cols.iter().map(|c| b.col(c)).collect();
    let n = ca[0].len();
    let mag = |k: usize| (ca[0][k].powi(2) + ca[1][k].powi(2) + ca[2][k].powi(2)).sqrt();
    let global = (0..n).map(mag).fold(0.0, nan_max);
    (0..n)
        .map(|k| {
            let d = ((ca[0][k] - cb[0][k]).powi(2) + (ca[1][k] - cb[1][k]).powi(2) + (ca[2][k] - cb[2][k]).powi(2)).sqrt();
            d / mag(k).max(1e-12 * global).max(f64::MIN_POSITIVE)
        })
        .fold(0.0, nan_max)
}

/// Asserts that two dump frames have the same columns and every value equal, naming the first
/// column that differs.
pub fn assert_frames_equal(what: &str, a: &Frame, b: &Frame) {
    assert_eq!(a.cols, b.cols, "{what}: columns");
    assert_eq!(a.rows.len(), b.rows.len(), "{what}: atom count");
    for (c, name) in a.cols.iter().enumerate() {
        let d = a.rows.iter().zip(&b.rows).map(|(x, y)| if x[c] == y[c] { 0.0 } else { (x[c] - y[c]).abs().max(f64::MIN_POSITIVE) }).fold(0.0, nan_max);
        assert!(d == 0.0, "{what}: column {name} differs by {d:e}");
    }
}

/// Reads every frame of a text custom dump, keyed by timestep.
pub fn read_dump(path: &Path) -> BTreeMap<i64, Frame> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = BTreeMap::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].starts_with("ITEM: TIMESTEP") {
            let step: i64 = lines[i + 1].trim().parse().unwrap();
            let n: usize = lines[i + 3].trim().parse().unwrap();
            let cols: Vec<String> = lines[i + 8].split_whitespace().skip(2).map(String::from).collect();
            let rows = lines[i + 9..i + 9 + n]
                .iter()
                .map(|l| l.split_whitespace().map(|x| x.parse::<f64>().unwrap()).collect())
                .collect();
            frames.insert(step, Frame { cols, rows });
            i += 9 + n;
        } else {
            i += 1;
        }
    }
    frames
}

/// Thermo rows (all numeric columns) of a log: (header, rows).
pub fn thermo(output: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut header = Vec::new();
    let mut rows = Vec::new();
    let mut inside = false;
    for line in output.lines() {
        let t = line.trim();
        if t.starts_with("Step ") {
            header = t.split_whitespace().map(String::from).collect();
            inside = true;
            continue;
        }
        if inside {
            let vals: Option<Vec<f64>> = t.split_whitespace().map(|x| x.parse::<f64>().ok()).collect();
            match vals {
                Some(v) if v.len() == header.len() && !v.is_empty() => rows.push(v),
                _ => inside = false,
            }
        }
    }
    (header, rows)
}

/// The LAMMPS `ERROR:` line of an output, if any.
pub fn error_line(output: &str) -> Option<String> {
    output.lines().find(|l| l.starts_with("ERROR")).map(String::from)
}

/// The tiny training data set (tests/data/tiny_sweep.toml) in target/lammps-tests/dataset_train:
/// generated by `scripts/generate` on first use, resumed ("nothing to do") afterwards.
pub fn tiny_training_data() -> PathBuf {
    let out = root().join("target/lammps-tests/dataset_train");
    let o = Command::new(root().join("scripts/generate"))
        .args([root().join("tests/data/tiny_sweep.toml").to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    out
}

/// A training configuration for the tiny data set: 3D Hertz-Mindlin with friction, validation
/// run seed 14, latent 16, depth 2, `message_passing` rounds, and the `[train]` keys `train`
/// (one `key = value` per line).
pub fn tiny_config(message_passing: usize, train: &str) -> String {
    format!(
        "\n[select]\ndim = 3\nmodel = \"hertz_cr\"\nfriction = true\n[split]\nval_seeds = [14]\n[model]\nlatent = 16\ndepth = 2\nmessage_passing = {message_passing}\n[train]\n{}\n",
        train.trim()
    )
}

/// Training settings of the small test model (M = 1).
pub fn tiny_model_config() -> String {
    tiny_config(1, "epochs = 15\nbatch_graphs = 2\nlr = 3e-3\nseed = 3\nthreads = 1")
}

/// A small model trained here (tch, feature `train`) on the tiny data set, in
/// target/lammps-tests/`name`/tiny.gnn.
#[cfg(feature = "train")]
pub fn tiny_model(name: &str) -> PathBuf {
    use lammps_gnn::train::{data::load, fit::train, Config};
    let data = tiny_training_data();
    let text = tiny_model_config();
    let cfg = Config::parse(&text).unwrap();
    let set = load(&data, &cfg.select).unwrap();
    let out = scratch(name).join("tiny.gnn");
    train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
    out
}

/// What a command printed and how it ended, run with a time limit.
pub struct Bounded {
    /// Exit code (None: killed by a signal, or by the time limit).
    pub code: Option<i32>,
    /// stdout + stderr.
    pub output: String,
    /// The time limit was reached (the command and its process group were killed).
    pub timed_out: bool,
}

/// Runs `cmd` (stdin closed) in its own process group; after `limit` the whole group gets
/// SIGKILL and the result says `timed_out`.
pub fn run_bounded(cmd: &mut Command, limit: std::time::Duration) -> Bounded {
    use std::io::Read;
    use std::os::unix::process::CommandExt;
    use std::process::Stdio;
    let mut child = cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).process_group(0).spawn().expect("command starts");
    let (mut so, mut se) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = so.read_to_string(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = se.read_to_string(&mut s);
        s
    });
    let t0 = std::time::Instant::now();
    let mut timed_out = false;
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed() > limit {
            timed_out = true;
            assert!(child.id() > 1, "a process group to kill");
            // the group: the command and everything it started ("--" first: util-linux's kill
            // reads `kill -KILL -PGID` as kill(-1), every process)
            let _ = Command::new("kill").args(["-s", "KILL", "--", &format!("-{}", child.id())]).status();
            break child.wait().unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let output = t_out.join().unwrap() + &t_err.join().unwrap();
    Bounded { code: status.code(), output, timed_out }
}

/// PIDs of the processes whose working folder is inside `dir` (LAMMPS runs in its run's folder).
pub fn processes_working_in(dir: &Path) -> Vec<(u32, String)> {
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let mut v = vec![];
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(cwd) = std::fs::read_link(e.path().join("cwd")) else { continue };
        if cwd.starts_with(&dir) {
            let cmdline = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
            v.push((pid, String::from_utf8_lossy(&cmdline).replace('\0', " ").trim().to_string()));
        }
    }
    v
}

/// The parts of a model with deterministic pseudo-random weights (no training; 3D, units si,
/// frictional) of architecture `arch` in `dtype`, whose stored analytic law (the default
/// fallback) is `analytic`; envelope [-1, 1] on every feature.
pub fn random_weight_parts(arch: lammps_gnn::model::network::Architecture, dtype: &str, analytic: &str) -> lammps_gnn::model::file::ModelParts {
    use lammps_gnn::model::envelope::Envelope;
    use lammps_gnn::model::features::{EDGE_FEATURES_FRICTION, NODE_FEATURES, OUTPUTS_FRICTION};
    use lammps_gnn::model::file::{ModelMeta, ModelParts};
    use lammps_gnn::model::normalization::{Normalizer, OutputScale};
    use ndarray::Array1;
    let mut state = 12345u64;
    let mut rnd = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.8
    };
    let weights = arch
        .weight_shapes()
        .into_iter()
        .map(|(n, s)| {
            let len = s.iter().product();
            let v = if n.ends_with("norm.weight") { vec![1.0; len] } else { (0..len).map(|_| rnd()).collect() };
            (n, s, v)
        })
        .collect();
    let meta = ModelMeta {
        arch,
        dtype: dtype.into(),
        dim: 3,
        units: "si".into(),
        friction: true,
        edge_features: EDGE_FEATURES_FRICTION.iter().map(|s| s.to_string()).collect(),
        node_features: NODE_FEATURES.iter().map(|s| s.to_string()).collect(),
        outputs: OUTPUTS_FRICTION.iter().map(|s| s.to_string()).collect(),
        basis_eps: [1e-3, 1e-3],
        analytic: analytic.into(),
        dt: 1e-6,
        integrator: "velocity Verlet (fix nve/sphere)".into(),
        rollout: None,
        accuracy_floor: None,
        noise: 0.0,
        dataset_manifest_sha256: "0".repeat(64),
        code_version: "test".into(),
        train_config: String::new(),
        metrics: BTreeMap::new(),
        trained_ranges: BTreeMap::new(),
        blend: None,
        kinematic: None,
        output_unit: Default::default(),
        material_inputs: vec![],
        normal_output: Default::default(),
        damping_unit: Default::default(),
    };
    ModelParts {
        meta,
        weights,
        edge_norm: Normalizer { mean: Array1::zeros(6), std: Array1::from_elem(6, 0.01) },
        node_norm: Normalizer { mean: Array1::zeros(2), std: Array1::ones(2) },
        out: OutputScale { shift: Array1::zeros(3), scale: Array1::from_elem(3, 1e-3) },
        envelope: Envelope { min: Array1::from_elem(6, -1.0), max: Array1::from_elem(6, 1.0) },
    }
}

/// A model file of [`random_weight_parts`] (per-contact, latent 8, depth 2, f64): its forces are
/// arbitrary but of the analytic forces' magnitude, so that some contacts take them and others
/// fall back.
pub fn random_weight_model(path: &Path, analytic: &str) -> PathBuf {
    use lammps_gnn::model::network::Architecture;
    let arch = Architecture { latent: 8, depth: 2, message_passing: 0, edge_in: 6, node_in: 2, out: 3 };
    let parts = random_weight_parts(arch, "f64", analytic);
    lammps_gnn::model::file::save_model(path, &parts).unwrap();
    path.to_path_buf()
}

/// The rows of a whitespace-separated numeric table (a deck's `.series` or `.gnnstats` file),
/// comment and blank lines skipped.
pub fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// The two spheres of the sheared-contact tests (`tests/coulomb_slip.rs`,
/// `tests/material_inputs.rs`) for [`two_sphere_call`].
pub mod sheared_pair {
    /// Radius [m].
    pub const R: f64 = 0.5e-3;
    /// Mass of a sphere of radius R at 2500 kg/m^3 (the training material) [kg].
    pub const MASS: f64 = 1.308996938995747e-6;
    /// Timestep [s]: the default sweep's runs' (the coverage runs' is 3.39e-6).
    pub const DT: f64 = 3.46159330208942e-6;
    /// Overlap [m]: delta / R_eff = 0.02.
    pub const DELTA: f64 = 5e-6;
}

/// One force call of `style`, as pair gnn makes it in LAMMPS (one rank, newton on), on two
/// spheres of type 1, radius `r` [length] and mass `mass` each: i at the origin at rest, j at
/// `xj` moving at `vj`, timestep `dt` (`first`: the setup call, no history update). Returns the
/// forces and the torques on i and j and the call's statistics.
pub fn two_sphere_call(style: &mut lammps_gnn::pair::style::PairStyle, xj: [f64; 3], vj: [f64; 3], r: f64, mass: f64, dt: f64, first: bool) -> ([[f64; 3]; 2], [[f64; 3]; 2], lammps_gnn::pair::LearnedStats) {
    use lammps_gnn::pair::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings};
    let x = vec![[0.0; 3], xj];
    let v = vec![[0.0; 3], vj];
    let omega = vec![[0.0; 3]; 2];
    let (radius, rmass, type_, tag, mask) = (vec![r; 2], vec![mass; 2], vec![1; 2], vec![1, 2], vec![0; 2]);
    let neigh_i = [1i32];
    let (ilist, numneigh) = ([0i32, 1], [1i32, 0]);
    let firstneigh: [*const i32; 2] = [neigh_i.as_ptr(), neigh_i.as_ptr()];
    let atoms = AtomArrays { nlocal: 2, x: &x, v: &v, omega: &omega, radius: &radius, rmass: &rmass, type_: &type_, tag: &tag, mask: &mask, freeze_groupbit: 0, mass_rigid: None, temperature: None };
    let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
    let step = StepSettings { dt, history_update: !first, newton_pair: true, special_lj: [1.0; 4], vflag_global: false, vflag_atom: false };
    let (mut f, mut torque, mut virial) = (vec![[0.0; 3]; 2], vec![[0.0; 3]; 2], [0.0; 6]);
    let mut out = StepOutputs { f: &mut f, torque: &mut torque, virial: &mut virial, vatom: None, heatflow: None };
    // SAFETY: firstneigh points to numneigh[i] valid indices below nlocal for each list entry.
    let res = unsafe { style.compute(&ForceCall { atoms, list, step }, 1, &mut out, None) }.unwrap();
    ([f[0], f[1]], [torque[0], torque[1]], res.stats)
}
