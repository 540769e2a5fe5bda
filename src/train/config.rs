//! Training configuration (TOML). Every key has a default; unknown keys are refused. A file may
//! start from another one (`extends = "other.toml"`, see [`Config::load`]).

use crate::model::features::{DampingUnit, MaterialInput};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Select {
    /// Runs of this dimension only.
    pub dim: usize,
    /// Runs of this contact model of lammps-inputs/uniaxial/models.in only.
    pub model: String,
    /// Frictional runs (true) or frictionless runs (false).
    pub friction: bool,
    /// Coarse stride s: with s > 1 the rollout loss trains a coarse-step model on the runs'
    /// strided trajectories at dt = s times the runs' timestep (`tlen` > 0 in the sweep; s a
    /// multiple of its `tstride`); 1: the dense window at the runs' timestep.
    pub stride: usize,
    /// `[select.kinematic]`: train a kinematic model (contact forces from snapshots,
    /// `gnn-train predict`; `crate::snapshot`) instead of a contact model.
    pub kinematic: Option<KinematicCfg>,
    /// The force of an output of 1 (`crate::model::features::OutputUnit`): "force_scale" (F_s,
    /// the default), "contact_load" (F_s times the contact load, with the exponent of the runs'
    /// normal model, so that the loss weighs every contact by its relative error) or
    /// "tangential_load" (F_s for the normal output, the tangential load for the tangential
    /// ones).
    pub output_unit: OutputUnitChoice,
    /// Coefficients of the runs' contact law that the network takes as edge features
    /// (`crate::model::features::MaterialInput`): any of "e" (the restitution coefficient, as
    /// its damping ratio), "mu", "nu". Each must vary over the training runs. Empty (the
    /// default): the network serves its training data's coefficients only.
    pub material_inputs: Vec<String>,
    /// How the network gives the normal force (`crate::model::features::NormalOutput`):
    /// "total" (the default: the first output, any function of the features) or "dissipative"
    /// (an elastic output blind to v_n and a damping coefficient >= 0 times v_n, so that the
    /// learned normal force cannot put energy in through its velocity dependence), or
    /// "dissipative_load" (the same with the elastic output in units of the elastic load
    /// (delta/R)^p, so that it is about 1 at every load).
    pub normal_output: NormalOutputChoice,
    /// The unit of a dissipative normal output's damping coefficient
    /// (`crate::model::features::DampingUnit`): "one" (the default) or
    /// "restitution_damping_ratio" (the law's zeta(e), which needs "e" among the material inputs),
    /// so that the damping at an e between the training runs' is proportional to zeta(e) by
    /// construction.
    pub damping_unit: DampingUnit,
}

/// `select.normal_output`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalOutputChoice {
    #[default]
    Total,
    Dissipative,
    DissipativeLoad,
}

impl NormalOutputChoice {
    /// Whether the network has the damping output and is blind to v_n.
    pub fn is_dissipative(self) -> bool {
        self != NormalOutputChoice::Total
    }

    /// The name in a training config.
    pub fn name(self) -> &'static str {
        match self {
            NormalOutputChoice::Total => "total",
            NormalOutputChoice::Dissipative => "dissipative",
            NormalOutputChoice::DissipativeLoad => "dissipative_load",
        }
    }
}

/// `select.output_unit`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputUnitChoice {
    #[default]
    ForceScale,
    ContactLoad,
    TangentialLoad,
}

impl Default for Select {
    fn default() -> Self {
        Select { dim: 3, model: "hertz_cr".into(), friction: true, stride: 1, kinematic: None, output_unit: OutputUnitChoice::ForceScale, material_inputs: vec![], normal_output: NormalOutputChoice::Total, damping_unit: DampingUnit::One }
    }
}

impl Select {
    /// Whether the model predicts tangential forces (a frictional contact model).
    pub fn tangential(&self) -> bool {
        self.friction && self.kinematic.is_none()
    }

    /// The material inputs, in the config's order (checked by [`Config::parse`]).
    pub fn material_inputs(&self) -> Vec<MaterialInput> {
        self.material_inputs.iter().filter_map(|n| MaterialInput::parse(n)).collect()
    }
}

