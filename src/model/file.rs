//! The model file: safetensors weights plus everything inference needs (architecture, feature
//! lists, normalisation, trust envelope, units, dimension, the analytic model of the data,
//! timestep, what pair gnn's trust checks read (the accuracy floor, the timesteps of rollout
//! training) and provenance) in its metadata, as typed fields. A file that is missing,
//! truncated, corrupt (the weights' sha256 is stored and checked), of another format or of
//! another format version, or whose feature and output names are not those of this build
//! (`features.rs`, in order), is refused with a message saying which.

use super::envelope::Envelope;
use super::features::{model_edge_feature_names, model_output_names, DampingUnit, MaterialInput, NormalOutput, OutputUnit, EDGE_DELTA_OVER_R, NODE_FEATURES};
use super::network::{Architecture, Network, Real};
use super::normalization::{Normalizer, OutputScale};
use crate::error::{file_err, Result};
use ndarray::Array1;
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

pub const MODEL_FORMAT: &str = "lammps-gnn-model";
/// Version 2: the accuracy floor and the rollout timesteps are typed fields
/// ([`AccuracyFloor`], [`RolloutTraining`]); version 1 kept them in the free-form `metrics`.
pub const MODEL_FORMAT_VERSION: &str = "2";

/// The accuracy floor of a model (`crate::eval::accuracy`): pair gnn sends contacts with
/// delta/R_eff below it to the analytic model (pair_style keyword `load_floor`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct AccuracyFloor {
    /// The floor of delta/R_eff (dimensionless); f64::MAX when no contact is accurate enough.
    pub delta_over_r_min: f64,
    /// The tolerance it was measured with: above the floor, 90% of the contacts of every bin
    /// have a force error of at most this fraction of their force.
    pub p90_rel_error: f64,
    /// Fraction of the validation contacts below the floor.
    pub val_below_fraction: f64,
}

/// The bands over which pair gnn blends a contact's learned force into the analytic one
/// (`crate::pair::learned`), so that the force is a continuous function of the state where a
/// contact leaves what the model is trusted on: the weight of the learned force is 1 well inside,
/// 0 outside, and a smoothstep in between. Files without it get [`BlendBands::default`]; the
/// pair_style keywords `blend` and `blend_floor` override it (0: the hard switch).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct BlendBands {
    /// Width of the envelope band, as a fraction of each feature's range, inwards from the
    /// envelope widened by the `margin` keyword: the weight is 0 at that widened edge and 1 this
    /// far inside it.
    pub envelope: f64,
    /// Width of the floor band, as a fraction of the accuracy floor: the weight is 0 at the floor
    /// of delta/R_eff and 1 at floor (1 + this).
    pub floor: f64,
}

impl Default for BlendBands {
    fn default() -> Self {
        BlendBands { envelope: 0.05, floor: 0.25 }
    }
}

/// How a model trained with the rollout (multi-step) loss was trained: pair gnn refuses a run
/// whose timestep is outside [`dt_min`, `dt_max`].
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct RolloutTraining {
    /// Rollout steps K of the loss.
    pub steps: usize,
    /// RMS recorded acceleration of the training windows [length/time^2].
    pub sigma_a: f64,
    /// Smallest and largest timestep of the training windows [time].
    pub dt_min: f64,
    pub dt_max: f64,
    /// Coarse stride s: the model steps s timesteps of its training runs at once (dt_min and
    /// dt_max are then s times theirs); 1 for a model of the runs' own timestep.
    #[serde(default = "one")]
    pub stride: usize,
}

/// What a kinematic model (contact forces from snapshots, `gnn-train predict`;
/// `crate::snapshot`) was trained on. pair gnn refuses such a model: it is not a contact law.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct KinematicInput {
    /// Standard deviation of the Gaussian noise added to every position component in training,
    /// as a fraction of the particle's radius (0: exact positions).
    pub position_noise: f64,
    /// Gap tolerance of the contact network `predict` detects, as a fraction of a pair's mean
    /// radius (`crate::snapshot::network`).
    pub gap_tolerance: f64,
    /// Whether the (noisy) gap is an edge feature (never with exact positions, where it is the
    /// overlap).
    pub gap_feature: bool,
}

