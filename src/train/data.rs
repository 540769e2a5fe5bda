//! A data set made into contact graphs, split by whole runs.

use super::config::{NormalOutputChoice, OutputUnitChoice, Select};
use crate::contact::vec3::Vec3;
use crate::contact::ContactModel;
use crate::dataset::graph::{snapshot_graph, LabelledGraph};
use crate::dataset::kinematic::kinematic_sample;
use crate::dataset::window::{recorded_accelerations, Window};
use crate::dataset::RunData;
use crate::model::features::{material_values, NormalOutput, OutputUnit};
use std::path::Path;

/// The graphs of one run and what identifies it.
pub struct RunGraphs {
    pub name: String,
    pub seed: i64,
    pub graphs: Vec<LabelledGraph>,
    /// The run's analytic model (its normal model gives the force scale).
    pub model: ContactModel,
    /// The dense window of consecutive steps and its recorded accelerations [W-2][N], if any.
    pub window: Option<(Window, Vec<Vec<Vec3>>)>,
    /// With `select.stride` > 1: one coarse window per strided trajectory (see
    /// `Window::coarse_from_run`) and its second differences of positions.
    pub coarse: Vec<(Window, Vec<Vec<Vec3>>)>,
    /// The run's sweep parameters (scripts/gnndata/sweep.py: E, nu, e, mu, rmin, rmax, ...).
    pub params: serde_json::Value,
    /// The values of `select.material_inputs` for the run's law (the last edge features of
    /// every graph of the run).
    pub material: Vec<f64>,
}

/// The selected runs of a data set and what they share.
pub struct DataSet {
    pub runs: Vec<RunGraphs>,
    pub dim: usize,
    pub dt: f64,
    /// pair_coeff arguments of the runs' analytic model (identical across the selected runs).
    pub analytic: String,
    pub manifest_sha256: String,
    /// The output unit of `select.output_unit` for these runs (the graphs' frames carry its
    /// output scales).
    pub output_unit: OutputUnit,
    /// The normal output of `select.normal_output` for these runs (with the elastic load
    /// exponent of their normal model).
    pub normal_output: NormalOutput,
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

pub use crate::contact::model::analytic_model;

/// A run file to read and, from a data set, what its manifest records of it: (bytes, sha256).
struct RunFile {
    name: String,
    path: std::path::PathBuf,
    recorded: Option<(u64, String)>,
}

/// The kinematic samples of every snapshot after the first, `copies` noise realisations each
/// (one without noise).
fn kinematic_graphs(run: &RunData, k: &super::config::KinematicCfg, seed: i64) -> crate::Result<Vec<LabelledGraph>> {
    let copies = if k.position_noise > 0.0 { k.copies } else { 1 };
    let input = k.input();
    let mut out = vec![];
    for s in 1..run.snapshots() {
        for c in 0..copies {
            let sd = (seed as u64).wrapping_mul(1_000_003) ^ ((s as u64) << 20) ^ c as u64;
            out.push(kinematic_sample(run, s, &input, sd)?.labelled);
        }
    }
    Ok(out)
}

/// Loads the runs of `dir` (a `scripts/generate` output) that match `select`. Every run file is
/// checked against the size and sha256 that the manifest records for it before it is read.
pub fn load(dir: &Path, select: &Select) -> Result<DataSet, String> {
    let man_path = dir.join("manifest.json");
    let man_bytes = std::fs::read(&man_path).map_err(|e| format!("{}: {e}", man_path.display()))?;
    let manifest: serde_json::Value = serde_json::from_slice(&man_bytes).map_err(|e| format!("{}: not a readable manifest: {e}", man_path.display()))?;
    let runs = manifest["runs"].as_object().ok_or_else(|| format!("{}: no table of runs", man_path.display()))?;
    let files = runs.iter().map(|(n, rec)| manifest_run_file(dir, n, rec)).collect::<Result<Vec<_>, _>>()?;
    let what = dir.display().to_string();
    load_files(&files, select, &what, sha256_hex(&man_bytes))
}

/// The run file of run `name` of the data set in `dir`, with the size and sha256 that its
/// manifest record `rec` gives it.
fn manifest_run_file(dir: &Path, name: &str, rec: &serde_json::Value) -> Result<RunFile, String> {
    let rel = format!("runs/{name}/run.safetensors");
    let f = &rec["files"][&rel];
    match (f["bytes"].as_u64(), f["sha256"].as_str()) {
        (Some(b), Some(h)) => Ok(RunFile { name: name.to_string(), path: dir.join(&rel), recorded: Some((b, h.to_string())) }),
        _ => Err(format!("run {name}: {} records no size and sha256 of {rel}", dir.join("manifest.json").display())),
    }
}

/// One run of the data set in `dir` (`rec`: its record in the manifest), read and checked
/// against that record; None when it does not match `select`.
pub fn load_one(dir: &Path, name: &str, rec: &serde_json::Value, select: &Select) -> Result<Option<RunData>, String> {
    let run = read_run(&manifest_run_file(dir, name, rec)?)?;
    let p = &run.meta.params;
    Ok((run.meta.dim == select.dim && p["model"] == select.model.as_str() && run.meta.friction == select.friction).then_some(run))
}

/// Refuses a training set whose runs do not vary one of `select.material_inputs`: a constant
/// feature, whose effect the network cannot learn (evaluation on one run is fine).
pub fn check_material_inputs_vary(data: &DataSet, select: &Select) -> Result<(), String> {
    for (k, input) in select.material_inputs().into_iter().enumerate() {
        let v0 = data.runs[0].material[k];
        if data.runs.iter().all(|r| r.material[k] == v0) {
            return Err(format!(
                "select.material_inputs has \"{}\", but every selected run has the same {} ({}): the network cannot learn its effect (a sweep that varies it, or no such input)",
                input.coefficient(),
                input.coefficient(),
                data.runs[0].params[input.coefficient()]
            ));
        }
    }
    Ok(())
}

/// Loads one run file (for example a converted run of `scripts/report`) as a data set of one run.
pub fn load_run(path: &Path, select: &Select) -> Result<DataSet, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    load_files(&[RunFile { name: path.display().to_string(), path: path.to_path_buf(), recorded: None }], select, &path.display().to_string(), sha256_hex(&bytes))
}