/// A kinematic model's inputs: every snapshot after the first of each run, with its
/// predecessor, as an experiment sees it (`crate::dataset::kinematic`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinematicCfg {
    /// Gaussian position noise, a fraction of each particle's radius (per component).
    pub position_noise: f64,
    /// Gap tolerance of the detected contact network, a fraction of the pair's mean radius.
    pub gap_tolerance: f64,
    /// The noisy gap as an edge feature (refused with exact positions: it would be the overlap).
    pub gap_feature: bool,
    /// Noise realisations of every snapshot in the training split.
    pub copies: usize,
}

impl Default for KinematicCfg {
    fn default() -> Self {
        KinematicCfg { position_noise: 0.0, gap_tolerance: 0.0, gap_feature: false, copies: 1 }
    }
}

impl KinematicCfg {
    pub fn input(&self) -> crate::model::file::KinematicInput {
        crate::model::file::KinematicInput { position_noise: self.position_noise, gap_tolerance: self.gap_tolerance, gap_feature: self.gap_feature }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Split {
    /// Seeds of the runs held out for validation (early stopping) and for the test figures.
    /// Splits are by whole runs, never by particles of one run.
    pub val_seeds: Vec<i64>,
    pub test_seeds: Vec<i64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelCfg {
    pub latent: usize,
    pub depth: usize,
    pub message_passing: usize,
    /// "f32" or "f64".
    pub dtype: String,
}

impl Default for ModelCfg {
    fn default() -> Self {
        ModelCfg { latent: 64, depth: 2, message_passing: 2, dtype: "f32".into() }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainCfg {
    pub epochs: usize,
    /// Snapshots per optimiser step.
    pub batch_graphs: usize,
    pub lr: f64,
    /// Learning-rate factor per epoch.
    pub lr_decay: f64,
    /// Standard deviation of the Gaussian noise added to the normalised input features.
    pub noise: f64,
    /// Weight of the tangential loss against the normal one.
    pub tangential_weight: f64,
    /// Epochs without a better validation loss before stopping.
    pub patience: usize,
    pub seed: i64,
    /// Wall-time budget [min]: training stops after the epoch that exceeds it.
    pub max_minutes: f64,
    /// Threads of libtorch (0: its default).
    pub threads: i32,
    /// Weight of the one-step loss on the recorded contact forces (0: train from positions alone).
    pub force_weight: f64,
    /// Steps K of the autoregressive rollout loss on the runs' windows (0: none; 1: the one-step
    /// acceleration loss from positions alone). See `crate::train::rollout`.
    pub rollout_steps: usize,
    /// Weight of the rollout loss against the force loss.
    pub rollout_weight: f64,
    /// lambda_k = rollout_decay^(k-1).
    pub rollout_decay: f64,
    /// Rollout samples (window, start step) per optimiser step.
    pub rollout_batch: usize,
    /// Weight of the stress loss of the coarse rollouts: the virial pressure of the predicted
    /// forces against the recorded one (see `crate::train::rollout::rollout_loss`; needs
    /// select.stride > 1, whose trajectories record the pressure).
    pub stress_weight: f64,
    /// Equal-count bins of delta/R over the validation contacts in which the accuracy floor is
    /// measured (`crate::eval::accuracy::load_floor`; 20 by default: the floor in steps of 5% of
    /// the contacts).
    pub floor_bins: usize,
}

impl Default for TrainCfg {
    fn default() -> Self {
        TrainCfg { epochs: 40, batch_graphs: 4, lr: 2e-3, lr_decay: 0.95, noise: 0.01, tangential_weight: 1.0, patience: 8, seed: 1, max_minutes: 14.0, threads: 0, force_weight: 1.0, rollout_steps: 0, rollout_weight: 0.1, rollout_decay: 0.5, rollout_batch: 2, stress_weight: 0.0, floor_bins: crate::eval::accuracy::LOAD_FLOOR_BINS }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub select: Select,
    pub split: Split,
    pub model: ModelCfg,
    pub train: TrainCfg,
}

impl Config {
    /// Reads a configuration file. A top-level `extends = "other.toml"` (a path relative to this
    /// file's folder) starts it from another configuration file, whose own `extends` is followed
    /// in turn: this file's keys replace the other's key by key, inside every table (a nested
    /// table such as `select.kinematic` key by key too; an array as a whole). Each file of the
    /// chain is checked alone for unknown keys and types, with its name in the message; the
    /// resolved configuration is then checked as [`Config::parse`] checks a text. A cycle and a
    /// missing file are refused.
    ///
    /// Returns the configuration and the text a model stores as its training configuration:
    /// the file's own text when it extends nothing; else its comment lines before the first
    /// table, a line naming the chain and the resolved tables, a text that [`Config::parse`]
    /// reads alone.
    pub fn load(path: &Path) -> Result<(Config, String), String> {
        let mut chain = Vec::new();
        let (table, own) = resolve(path, &mut chain)?;
        let text = if chain.len() == 1 {
            own
        } else {
            // the comment lines before the first table (the extends line and blank lines aside)
            let comments: String = own.lines().take_while(|l| !l.trim_start().starts_with('[')).filter(|l| l.trim_start().starts_with('#')).map(|l| format!("{l}\n")).collect();
            let names: Vec<String> = chain.iter().map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()).collect();
            let body = toml::to_string(&table).map_err(|e| format!("{}: {e}", path.display()))?;
            format!("{comments}# resolved from {}\n{body}", names.join(", which extends "))
        };
        let what = if chain.len() == 1 { String::new() } else { " (with its extends chain resolved)".into() };
        let c = Config::parse(&text).map_err(|e| format!("{}{what}: {e}", path.display()))?;
        Ok((c, text))
    }

    /// Parses and checks a configuration text (the file's or a model's stored one).
    pub fn parse(text: &str) -> Result<Config, String> {
        let c: Config = toml::from_str(text).map_err(|e| {
            // deny_unknown_fields refuses a top-level extends: say why
            if text.parse::<toml::Table>().is_ok_and(|t| t.contains_key("extends")) {
                "extends names another file: it is read from a configuration file (gnn-train train --config FILE)".to_string()
            } else {
                e.to_string()
            }
        })?;
        if c.select.stride == 0 {
            return Err("select.stride must be at least 1 (1: the runs' own timestep)".into());
        }
        if c.select.stride > 1 && c.train.rollout_steps == 0 {
            return Err(format!("select.stride = {} trains a coarse-step model: it needs the rollout loss (train.rollout_steps >= 1)", c.select.stride));
        }
        if let Some(k) = &c.select.kinematic {
            if !(k.position_noise >= 0.0 && k.position_noise < 0.5) || !(k.gap_tolerance >= 0.0 && k.gap_tolerance < 1.0) || k.copies == 0 {
                return Err(format!("select.kinematic: position_noise = {} must be in [0, 0.5), gap_tolerance = {} in [0, 1), copies = {} >= 1", k.position_noise, k.gap_tolerance, k.copies));
            }
            if k.gap_feature && k.position_noise == 0.0 {
                return Err("select.kinematic: gap_feature = true with position_noise = 0 would give the network the exact overlap".into());
            }
            if c.select.stride > 1 || c.train.rollout_steps > 0 {
                return Err("select.kinematic: a kinematic model trains on snapshots only (no select.stride, no train.rollout_steps)".into());
            }
            if c.select.output_unit != OutputUnitChoice::ForceScale {
                return Err("select.kinematic: a kinematic model's outputs are forces over the snapshot's mean (select.output_unit applies to contact models)".into());
            }
        }
        let inputs = &c.select.material_inputs;
        if let Some(bad) = inputs.iter().find(|n| MaterialInput::parse(n).is_none()) {
            return Err(format!("select.material_inputs: unknown coefficient \"{bad}\" (known: \"e\", \"mu\", \"nu\")"));
        }
        if inputs.iter().enumerate().any(|(k, n)| inputs[..k].contains(n)) {
            return Err(format!("select.material_inputs = {inputs:?} names a coefficient twice"));
        }
        // a contact model trained on the force loss alone: what material inputs and the
        // dissipative normal output are built for
        let force_trained_contact_model = c.select.kinematic.is_none() && c.select.stride == 1 && c.train.rollout_steps == 0;
        if !inputs.is_empty() && !force_trained_contact_model {
            return Err("select.material_inputs: material inputs are built for contact models trained on the force loss (no select.kinematic, no select.stride, no train.rollout_steps)".into());
        }
        if c.select.normal_output.is_dissipative() {
            let name = c.select.normal_output.name();
            if !force_trained_contact_model {
                return Err(format!("select.normal_output = \"{name}\" is built for contact models trained on the force loss (no select.kinematic, no select.stride, no train.rollout_steps)"));
            }
            if c.select.output_unit == OutputUnitChoice::ContactLoad {
                return Err(format!("select.normal_output = \"{name}\" needs select.output_unit = \"force_scale\" or \"tangential_load\" (the contact load depends on v_n, which the dissipative network does not read)"));
            }
        }
        if c.select.damping_unit != DampingUnit::One {
            let name = c.select.damping_unit.name();
            if !c.select.normal_output.is_dissipative() {
                return Err(format!("select.damping_unit = \"{name}\" is the unit of the damping output: it needs select.normal_output = \"dissipative\" or \"dissipative_load\""));
            }
            c.select.damping_unit.column(c.select.friction, &c.select.material_inputs()).map_err(|e| format!("select.{e} (select.material_inputs = {inputs:?})"))?;
        }
        if c.model.latent == 0 || c.model.depth == 0 {
            return Err("model.latent and model.depth must be at least 1".into());
        }
        if c.model.dtype != "f32" && c.model.dtype != "f64" {
            return Err(format!("model.dtype = '{}' must be f32 or f64", c.model.dtype));
        }
        if c.train.batch_graphs == 0 || !(c.train.lr > 0.0 && c.train.lr.is_finite()) {
            return Err("train.batch_graphs must be >= 1 and train.lr > 0 (finite)".into());
        }
        let t = &c.train;
        if t.epochs == 0 {
            return Err("train.epochs = 0: at least one epoch is needed to write a model".into());
        }
        if !(t.lr_decay > 0.0 && t.lr_decay.is_finite()) || !(t.noise >= 0.0 && t.noise.is_finite()) || !(t.tangential_weight >= 0.0 && t.tangential_weight.is_finite()) {
            return Err(format!("train.lr_decay = {} must be > 0, train.noise = {} and train.tangential_weight = {} >= 0 (all finite)", t.lr_decay, t.noise, t.tangential_weight));
        }
        if t.floor_bins < 2 {
            return Err(format!("train.floor_bins = {}: the accuracy floor needs at least 2 bins", t.floor_bins));
        }
        if !(t.max_minutes > 0.0) || t.threads < 0 {
            return Err(format!("train.max_minutes = {} must be > 0 and train.threads = {} >= 0", t.max_minutes, t.threads));
        }
        if !(t.force_weight >= 0.0) || !(t.rollout_weight >= 0.0) || !(t.rollout_decay > 0.0 && t.rollout_decay <= 1.0) {
            return Err("train.force_weight and train.rollout_weight must be >= 0, train.rollout_decay in (0, 1]".into());
        }
        if !(t.stress_weight >= 0.0 && t.stress_weight.is_finite()) {
            return Err(format!("train.stress_weight = {} must be finite and >= 0", t.stress_weight));
        }
        if t.stress_weight > 0.0 && c.select.stride <= 1 {
            return Err("train.stress_weight > 0 needs select.stride > 1 (only the strided trajectories record the pressure)".into());
        }
        if t.rollout_steps > 0 && t.rollout_batch == 0 {
            return Err("train.rollout_batch must be >= 1".into());
        }
        if t.force_weight == 0.0 && (t.rollout_steps == 0 || t.rollout_weight == 0.0) {
            return Err("train.force_weight = 0 needs a rollout loss (train.rollout_steps >= 1, train.rollout_weight > 0)".into());
        }
        Ok(c)
    }
}

/// The table of the configuration file `path` with its `extends` chain merged in, and the
/// file's own text; `chain` receives the files read, this one first.
fn resolve(path: &Path, chain: &mut Vec<PathBuf>) -> Result<(toml::Table, String), String> {
    let here = path.canonicalize().map_err(|e| format!("{}: {e}", path.display()))?;
    if chain.contains(&here) {
        let names: Vec<String> = chain.iter().map(|p| p.display().to_string()).collect();
        return Err(format!("{}: extends a file of its own chain ({} -> {})", path.display(), names.join(" -> "), path.display()));
    }
    chain.push(here);
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut table: toml::Table = text.parse().map_err(|e| format!("{}: {e}", path.display()))?;
    let parent = table.remove("extends");
    // this file's own keys, alone: an unknown key or a wrong type is reported against this file
    toml::Table::try_into::<Config>(table.clone()).map_err(|e| format!("{}: {e}", path.display()))?;
    match parent {
        None => Ok((table, text)),
        Some(toml::Value::String(other)) => {
            let other_path = path.parent().unwrap_or(Path::new(".")).join(&other);
            let (mut base, _) = resolve(&other_path, chain).map_err(|e| format!("{}: extends \"{other}\": {e}", path.display()))?;
            merge_into(&mut base, table);
            Ok((base, text))
        }
        Some(v) => Err(format!("{}: extends = {v} must be the path of another configuration file (a string)", path.display())),
    }
}

/// Puts `over`'s keys into `base`: a table into a table key by key, anything else replacing.
fn merge_into(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_into(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(select: &str, train: &str) -> Result<Config, String> {
        Config::parse(&format!("[select]\n{select}\n[train]\n{train}\n"))
    }

    #[test]
    fn a_coarse_stride_needs_the_rollout_loss_and_the_stress_loss_needs_a_stride() {
        assert!(parse("stride = 0", "").unwrap_err().contains("select.stride must be at least 1"));
        assert!(parse("stride = 10", "").unwrap_err().contains("needs the rollout loss"));
        let c = parse("stride = 10", "rollout_steps = 10\nstress_weight = 1.0").unwrap();
        assert_eq!((c.select.stride, c.train.stress_weight), (10, 1.0));
        assert!(parse("", "stress_weight = 1.0").unwrap_err().contains("needs select.stride > 1"));
        assert!(parse("stride = 10", "rollout_steps = 10\nstress_weight = -1").unwrap_err().contains("stress_weight = -1"));
        assert_eq!(parse("", "").unwrap().select.stride, 1, "default: the runs' own timestep");
    }

    #[test]
    fn material_inputs_are_named_coefficients_once_for_force_trained_contact_models() {
        assert!(parse("", "").unwrap().select.material_inputs().is_empty());
        let c = parse("material_inputs = [\"mu\", \"e\"]", "").unwrap();
        assert_eq!(c.select.material_inputs(), vec![MaterialInput::Friction, MaterialInput::Restitution]);
        let e = parse("material_inputs = [\"E\"]", "").unwrap_err();
        assert!(e.contains("unknown coefficient \"E\""), "{e}");
        let e = parse("material_inputs = [\"e\", \"e\"]", "").unwrap_err();
        assert!(e.contains("twice"), "{e}");
        let e = parse("material_inputs = [\"e\"]", "rollout_steps = 3").unwrap_err();
        assert!(e.contains("trained on the force loss"), "{e}");
    }

    #[test]
    fn the_normal_output_is_total_by_default_and_dissipative_only_for_force_trained_contact_models() {
        assert_eq!(parse("", "").unwrap().select.normal_output, NormalOutputChoice::Total);
        assert_eq!(parse("normal_output = \"dissipative\"", "").unwrap().select.normal_output, NormalOutputChoice::Dissipative);
        assert_eq!(parse("normal_output = \"dissipative_load\"", "").unwrap().select.normal_output, NormalOutputChoice::DissipativeLoad);
        let e = parse("normal_output = \"dissipative_load\"\noutput_unit = \"contact_load\"", "").unwrap_err();
        assert!(e.contains("\"dissipative_load\" needs select.output_unit = \"force_scale\""), "{e}");
        let e = parse("normal_output = \"damped\"", "").unwrap_err();
        assert!(e.contains("normal_output") || e.contains("unknown variant"), "{e}");
        let e = parse("normal_output = \"dissipative\"", "rollout_steps = 3").unwrap_err();
        assert!(e.contains("trained on the force loss"), "{e}");
        let e = parse("normal_output = \"dissipative\"\noutput_unit = \"contact_load\"", "").unwrap_err();
        assert!(e.contains("needs select.output_unit = \"force_scale\""), "{e}");
    }

    #[test]
    fn the_damping_unit_is_one_by_default_and_zeta_only_with_e_as_an_input_and_a_damping_output() {
        assert_eq!(parse("", "").unwrap().select.damping_unit, DampingUnit::One);
        let c = parse("normal_output = \"dissipative_load\"\nmaterial_inputs = [\"mu\", \"e\"]\ndamping_unit = \"restitution_damping_ratio\"", "").unwrap();
        assert_eq!(c.select.damping_unit, DampingUnit::RestitutionDampingRatio);
        assert_eq!(c.select.damping_unit.column(true, &c.select.material_inputs()), Ok(Some(7)), "e is the second material input, after the 6 geometric features");
        let e = parse("normal_output = \"dissipative\"\nmaterial_inputs = [\"mu\"]\ndamping_unit = \"restitution_damping_ratio\"", "").unwrap_err();
        assert!(e.contains("needs e among the material inputs"), "{e}");
        let e = parse("material_inputs = [\"e\"]\ndamping_unit = \"restitution_damping_ratio\"", "").unwrap_err();
        assert!(e.contains("it needs select.normal_output = \"dissipative\""), "{e}");
        let e = parse("damping_unit = \"zeta\"", "").unwrap_err();
        assert!(e.contains("damping_unit") || e.contains("unknown variant"), "{e}");
    }

    #[test]
    fn the_floor_is_measured_in_20_bins_unless_the_config_says_otherwise() {
        assert_eq!(parse("", "").unwrap().train.floor_bins, 20);
        assert_eq!(parse("", "floor_bins = 40").unwrap().train.floor_bins, 40);
        let e = parse("", "floor_bins = 1").unwrap_err();
        assert!(e.contains("train.floor_bins = 1"), "{e}");
    }

    #[test]
    fn the_output_unit_is_force_scale_by_default_and_named_values_only() {
        assert_eq!(parse("", "").unwrap().select.output_unit, OutputUnitChoice::ForceScale);
        assert_eq!(parse("output_unit = \"contact_load\"", "").unwrap().select.output_unit, OutputUnitChoice::ContactLoad);
        assert_eq!(parse("output_unit = \"tangential_load\"", "").unwrap().select.output_unit, OutputUnitChoice::TangentialLoad);
        let c = parse("output_unit = \"tangential_load\"\nnormal_output = \"dissipative_load\"", "").unwrap();
        assert_eq!((c.select.output_unit, c.select.normal_output), (OutputUnitChoice::TangentialLoad, NormalOutputChoice::DissipativeLoad));
        let e = parse("output_unit = \"load\"", "").unwrap_err();
        assert!(e.contains("output_unit") || e.contains("unknown variant"), "{e}");
        let e = parse("output_unit = \"contact_load\"\n[select.kinematic]\nposition_noise = 0.01\ngap_feature = true", "").unwrap_err();
        assert!(e.contains("select.output_unit applies to contact models"), "{e}");
    }
}

#[cfg(test)]
mod file_tests {
    use super::*;

    /// A fresh scratch folder for one test.
    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gnn-config-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_file_extending_another_replaces_its_keys_one_by_one_and_stores_a_text_that_reads_alone() {
        let d = scratch("extends");
        std::fs::write(d.join("base.toml"), "# the base\n[select]\ndim = 2\nmaterial_inputs = [\"e\", \"nu\"]\nnormal_output = \"dissipative\"\n[model]\nlatent = 32\ndepth = 2\n[train]\nseed = 1\nepochs = 7\n").unwrap();
        std::fs::create_dir_all(d.join("sub")).unwrap();
        std::fs::write(d.join("sub/mid.toml"), "extends = \"../base.toml\"\n[model]\nlatent = 16\n").unwrap();
        std::fs::write(d.join("sub/leaf.toml"), "extends = \"mid.toml\"\n# the leaf:\n\n# --data build/datasets/x\n[select]\nmaterial_inputs = [\"e\"]\n[train]\nseed = 4\n").unwrap();
        let (base, base_text) = Config::load(&d.join("base.toml")).unwrap();
        assert_eq!(base_text, std::fs::read_to_string(d.join("base.toml")).unwrap(), "a file that extends nothing is stored as it is");
        let (leaf, text) = Config::load(&d.join("sub/leaf.toml")).unwrap();
        assert_eq!((leaf.select.dim, leaf.model.latent, leaf.model.depth, leaf.train.seed, leaf.train.epochs), (2, 16, 2, 4, 7));
        assert_eq!(leaf.select.material_inputs, vec!["e".to_string()], "an array is replaced as a whole");
        assert_eq!(leaf.select.normal_output, NormalOutputChoice::Dissipative, "a table's other keys are kept");
        assert_eq!(base.model.latent, 32);
        assert!(text.starts_with("# the leaf:\n# --data build/datasets/x\n# resolved from leaf.toml, which extends mid.toml, which extends base.toml\n"), "{text}");
        let again = Config::parse(&text).unwrap();
        assert_eq!(serde_json::to_string(&again).unwrap(), serde_json::to_string(&leaf).unwrap(), "the stored text gives the same configuration");
        // a nested table is merged key by key
        std::fs::write(d.join("k.toml"), "[select.kinematic]\nposition_noise = 0.01\ngap_tolerance = 0.02\ncopies = 3\n").unwrap();
        std::fs::write(d.join("k2.toml"), "extends = \"k.toml\"\n[select.kinematic]\ngap_tolerance = 0.05\n").unwrap();
        let k = Config::load(&d.join("k2.toml")).unwrap().0.select.kinematic.unwrap();
        assert_eq!((k.position_noise, k.gap_tolerance, k.copies), (0.01, 0.05, 3));
        // the resolved configuration is checked as a whole: a kinematic base with material inputs
        // added by the file that extends it
        std::fs::write(d.join("k3.toml"), "extends = \"k.toml\"\n[select]\nmaterial_inputs = [\"e\"]\n").unwrap();
        let e = Config::load(&d.join("k3.toml")).unwrap_err();
        assert!(e.contains("k3.toml (with its extends chain resolved): select.material_inputs"), "{e}");
    }

    #[test]
    fn a_cycle_a_missing_file_a_bad_key_up_the_chain_and_a_stored_extends_are_refused_by_name() {
        let d = scratch("refused");
        std::fs::write(d.join("self.toml"), "extends = \"self.toml\"\n").unwrap();
        let e = Config::load(&d.join("self.toml")).unwrap_err();
        assert!(e.contains("extends a file of its own chain"), "{e}");
        std::fs::write(d.join("a.toml"), "extends = \"b.toml\"\n").unwrap();
        std::fs::write(d.join("b.toml"), "extends = \"a.toml\"\n[train]\nseed = 2\n").unwrap();
        let e = Config::load(&d.join("a.toml")).unwrap_err();
        assert!(e.contains("a.toml: extends \"b.toml\"") && e.contains("extends a file of its own chain"), "{e}");
        std::fs::write(d.join("orphan.toml"), "extends = \"gone.toml\"\n").unwrap();
        let e = Config::load(&d.join("orphan.toml")).unwrap_err();
        assert!(e.contains("orphan.toml: extends \"gone.toml\"") && e.contains("gone.toml: "), "{e}");
        std::fs::write(d.join("typo.toml"), "[train]\nsed = 2\n").unwrap();
        std::fs::write(d.join("child.toml"), "extends = \"typo.toml\"\n").unwrap();
        let e = Config::load(&d.join("child.toml")).unwrap_err();
        assert!(e.contains("typo.toml: ") && e.contains("sed"), "the file with the unknown key is named: {e}");
        std::fs::write(d.join("num.toml"), "extends = 3\n").unwrap();
        let e = Config::load(&d.join("num.toml")).unwrap_err();
        assert!(e.contains("num.toml: extends = 3 must be the path"), "{e}");
        let e = Config::parse("extends = \"a.toml\"\n").unwrap_err();
        assert!(e.contains("read from a configuration file"), "{e}");
    }

    #[test]
    fn every_configuration_of_scripts_configs_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/configs");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                let (c, text) = Config::load(&p).unwrap_or_else(|e| panic!("{e}"));
                let again = Config::parse(&text).unwrap_or_else(|e| panic!("{}: the stored text: {e}", p.display()));
                assert_eq!(serde_json::to_string(&again).unwrap(), serde_json::to_string(&c).unwrap(), "{}", p.display());
                n += 1;
            }
        }
        assert!(n >= 10, "{n} configurations in {}", dir.display());
    }
}

#[cfg(test)]
mod fuzz_tests {
    use super::*;
    use proptest::prelude::*;

    /// Values that no key takes, or only some.
    const VALUES: [&str; 14] = ["0", "-1", "1e999", "nan", "inf", "\"\"", "\"x\"", "true", "[]", "[\"e\", \"e\"]", "{}", "3.5", "\"dissipative_load\"", "\"m0.toml\""];
    /// Keys of every table, and some of none.
    const KEYS: [&str; 16] = ["seed", "latent", "depth", "message_passing", "dtype", "epochs", "lr", "stride", "rollout_steps", "material_inputs", "normal_output", "damping_unit", "floor_bins", "extends", "frobnicate", "kinematic"];
    const HEADERS: [&str; 6] = ["[select]", "[model]", "[train]", "[split]", "[select.kinematic]", "[x]"];

    /// `text` with `edits` applied: (line, what, pick) gives a key another value, drops or
    /// repeats a line, adds a key or a table header, or cuts the text there.
    fn mutate(text: &str, edits: &[(usize, u8, usize)]) -> String {
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        for &(at, what, pick) in edits {
            let k = at % (lines.len() + 1);
            let j = k.min(lines.len().saturating_sub(1));
            let keyed: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains('=') && !lines[i].trim_start().starts_with('#')).collect();
            match what % 10 {
                // most edits give a key of the file another value
                3 | 5..=9 if !keyed.is_empty() => {
                    let i = keyed[at % keyed.len()];
                    let key = lines[i].split('=').next().unwrap().to_string();
                    lines[i] = format!("{key}= {}", VALUES[pick % VALUES.len()]);
                }
                0 if !lines.is_empty() => drop(lines.remove(j)),
                1 if !lines.is_empty() => lines.insert(k, lines[j].clone()),
                2 => lines.insert(k, format!("{} = {}", KEYS[pick % KEYS.len()], VALUES[pick / KEYS.len() % VALUES.len()])),
                4 => lines.insert(k, HEADERS[pick % HEADERS.len()].to_string()),
                _ => lines.truncate(k),
            }
        }
        lines.join("\n") + "\n"
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// A mutated shipped configuration, as a text and as a file extending another shipped
        /// one, is a configuration or refused with a message (the file named), never a panic.
        #[test]
        fn mutated_configurations_are_read_or_refused_never_a_panic(pick in 0usize..1000, edits in prop::collection::vec((any::<usize>(), any::<u8>(), any::<usize>()), 1..4)) {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/configs");
            let shipped = ["m0.toml", "m0_coverage.toml", "m0_coverage_h16.toml", "kin_n1.toml", "coarse_s10.toml", "m0_rollout.toml"];
            let base = shipped[pick % shipped.len()];
            let text = mutate(&std::fs::read_to_string(dir.join(base)).unwrap(), &edits);
            if let Err(e) = Config::parse(&text) {
                prop_assert!(!e.trim().is_empty(), "an empty message for:\n{}", text);
            }
            let scratch = std::env::temp_dir().join(format!("gnn-config-fuzz-{}", std::process::id()));
            std::fs::create_dir_all(&scratch).unwrap();
            let file = scratch.join("mutant.toml");
            std::fs::write(&file, format!("extends = \"{}\"\n{text}", dir.join(shipped[(pick / 7) % shipped.len()]).display())).unwrap();
            match Config::load(&file) {
                Ok((c, stored)) => {
                    let again = Config::parse(&stored);
                    prop_assert!(again.is_ok(), "the stored text of a loaded file reads alone: {:?}\n{}", again.err(), stored);
                    prop_assert_eq!(serde_json::to_string(&again.unwrap()).unwrap(), serde_json::to_string(&c).unwrap());
                }
                Err(e) => prop_assert!(e.contains("mutant.toml") || e.contains(&dir.display().to_string()), "the message names a file: {}\n{}", e, text),
            }
        }
    }
}