fn one() -> usize {
    1
}

/// What the model is and where it came from (stored as JSON in the file's metadata).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ModelMeta {
    pub arch: Architecture,
    /// "f32" or "f64": the element type of weights and of inference.
    pub dtype: String,
    /// 2 or 3.
    pub dim: usize,
    /// LAMMPS units style of the training data.
    pub units: String,
    /// Whether the model predicts tangential forces (uses the contact history).
    pub friction: bool,
    pub edge_features: Vec<String>,
    pub node_features: Vec<String>,
    pub outputs: Vec<String>,
    /// eps_xi, eps_v of the tangential basis (see `features.rs`).
    pub basis_eps: [f64; 2],
    /// pair_coeff arguments of the analytic model the data came from (the default fallback).
    pub analytic: String,
    /// Timestep of the training data [s] and the integrator of the runs.
    pub dt: f64,
    pub integrator: String,
    /// The rollout (multi-step) loss, if one was used: then the deck's timestep must lie in
    /// its range.
    pub rollout: Option<RolloutTraining>,
    /// The accuracy floor, once measured (at the end of training or by `gnn-train calibrate`).
    pub accuracy_floor: Option<AccuracyFloor>,
    /// Input noise (standard deviations of the normalised features) used in training.
    pub noise: f64,
    /// sha256 of the data set manifest, code version, training configuration and figures.
    pub dataset_manifest_sha256: String,
    pub code_version: String,
    pub train_config: String,
    /// Figures for people (losses, test and validation errors, timings); nothing in pair gnn
    /// reads them.
    pub metrics: BTreeMap<String, f64>,
    /// The [min, max] of the training runs' material and scene parameters (E [Pa], nu, e, mu,
    /// rmin, rmax [m], density [kg/m^3], rate [1/s], strain, pE) and of delta/R over the
    /// training contacts; empty in files written before it was recorded.
    #[serde(default)]
    pub trained_ranges: BTreeMap<String, [f64; 2]>,
    /// The blend bands of the trust checks; None in files written before they were recorded
    /// (pair gnn then takes [`BlendBands::default`]).
    #[serde(default)]
    pub blend: Option<BlendBands>,
    /// Some for a kinematic model (forces from snapshots, not a contact law); None for a
    /// contact model of pair gnn.
    #[serde(default)]
    pub kinematic: Option<KinematicInput>,
    /// The force of an output of 1 (`features::OutputUnit`); F_s in files written before it was
    /// recorded.
    #[serde(default)]
    pub output_unit: OutputUnit,
    /// The law's coefficients the network takes as edge features after the geometric ones
    /// (`features::MaterialInput`), in order; none in files written before they existed.
    #[serde(default)]
    pub material_inputs: Vec<MaterialInput>,
    /// How the outputs give the normal force (`features::NormalOutput`); the network's first
    /// output in files written before it was recorded.
    #[serde(default)]
    pub normal_output: NormalOutput,
    /// The unit of a dissipative normal output's damping coefficient (`features::DampingUnit`;
    /// 1 in files written before it was recorded).
    #[serde(default)]
    pub damping_unit: DampingUnit,
}

impl ModelMeta {
    /// The coarse stride: how many timesteps of its training runs one step of the model
    /// spans (1: a model of the runs' own timestep).
    pub fn stride(&self) -> usize {
        self.rollout.map_or(1, |r| r.stride)
    }

    /// Whether the model is a coarse-step model (stride > 1).
    pub fn is_coarse(&self) -> bool {
        self.stride() > 1
    }

    /// The edge feature whose raw value is a contact's damping unit u (`features::DampingUnit`),
    /// or None for u = 1 (checked when the file is read).
    pub fn damping_column(&self) -> Option<usize> {
        self.damping_unit.column(self.friction, &self.material_inputs).unwrap_or(None)
    }
}