/// Reads a run file, checked against what the manifest records of it.
fn read_run(f: &RunFile) -> Result<RunData, String> {
    let bytes = std::fs::read(&f.path).map_err(|e| format!("run {}: {}: cannot read: {e}", f.name, f.path.display()))?;
    if let Some((size, sha)) = &f.recorded {
        let got = sha256_hex(&bytes);
        if bytes.len() as u64 != *size || got != *sha {
            return Err(format!(
                "run {}: {} does not match the data set's manifest ({} bytes, sha256 {got}; recorded {size} bytes, sha256 {sha}): \
                 the file changed after it was made (scripts/generate --verify lists the changed files; a rerun of scripts/generate makes the run again)",
                f.name,
                f.path.display(),
                bytes.len()
            ));
        }
    }
    RunData::from_bytes(&f.path, &bytes).map_err(|e| format!("run {}: {e}", f.name))
}

/// Records `value` of run `name` in `slot`, the value of the runs before it, or refuses a run
/// whose value differs: a `what` model (its elastic load exponent in the value) cannot serve both.
fn same_as_other_runs<T: PartialEq + std::fmt::Debug>(slot: &mut Option<T>, value: T, name: &str, what: &str) -> Result<(), String> {
    match slot {
        Some(u) if *u != value => Err(format!("run {name}: its normal model's elastic load exponent differs from the other runs' ({value:?} against {u:?}): one {what} model cannot serve both")),
        _ => {
            *slot = Some(value);
            Ok(())
        }
    }
}

