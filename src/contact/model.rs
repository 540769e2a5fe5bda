//! A resolved contact model of one type pair: one sub-model per slot, ready to evaluate.

use super::damping::DampingModel;
use super::geometry::GeometryNeeds;
use super::normal::{effective_shear_modulus, effective_youngs_modulus, NormalModel, FOUR_THIRDS};
use super::rolling::RollingModel;
use super::spec::{Coeff, ContactSpec};
use super::tangential::TangentialModel;
use super::twisting::TwistingModel;
use crate::error::{coeff_err, Result};

/// The slots of a granular contact (LAMMPS `GranularModel`), resolved to parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactModel {
    pub normal: NormalModel,
    pub damping: DampingModel,
    pub tangential: TangentialModel,
    pub rolling: RollingModel,
    pub twisting: TwistingModel,
    pub limit_damping: bool,
    /// What the slots need from the geometry: the contact radius a = sqrt(R_eff delta), the
    /// contact-point lever of LIGGGHTS's friction law.
    pub geometry: GeometryNeeds,
}

impl ContactModel {
    /// Resolves a (validated) spec into kernel parameters.
    pub fn from_spec(spec: &ContactSpec) -> Result<ContactModel> {
        let v = |k: usize| spec.normal.coeffs[k].value();
        let normal = match spec.normal.name.as_str() {
            "hooke" => NormalModel::Hooke { k: v(0), damp: v(1) },
            "hertz" => NormalModel::Hertz { k: v(0), damp: v(1) },
            "hertz/material" => {
                let (emod, damp, poiss) = (v(0), v(1), v(2));
                // An explicit pair stores E and uses E* of two equal materials; a mixed pair
                // stores E* itself (LAMMPS GranSubModNormalHertzMaterial::mix_coeffs).
                let estar = if spec.mixed { emod } else { effective_youngs_modulus(emod, emod, poiss, poiss) };
                NormalModel::HertzMaterial { emod, damp, poiss, k: FOUR_THIRDS * estar }
            }
            other => return coeff_err(format!("unknown normal model '{other}'")),
        };
        let Some(damping) = DampingModel::resolve(&spec.damping.name, &normal) else {
            return coeff_err(format!("unknown damping model '{}'", spec.damping.name));
        };
        let t = &spec.tangential.coeffs;
        let tv = |k: usize| t[k].value();
        let tangential = match spec.tangential.name.as_str() {
            "linear_nohistory" => TangentialModel::LinearNoHistory { xt: tv(0), mu: tv(1) },
            "linear_history" => TangentialModel::LinearHistory { k: tv(0), xt: tv(1), mu: tv(2) },
            "mindlin" | "mindlin/liggghts" => {
                let k = match t[0] {
                    Coeff::Value(k) => k,
                    Coeff::Null => {
                        let Some((emod, poiss)) = normal.material() else {
                            return coeff_err(format!("{} tangential model with k_t = NULL needs hertz/material", spec.tangential.name));
                        };
                        8.0 * effective_shear_modulus(emod, emod, poiss, poiss)
                    }
                };
                if spec.tangential.name == "mindlin" {
                    TangentialModel::Mindlin { k, xt: tv(1), mu: tv(2) }
                } else {
                    TangentialModel::MindlinLiggghts { k, xt: tv(1), mu: tv(2) }
                }
            }
            other => return coeff_err(format!("unknown tangential model '{other}'")),
        };
        let geometry = GeometryNeeds {
            contact_radius: normal.needs_contact_radius() || damping.needs_contact_radius() || tangential.needs_contact_radius(),
            contact_point_lever: tangential.needs_contact_point_lever(),
        };
        Ok(ContactModel {
            normal,
            damping,
            tangential,
            rolling: RollingModel::None,
            twisting: TwistingModel::None,
            limit_damping: spec.limit_damping,
            geometry,
        })
    }

    /// History values per contact that this model uses.
    pub fn history_len(&self) -> usize {
        self.tangential.history_len() + self.rolling.history_len() + self.twisting.history_len()
    }
}

/// The analytic model of a recorded pair_coeff line ("pair_coeff * * hertz/material ..." or its
/// arguments after the type pair): the normalised arguments and the model.
pub fn analytic_model(pair_coeff: &str) -> std::result::Result<(String, ContactModel), String> {
    let args: Vec<&str> = pair_coeff.split_whitespace().collect();
    let start = if args.first() == Some(&"pair_coeff") { 3 } else { 0 };
    let spec = super::parse::parse_pair_coeff(&args[start.min(args.len())..]).map_err(|e| e.to_string())?;
    let model = ContactModel::from_spec(&spec).map_err(|e| e.to_string())?;
    Ok((args[start.min(args.len())..].join(" "), model))
}