/// Weights of either element type.
pub enum Weights {
    F32(Network<f32>),
    F64(Network<f64>),
}

/// A loaded model.
pub struct Model {
    pub meta: ModelMeta,
    pub net: Weights,
    pub edge_norm: Normalizer,
    pub node_norm: Normalizer,
    pub out: OutputScale,
    pub envelope: Envelope,
}

/// The numbers a trainer hands over to be saved.
pub struct ModelParts {
    pub meta: ModelMeta,
    /// Weight name, shape and values (in `meta.dtype`, given here as f64).
    pub weights: Vec<(String, Vec<usize>, Vec<f64>)>,
    pub edge_norm: Normalizer,
    pub node_norm: Normalizer,
    pub out: OutputScale,
    pub envelope: Envelope,
}

fn aux_tensors(p: &ModelParts) -> Vec<(String, Vec<f64>)> {
    vec![
        ("norm/edge_mean".into(), p.edge_norm.mean.to_vec()),
        ("norm/edge_std".into(), p.edge_norm.std.to_vec()),
        ("norm/node_mean".into(), p.node_norm.mean.to_vec()),
        ("norm/node_std".into(), p.node_norm.std.to_vec()),
        ("out/shift".into(), p.out.shift.to_vec()),
        ("out/scale".into(), p.out.scale.to_vec()),
        ("envelope/min".into(), p.envelope.min.to_vec()),
        ("envelope/max".into(), p.envelope.max.to_vec()),
    ]
}