fn load_files(files: &[RunFile], select: &Select, what: &str, manifest_sha256: String) -> Result<DataSet, String> {
    let (mut runs, mut analytic, mut dt) = (Vec::new(), None::<String>, None);
    let mut unit = None::<OutputUnit>;
    let mut normal = None::<NormalOutput>;
    // the edge feature that is the frames' damping unit: the same for every run
    let damping = select.damping_unit.column(select.friction, &select.material_inputs()).map_err(|e| format!("select.{e}"))?;
    for f in files {
        let name = f.name.clone();
        let run = read_run(f)?;
        let p = &run.meta.params;
        if run.meta.dim != select.dim || p["model"] != select.model.as_str() || run.meta.friction != select.friction {
            continue;
        }
        if select.friction && !run.meta.history {
            return Err(format!("run {name}: frictional but without recorded history"));
        }
        let (args, model) = analytic_model(&run.meta.pair_coeff).map_err(|e| format!("run {name}: {e}"))?;
        // the stiffness may differ between runs: every run's own model gives its force scale
        let fs = |r: f64| model.normal.force_scale(r);
        let run_unit = match select.output_unit {
            OutputUnitChoice::ForceScale => OutputUnit::ForceScale,
            OutputUnitChoice::ContactLoad => match model.normal.elastic_load_exponent() {
                Some(exponent) => OutputUnit::ContactLoad { exponent },
                None => return Err(format!("run {name}: select.output_unit = \"contact_load\" needs a normal model whose force vanishes at zero overlap (hooke, hertz, hertz/material), not {}", run.meta.pair_coeff)),
            },
            OutputUnitChoice::TangentialLoad => match model.normal.elastic_load_exponent() {
                Some(exponent) => OutputUnit::TangentialLoad { exponent },
                None => return Err(format!("run {name}: select.output_unit = \"tangential_load\" needs a normal model whose force vanishes at zero overlap (hooke, hertz, hertz/material), not {}", run.meta.pair_coeff)),
            },
        };
        same_as_other_runs(&mut unit, run_unit, &name, "contact_load")?;
        let run_normal = match select.normal_output {
            NormalOutputChoice::Total => NormalOutput::Total,
            choice => match model.normal.elastic_load_exponent() {
                Some(exponent) if !model.limit_damping && choice == NormalOutputChoice::Dissipative => NormalOutput::Dissipative { exponent },
                Some(exponent) if !model.limit_damping => NormalOutput::DissipativeLoad { exponent },
                _ => return Err(format!("run {name}: select.normal_output = \"{}\" needs a normal model whose force vanishes at zero overlap (hooke, hertz, hertz/material) and no limit_damping, not {}", choice.name(), run.meta.pair_coeff)),
            },
        };
        same_as_other_runs(&mut normal, run_normal, &name, "dissipative")?;
        let material = material_values(&select.material_inputs(), &model).map_err(|e| format!("run {name}: select.material_inputs: {e} ({})", run.meta.pair_coeff))?;
        let graphs = match &select.kinematic {
            None => (0..run.snapshots()).map(|s| snapshot_graph(&run, s, select.friction, &fs, run_unit, &material, damping)).collect::<crate::Result<Vec<_>>>().map_err(|e| e.to_string())?,
            Some(k) => kinematic_graphs(&run, k, p["seed"].as_i64().unwrap_or(0)).map_err(|e| format!("run {name}: {e}"))?,
        };
        if analytic.is_none() {
            analytic = Some(args);
            dt = Some(run.meta.dt);
        }
        let window = if run.has("win/pos") && select.kinematic.is_none() {
            let w = Window::from_run(&run, &model).map_err(|e| format!("run {name}: {e}"))?;
            Some((w, recorded_accelerations(&run).map_err(|e| format!("run {name}: {e}"))?))
        } else {
            None
        };
        let coarse = if select.stride > 1 {
            Window::coarse_from_run(&run, &model, select.stride).map_err(|e| format!("run {name}: {e}"))?.into_iter().map(|w| {
                let a = w.accelerations();
                (w, a)
            }).collect()
        } else {
            vec![]
        };
        runs.push(RunGraphs { name, seed: p["seed"].as_i64().unwrap_or(-1), graphs, model, window, coarse, params: p.clone(), material });
    }
    if runs.is_empty() {
        return Err(format!("no run in {what} matches dim {} model {} friction {}", select.dim, select.model, select.friction));
    }

    Ok(DataSet { runs, dim: select.dim, dt: dt.unwrap(), analytic: analytic.unwrap(), manifest_sha256, output_unit: unit.unwrap_or_default(), normal_output: normal.unwrap_or_default() })
}
