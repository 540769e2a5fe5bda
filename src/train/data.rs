//! A data set made into contact graphs, split by whole runs.

use super::config::Select;
use crate::contact::vec3::Vec3;
use crate::contact::ContactModel;
use crate::dataset::graph::{snapshot_graph, LabelledGraph};
use crate::dataset::window::{recorded_accelerations, Window};
use crate::dataset::RunData;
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
}

/// The selected runs of a data set and what they share.
pub struct DataSet {
    pub runs: Vec<RunGraphs>,
    pub dim: usize,
    pub dt: f64,
    /// pair_coeff arguments of the runs' analytic model (identical across the selected runs).
    pub analytic: String,
    pub manifest_sha256: String,
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

pub use crate::contact::model::analytic_model;

/// Loads the runs of `dir` (a `scripts/generate` output) that match `select`.
pub fn load(dir: &Path, select: &Select) -> Result<DataSet, String> {
    let man_bytes = std::fs::read(dir.join("manifest.json")).map_err(|e| format!("{}: {e}", dir.join("manifest.json").display()))?;
    let manifest: serde_json::Value = serde_json::from_slice(&man_bytes).map_err(|e| format!("manifest.json: {e}"))?;
    let names: Vec<String> = manifest["runs"].as_object().ok_or("manifest.json has no runs")?.keys().cloned().collect();
    let files: Vec<(String, std::path::PathBuf)> = names.into_iter().map(|n| (n.clone(), dir.join("runs").join(&n).join("run.safetensors"))).collect();
    let what = dir.display().to_string();
    load_files(&files, select, &what, sha256_hex(&man_bytes))
}

/// Loads one run file (for example a converted run of `scripts/report`) as a data set of one run.
pub fn load_run(path: &Path, select: &Select) -> Result<DataSet, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    load_files(&[(path.display().to_string(), path.to_path_buf())], select, &path.display().to_string(), sha256_hex(&bytes))
}

fn load_files(files: &[(String, std::path::PathBuf)], select: &Select, what: &str, manifest_sha256: String) -> Result<DataSet, String> {
    let (mut runs, mut analytic, mut dt) = (Vec::new(), None::<String>, None);
    for (name, path) in files {
        let name = name.clone();
        let run = RunData::open(path).map_err(|e| e.to_string())?;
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
        let graphs = (0..run.snapshots()).map(|s| snapshot_graph(&run, s, select.friction, &fs)).collect::<crate::Result<Vec<_>>>().map_err(|e| e.to_string())?;
        if analytic.is_none() {
            analytic = Some(args);
            dt = Some(run.meta.dt);
        }
        let window = if run.has("win/pos") {
            let w = Window::from_run(&run, &model).map_err(|e| format!("run {name}: {e}"))?;
            Some((w, recorded_accelerations(&run).map_err(|e| format!("run {name}: {e}"))?))
        } else {
            None
        };
        runs.push(RunGraphs { name, seed: p["seed"].as_i64().unwrap_or(-1), graphs, model, window });
    }
    if runs.is_empty() {
        return Err(format!("no run in {what} matches dim {} model {} friction {}", select.dim, select.model, select.friction));
    }
    Ok(DataSet { runs, dim: select.dim, dt: dt.unwrap(), analytic: analytic.unwrap(), manifest_sha256 })
}