/// sha256 of the metadata JSON and of every tensor (name, dtype, shape, bytes): a file whose
/// weights, statistics or metadata were altered is refused.
fn digest(meta_json: &str, entries: &BTreeMap<String, (Dtype, Vec<usize>, Vec<u8>)>) -> String {
    let mut h = Sha256::new();
    h.update(meta_json.as_bytes());
    for (name, (dt, shape, bytes)) in entries {
        h.update(name.as_bytes());
        h.update(format!("{dt:?}{shape:?}").as_bytes());
        h.update(bytes);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Serialises `views` and `meta` and writes them to `path` atomically
/// (`crate::atomic_write`: `path.partial` with the mode of any new file, so others can read a
/// model as they read any file, where safetensors's own writer makes a 0600 temporary file;
/// synced, then renamed over `path`): never a half-written model.
fn write_atomic(path: &Path, views: Vec<(String, TensorView)>, meta: HashMap<String, String>) -> Result<()> {
    let bytes = match safetensors::serialize(views, Some(meta)) {
        Ok(b) => b,
        Err(e) => return file_err(path, format!("cannot write: {e}")),
    };
    crate::atomic_write::write_atomic(path, &bytes).or_else(|m| file_err(path, m))
}

/// Writes a model file (atomically, see [`write_atomic`]).
pub fn save_model(path: &Path, parts: &ModelParts) -> Result<()> {
    let mut entries: BTreeMap<String, (Dtype, Vec<usize>, Vec<u8>)> = BTreeMap::new();
    let f32w = parts.meta.dtype == "f32";
    for (name, shape, vals) in &parts.weights {
        let bytes: Vec<u8> = if f32w {
            vals.iter().flat_map(|&v| (v as f32).to_le_bytes()).collect()
        } else {
            vals.iter().flat_map(|&v| v.to_le_bytes()).collect()
        };
        entries.insert(name.clone(), (if f32w { Dtype::F32 } else { Dtype::F64 }, shape.clone(), bytes));
    }
    for (name, vals) in aux_tensors(parts) {
        let n = vals.len();
        entries.insert(name, (Dtype::F64, vec![n], vals.iter().flat_map(|v| v.to_le_bytes()).collect()));
    }
    let mut meta = HashMap::new();
    meta.insert("format".to_string(), MODEL_FORMAT.to_string());
    meta.insert("format_version".to_string(), MODEL_FORMAT_VERSION.to_string());
    let meta_json = serde_json::to_string(&parts.meta).expect("serialisable");
    meta.insert("weights_sha256".to_string(), digest(&meta_json, &entries));
    meta.insert("meta".to_string(), meta_json);
    let views: Vec<(String, TensorView)> = entries
        .iter()
        .map(|(k, (dt, shape, bytes))| (k.clone(), TensorView::new(*dt, shape.clone(), bytes).expect("consistent tensor")))
        .collect();
    write_atomic(path, views, meta)
}

fn values<T: Real>(dt: Dtype, bytes: &[u8]) -> Option<Vec<T>> {
    match dt {
        Dtype::F32 => Some(bytes.chunks_exact(4).map(|c| T::from(f32::from_le_bytes(c.try_into().expect("4 bytes"))).unwrap()).collect()),
        Dtype::F64 => Some(bytes.chunks_exact(8).map(|c| T::from(f64::from_le_bytes(c.try_into().expect("8 bytes"))).unwrap()).collect()),
        _ => None,
    }
}

impl Model {
    /// Reads and checks a model file.
    pub fn load(path: &Path) -> Result<Model> {
        let bytes = match std::fs::read(path) {
            Ok(b) if b.is_empty() => return file_err(path, "model file is empty"),
            Ok(b) => b,
            Err(e) => return file_err(path, format!("cannot read model file: {e}")),
        };
        let st = match SafeTensors::deserialize(&bytes) {
            Ok(s) => s,
            Err(e) => return file_err(path, format!("not a valid model file (truncated or corrupt safetensors: {e})")),
        };
        let md: HashMap<String, String> = match SafeTensors::read_metadata(&bytes) {
            Ok((_, m)) => m.metadata().clone().unwrap_or_default(),
            Err(e) => return file_err(path, format!("not a valid model file (metadata: {e})")),
        };
        match md.get("format").map(String::as_str) {
            Some(MODEL_FORMAT) => {}
            Some(f) => return file_err(path, format!("file format '{f}' is not a {MODEL_FORMAT} file")),
            None => return file_err(path, format!("no 'format' entry: not a {MODEL_FORMAT} file")),
        }
        match md.get("format_version").map(String::as_str) {
            Some(MODEL_FORMAT_VERSION) => {}
            Some("1") => {
                return file_err(
                    path,
                    format!(
                        "model format version 1 is not supported (this build reads {MODEL_FORMAT_VERSION}, which stores the accuracy floor \
                         and the rollout timesteps as typed fields): retrain the model with this build's gnn-train"
                    ),
                )
            }
            v => return file_err(path, format!("model format version {} is not supported (this build reads {MODEL_FORMAT_VERSION})", v.unwrap_or("none"))),
        }
        let meta: ModelMeta = match md.get("meta").map(|m| serde_json::from_str(m)) {
            Some(Ok(m)) => m,
            Some(Err(e)) => return file_err(path, format!("model metadata unreadable: {e}")),
            None => return file_err(path, "model metadata missing"),
        };
        let mut entries = BTreeMap::new();
        for (name, view) in st.tensors() {
            entries.insert(name, (view.dtype(), view.shape().to_vec(), view.data().to_vec()));
        }
        if md.get("weights_sha256") != Some(&digest(md.get("meta").map_or("", String::as_str), &entries)) {
            return file_err(path, "weights or metadata do not match their stored sha256: the file is corrupt");
        }
        if meta.dim != 2 && meta.dim != 3 {
            return file_err(path, format!("model dimension {} is not 2 or 3", meta.dim));
        }
        let aux = |name: &str, n: usize| -> Result<Array1<f64>> {
            match entries.get(name) {
                Some((Dtype::F64, shape, b)) if shape == &[n] => {
                    let v: Vec<f64> = values(Dtype::F64, b).expect("f64");
                    if v.iter().any(|x| !x.is_finite()) {
                        return file_err(path, format!("tensor {name} holds non-finite values"));
                    }
                    Ok(Array1::from_vec(v))
                }
                _ => file_err(path, format!("tensor {name} missing or not float64 of length {n}")),
            }
        };
        let (ne, nn, no) = (meta.arch.edge_in, meta.arch.node_in, meta.arch.out);
        if meta.edge_features.len() != ne || meta.node_features.len() != nn || meta.outputs.len() != no {
            return file_err(path, "feature lists do not match the architecture");
        }
        match &meta.kinematic {
            None => {
                let mut seen = meta.material_inputs.clone();
                seen.sort();
                seen.dedup();
                if seen.len() != meta.material_inputs.len() {
                    return file_err(path, format!("material inputs {:?} name a coefficient twice", meta.material_inputs));
                }
                check_names(path, "edge features", &meta.edge_features, &model_edge_feature_names(meta.friction, &meta.material_inputs))?;
                check_names(path, "node features", &meta.node_features, &NODE_FEATURES)?;
                if let OutputUnit::ContactLoad { exponent } | OutputUnit::TangentialLoad { exponent } = meta.output_unit {
                    if !(exponent > 0.0 && exponent <= 3.0) {
                        let name = if let OutputUnit::ContactLoad { .. } = meta.output_unit { "contact_load" } else { "tangential_load" };
                        return file_err(path, format!("output unit {name} with exponent {exponent}: it must lie in (0, 3]"));
                    }
                }
                if let Some(exponent) = meta.normal_output.exponent() {
                    if !(exponent > 0.0 && exponent <= 3.0) {
                        let name = if let NormalOutput::Dissipative { .. } = meta.normal_output { "dissipative" } else { "dissipative_load" };
                        return file_err(path, format!("normal output {name} with exponent {exponent}: it must lie in (0, 3]"));
                    }
                    if let OutputUnit::ContactLoad { .. } = meta.output_unit {
                        return file_err(path, "a dissipative normal output needs the output unit force_scale or tangential_load (the contact load depends on v_n)");
                    }
                    // the network must not read v_n/v_s: its edge encoder's first layer has
                    // zero weights on that feature (the column after delta_over_r)
                    let (h, col) = (meta.arch.latent, EDGE_DELTA_OVER_R + 1);
                    let zero = match entries.get("edge_enc.0.weight") {
                        Some((dt, shape, b)) if shape == &[h, ne] => match *dt {
                            Dtype::F32 => values::<f32>(*dt, b).map(|v| (0..h).all(|r| v[r * ne + col] == 0.0)),
                            Dtype::F64 => values::<f64>(*dt, b).map(|v| (0..h).all(|r| v[r * ne + col] == 0.0)),
                            _ => None,
                        },
                        _ => None,
                    };
                    if zero == Some(false) {
                        return file_err(path, format!("a dissipative normal output needs a network blind to {}: edge_enc.0.weight has non-zero weights on it", meta.edge_features[col]));
                    }
                }
                if meta.damping_unit != DampingUnit::One {
                    if !meta.normal_output.is_dissipative() {
                        return file_err(path, format!("damping unit {} without a dissipative normal output (it is the unit of the damping output)", meta.damping_unit.name()));
                    }
                    if let Err(e) = meta.damping_unit.column(meta.friction, &meta.material_inputs) {
                        return file_err(path, e);
                    }
                }
                check_names(path, "outputs", &meta.outputs, &model_output_names(meta.friction, meta.output_unit, meta.normal_output.is_dissipative()))?;
            }
            Some(k) => {
                use crate::snapshot::features::{kinematic_edge_feature_names, KINEMATIC_NODE_FEATURES, KINEMATIC_OUTPUTS};
                if !meta.material_inputs.is_empty() || meta.normal_output != NormalOutput::Total || meta.damping_unit != DampingUnit::One {
                    return file_err(path, "a kinematic model takes no material inputs and has no dissipative normal output nor damping unit");
                }
                check_names(path, "edge features", &meta.edge_features, &kinematic_edge_feature_names(k.gap_feature))?;
                check_names(path, "node features", &meta.node_features, &KINEMATIC_NODE_FEATURES)?;
                check_names(path, "outputs", &meta.outputs, &KINEMATIC_OUTPUTS)?;
            }
        }
        let edge_norm = Normalizer { mean: aux("norm/edge_mean", ne)?, std: aux("norm/edge_std", ne)? };
        let node_norm = Normalizer { mean: aux("norm/node_mean", nn)?, std: aux("norm/node_std", nn)? };
        let out = OutputScale { shift: aux("out/shift", no)?, scale: aux("out/scale", no)? };
        let envelope = Envelope { min: aux("envelope/min", ne)?, max: aux("envelope/max", ne)? };
        fn build<T: Real>(meta: &ModelMeta, entries: &BTreeMap<String, (Dtype, Vec<usize>, Vec<u8>)>, want: Dtype) -> std::result::Result<Network<T>, String> {
            Network::from_weights(meta.arch, &|name, shape| match entries.get(name) {
                Some((dt, s, b)) if *dt == want && s == shape => values::<T>(*dt, b).filter(|v| v.iter().all(|x| x.is_finite())),
                _ => None,
            })
        }
        let net = match meta.dtype.as_str() {
            "f32" => build::<f32>(&meta, &entries, Dtype::F32).map(Weights::F32),
            "f64" => build::<f64>(&meta, &entries, Dtype::F64).map(Weights::F64),
            d => return file_err(path, format!("dtype '{d}' is not f32 or f64")),
        };
        let net = match net {
            Ok(n) => n,
            Err(e) => return file_err(path, format!("model weights: {e}")),
        };
        Ok(Model { meta, net, edge_norm, node_norm, out, envelope })
    }
}

/// Refuses a model whose names (features or outputs) are not `want`, in that order: the network
/// would read this build's features in the wrong columns.
fn check_names(path: &Path, what: &str, got: &[String], want: &[&str]) -> Result<()> {
    if got.iter().map(String::as_str).ne(want.iter().copied()) {
        return file_err(path, format!("the model's {what} are [{}], this build computes [{}] (in this order)", got.join(", "), want.join(", ")));
    }
    Ok(())
}

/// Adds figures to those stored in a model file (weights untouched; written atomically). A
/// non-finite value is not stored (JSON has no NaN or infinity; a figure that could not be
/// computed is absent rather than unreadable).
pub fn update_metrics(path: &Path, metrics: &BTreeMap<String, f64>) -> Result<()> {
    update_meta(path, |meta| meta.metrics.extend(metrics.iter().filter(|(_, v)| v.is_finite()).map(|(k, v)| (k.clone(), *v))))
}

/// Stores the accuracy floor in a model file (weights untouched; written atomically).
pub fn store_accuracy_floor(path: &Path, floor: AccuracyFloor) -> Result<()> {
    update_meta(path, |meta| {
        meta.accuracy_floor = Some(floor);
        meta.blend.get_or_insert_with(BlendBands::default);
    })
}

/// Rewrites a model file's metadata with `edit` (weights untouched; written atomically).
fn update_meta(path: &Path, edit: impl FnOnce(&mut ModelMeta)) -> Result<()> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return file_err(path, format!("cannot read model file: {e}")),
    };
    let st = match SafeTensors::deserialize(&bytes) {
        Ok(s) => s,
        Err(e) => return file_err(path, format!("not a valid model file: {e}")),
    };
    let mut md: HashMap<String, String> = SafeTensors::read_metadata(&bytes).map(|(_, m)| m.metadata().clone().unwrap_or_default()).unwrap_or_default();
    let mut meta: ModelMeta = match md.get("meta").map(|m| serde_json::from_str(m)) {
        Some(Ok(m)) => m,
        _ => return file_err(path, "model metadata unreadable"),
    };
    edit(&mut meta);
    let meta_json = serde_json::to_string(&meta).expect("serialisable");
    let entries: BTreeMap<_, _> = st.tensors().into_iter().map(|(n, v)| (n, (v.dtype(), v.shape().to_vec(), v.data().to_vec()))).collect();
    md.insert("weights_sha256".into(), digest(&meta_json, &entries));
    md.insert("meta".into(), meta_json);
    let views: Vec<(String, TensorView)> = st.tensors().into_iter().collect();
    write_atomic(path, views, md)
}
