//! The table of sub-models: one row per sub-model pair gnn implements, declaring what LAMMPS's
//! `GranSubMod*` classes declare in their constructors and `coeffs_to_local`/`mix_coeffs`
//! (gran_sub_mod_*.cpp, 22 Jul 2025): keyword, coefficients, which one may be `NULL`, history
//! length, geometry needs, mixing rule, validation and resolution. Parsing, validation, mixing
//! and [`super::ContactModel::from_spec`] all read it; adding a sub-model is one row here plus
//! its enum variant, resolution and force code in the slot's file.
//!
//! The sub-models LAMMPS has and pair gnn does not implement yet are listed in [`UNSUPPORTED`].

use super::damping::{self, DampingModel};
use super::geometry::GeometryNeeds;
use super::heat::{self, HeatModel};
use super::normal::{self, NormalModel};
use super::rolling::{self, RollingModel};
use super::spec::{Coeff, ContactSpec, Slot};
use super::tangential::{self, TangentialModel};
use super::twisting::{self, TwistingModel};
use crate::error::Result;

/// How the coefficients of two types' sub-models mix into those of the pair (LAMMPS
/// `GranSubMod::mix_coeffs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mix {
    /// Every coefficient mixes geometrically, sqrt(a b); a `NULL` on either side stays `NULL`.
    Geometric,
    /// As [`Mix::Geometric`], except coefficient `modulus` (Young's modulus E [pressure]), which
    /// becomes the effective modulus E* of the two materials, with the Poisson ratios at
    /// coefficient `poisson` (hertz/material's `mix_coeffs`).
    EffectiveModulus { modulus: usize, poisson: usize },
}

/// How a row builds its slot's resolved model; the variant is the row's slot.
#[derive(Clone, Copy, Debug)]
pub enum Resolve {
    /// From the spec (its normal coefficients, and `mixed` for hertz/material's E*).
    /// `material`: the model carries Young's modulus and Poisson's ratio, from which a `NULL`
    /// tangential stiffness is computed ([`NormalModel::material`] is `Some`). `cohesive`: the
    /// model is adhesive (LAMMPS's `cohesive_flag`: dmt, jkr), which some damping models and
    /// `limit_damping` refuse.
    Normal { build: fn(&ContactSpec) -> NormalModel, material: bool, cohesive: bool },
    /// From the resolved normal model (its second coefficient), as `GranSubModDamping*::init`.
    Damping(fn(&NormalModel) -> DampingModel),
    /// From this row, the tangential coefficients and the resolved normal model (whose E and nu
    /// replace a `NULL` k_t); fails when a `NULL` has no material to come from.
    Tangential(fn(&SubModelInfo, &[Coeff], &NormalModel) -> Result<TangentialModel>),
    /// From the rolling coefficients.
    Rolling(fn(&[Coeff]) -> RollingModel),
    /// From the twisting coefficients and the resolved tangential model (whose stiffness,
    /// damping ratio and friction coefficient marshall takes).
    Twisting(fn(&[Coeff], &TangentialModel) -> TwistingModel),
    /// From the heat coefficients.
    Heat(fn(&[Coeff]) -> HeatModel),
}

/// What one sub-model declares.
#[derive(Clone, Copy, Debug)]
pub struct SubModelInfo {
    /// The LAMMPS keyword after the slot keyword (`hertz/material`, `mindlin`, ...).
    pub keyword: &'static str,
    /// Names of its coefficients in input order, for messages; their number is the length.
    pub coeffs: &'static [&'static str],
    /// Index of the coefficient that may be given as `NULL`, if any.
    pub null_allowed: Option<usize>,
    /// History values per contact.
    pub history_len: usize,
    /// What it needs from the contact geometry beyond LAMMPS's minimum.
    pub needs: GeometryNeeds,
    /// How its coefficients mix.
    pub mix: Mix,
    /// Checks the ranges of the coefficients it reads (given this row and the whole spec, as the
    /// damping coefficient lives in the normal slot). Run at `pair_coeff`, not on mixed specs.
    pub validate: fn(&SubModelInfo, &ContactSpec) -> Result<()>,
    /// Builds the resolved model; also says the slot.
    pub resolve: Resolve,
}

impl SubModelInfo {
    /// The slot this sub-model fills.
    pub fn slot(&self) -> Slot {
        match self.resolve {
            Resolve::Normal { .. } => Slot::Normal,
            Resolve::Damping(_) => Slot::Damping,
            Resolve::Tangential(_) => Slot::Tangential,
            Resolve::Rolling(_) => Slot::Rolling,
            Resolve::Twisting(_) => Slot::Twisting,
            Resolve::Heat(_) => Slot::Heat,
        }
    }
}

/// Needs nothing beyond LAMMPS's minimum.
const PLAIN: GeometryNeeds = GeometryNeeds { contact_radius: false, contact_point_lever: false, relative_rotation: false, half_step_normal: false };
/// Reads the contact radius a = sqrt(R_eff delta).
const RADIUS: GeometryNeeds = GeometryNeeds { contact_radius: true, contact_point_lever: false, relative_rotation: false, half_step_normal: false };
/// Reads the contact radius and takes the relative velocity at the contact point (LIGGGHTS).
const RADIUS_AND_LEVER: GeometryNeeds = GeometryNeeds { contact_radius: true, contact_point_lever: true, relative_rotation: false, half_step_normal: false };
/// Reads the relative angular velocity (rolling and twisting models).
const ROTATION: GeometryNeeds = GeometryNeeds { contact_radius: false, contact_point_lever: false, relative_rotation: true, half_step_normal: false };
/// Reads the relative angular velocity and the contact radius (marshall twisting).
const ROTATION_AND_RADIUS: GeometryNeeds = GeometryNeeds { contact_radius: true, contact_point_lever: false, relative_rotation: true, half_step_normal: false };

/// No coefficient to check.
fn no_checks(_: &SubModelInfo, _: &ContactSpec) -> Result<()> {
    Ok(())
}

const SPRING: &[&str] = &["k_n", "damping coefficient"];
const FRICTION: &[&str] = &["k_t", "x_gamma_t", "mu"];
const COHESIVE: &[&str] = &["Young's modulus E", "damping coefficient", "Poisson's ratio nu", "cohesion gamma"];

/// Damping sub-models take no coefficients (they read the normal model's second one).
const fn damping_row(keyword: &'static str, needs: GeometryNeeds, validate: fn(&SubModelInfo, &ContactSpec) -> Result<()>, build: fn(&NormalModel) -> DampingModel) -> SubModelInfo {
    SubModelInfo { keyword, coeffs: &[], null_allowed: None, history_len: 0, needs, mix: Mix::Geometric, validate, resolve: Resolve::Damping(build) }
}

/// A friction model with history (k_t, x_gamma_t, mu): xi (or the elastic force), 3 values, and
/// the previous contact radius for the `_rescale` models.
const fn friction_row(keyword: &'static str, null_allowed: Option<usize>, history_len: usize, needs: GeometryNeeds, build: fn(&SubModelInfo, &[Coeff], &NormalModel) -> Result<TangentialModel>) -> SubModelInfo {
    SubModelInfo { keyword, coeffs: FRICTION, null_allowed, history_len, needs, mix: Mix::Geometric, validate: tangential::validate, resolve: Resolve::Tangential(build) }
}

/// Every sub-model pair gnn implements, by slot in LAMMPS's order; within a slot, the order of
/// the "valid:" lists of messages.
pub const SUB_MODELS: &[SubModelInfo] = &[
    SubModelInfo { keyword: "hooke", coeffs: SPRING, null_allowed: None, history_len: 0, needs: PLAIN, mix: Mix::Geometric,
        validate: normal::validate_spring, resolve: Resolve::Normal { build: normal::resolve_hooke, material: false, cohesive: false } },
    SubModelInfo { keyword: "hertz", coeffs: SPRING, null_allowed: None, history_len: 0, needs: RADIUS, mix: Mix::Geometric,
        validate: normal::validate_spring, resolve: Resolve::Normal { build: normal::resolve_hertz, material: false, cohesive: false } },
    SubModelInfo { keyword: "hertz/material", coeffs: &["Young's modulus E", "damping coefficient", "Poisson's ratio nu"], null_allowed: None,
        history_len: 0, needs: RADIUS, mix: Mix::EffectiveModulus { modulus: 0, poisson: 2 },
        validate: normal::validate_material, resolve: Resolve::Normal { build: normal::resolve_hertz_material, material: true, cohesive: false } },
    // the cohesion (LAMMPS's gamma) mixes geometrically; JKR's one history value is its flag of
    // being in contact beyond touching
    SubModelInfo { keyword: "dmt", coeffs: COHESIVE, null_allowed: None, history_len: 0, needs: RADIUS, mix: Mix::EffectiveModulus { modulus: 0, poisson: 2 },
        validate: normal::validate_cohesive, resolve: Resolve::Normal { build: normal::resolve_dmt, material: true, cohesive: true } },
    SubModelInfo { keyword: "jkr", coeffs: COHESIVE, null_allowed: None, history_len: 1, needs: RADIUS, mix: Mix::EffectiveModulus { modulus: 0, poisson: 2 },
        validate: normal::validate_cohesive, resolve: Resolve::Normal { build: normal::resolve_jkr, material: true, cohesive: true } },
    damping_row("velocity", PLAIN, damping::validate_coefficient, damping::resolve_velocity),
    damping_row("mass_velocity", PLAIN, damping::validate_coefficient, damping::resolve_mass_velocity),
    damping_row("viscoelastic", RADIUS, damping::validate_coefficient, damping::resolve_viscoelastic),
    damping_row("tsuji", PLAIN, damping::validate_restitution, damping::resolve_tsuji),
    damping_row("coeff_restitution", PLAIN, damping::validate_restitution, damping::resolve_coeff_restitution),
    SubModelInfo { keyword: "linear_nohistory", coeffs: &["x_gamma_t", "mu"], null_allowed: None, history_len: 0, needs: PLAIN, mix: Mix::Geometric,
        validate: tangential::validate, resolve: Resolve::Tangential(tangential::resolve_linear_nohistory) },
    friction_row("linear_history", None, 3, PLAIN, tangential::resolve_linear_history),
    friction_row("mindlin", Some(0), 3, RADIUS, tangential::resolve_mindlin),
    friction_row("mindlin_rescale", Some(0), 4, RADIUS, tangential::resolve_mindlin_rescale),
    friction_row("mindlin/force", Some(0), 3, RADIUS, tangential::resolve_mindlin_force),
    friction_row("mindlin_rescale/force", Some(0), 4, RADIUS, tangential::resolve_mindlin_rescale_force),
    friction_row("mindlin/liggghts", Some(0), 3, RADIUS_AND_LEVER, tangential::resolve_mindlin_liggghts),
    SubModelInfo { keyword: "none", coeffs: &[], null_allowed: None, history_len: 0, needs: PLAIN, mix: Mix::Geometric,
        validate: no_checks, resolve: Resolve::Rolling(|_| RollingModel::None) },
    SubModelInfo { keyword: "sds", coeffs: &["k_roll", "gamma_roll", "mu_roll"], null_allowed: None, history_len: 3, needs: ROTATION,
        mix: Mix::Geometric, validate: rolling::validate_nonnegative, resolve: Resolve::Rolling(rolling::resolve_sds) },
    SubModelInfo { keyword: "none", coeffs: &[], null_allowed: None, history_len: 0, needs: PLAIN, mix: Mix::Geometric,
        validate: no_checks, resolve: Resolve::Twisting(|_, _| TwistingModel::None) },
    // LAMMPS reserves 3 history values for the twist angle and reads the first
    SubModelInfo { keyword: "marshall", coeffs: &[], null_allowed: None, history_len: 1, needs: ROTATION_AND_RADIUS, mix: Mix::Geometric,
        validate: no_checks, resolve: Resolve::Twisting(twisting::resolve_marshall) },
    SubModelInfo { keyword: "sds", coeffs: &["k_twist", "gamma_twist", "mu_twist"], null_allowed: None, history_len: 1, needs: ROTATION,
        mix: Mix::Geometric, validate: rolling::validate_nonnegative, resolve: Resolve::Twisting(twisting::resolve_sds) },
    SubModelInfo { keyword: "none", coeffs: &[], null_allowed: None, history_len: 0, needs: PLAIN, mix: Mix::Geometric,
        validate: no_checks, resolve: Resolve::Heat(|_| HeatModel::None) },
    // the heat models read the contact radius (LAMMPS's contact_radius_flag)
    SubModelInfo { keyword: "radius", coeffs: &["conductivity"], null_allowed: None, history_len: 0, needs: RADIUS, mix: Mix::Geometric,
        validate: rolling::validate_nonnegative, resolve: Resolve::Heat(heat::resolve_radius) },
    SubModelInfo { keyword: "area", coeffs: &["heat transfer coefficient"], null_allowed: None, history_len: 0, needs: RADIUS, mix: Mix::Geometric,
        validate: rolling::validate_nonnegative, resolve: Resolve::Heat(heat::resolve_area) },
];

/// Sub-models that LAMMPS has but pair gnn does not implement yet (refused with a clear
/// message); `none` in a slot that needs a model is refused as not allowed.
pub const UNSUPPORTED: &[(Slot, &[&str])] = &[
    (Slot::Normal, &["mdr", "none"]),
    (Slot::Damping, &["mdr", "none"]),
    (Slot::Tangential, &["linear_history_static", "mindlin_static", "none"]),
    (Slot::Rolling, &[]),
    (Slot::Twisting, &[]),
    (Slot::Heat, &[]),
];

/// The sub-models of `slot`, in table order.
pub fn supported(slot: Slot) -> impl Iterator<Item = &'static SubModelInfo> {
    SUB_MODELS.iter().filter(move |r| r.slot() == slot)
}

/// The row of sub-model `name` in `slot`.
pub fn lookup(slot: Slot, name: &str) -> Option<&'static SubModelInfo> {
    supported(slot).find(|r| r.keyword == name)
}

/// Whether `name` is a LAMMPS sub-model of `slot` that pair gnn does not implement yet.
pub fn is_unsupported(slot: Slot, name: &str) -> bool {
    UNSUPPORTED.iter().any(|(s, names)| *s == slot && names.contains(&name))
}

/// The keywords of `slot`'s sub-models, comma separated (the "valid:" list of messages).
pub fn keywords(slot: Slot) -> String {
    supported(slot).map(|r| r.keyword).collect::<Vec<_>>().join(", ")
}

/// The coefficients that may be `NULL`, for messages: "mindlin's, mindlin/force's and
/// mindlin/liggghts's k_t" (keywords sharing a coefficient name are listed before it once).
pub fn nullable_coefficients() -> String {
    let mut groups: Vec<(Vec<String>, &str)> = Vec::new();
    for r in SUB_MODELS {
        let Some(k) = r.null_allowed else { continue };
        match groups.last_mut() {
            Some((owners, name)) if *name == r.coeffs[k] => owners.push(format!("{}'s", r.keyword)),
            _ => groups.push((vec![format!("{}'s", r.keyword)], r.coeffs[k])),
        }
    }
    groups.iter().map(|(owners, name)| format!("{} {name}", and_list(owners))).collect::<Vec<_>>().join(" and ")
}

/// "a", "a and b", "a, b and c".
fn and_list(items: &[String]) -> String {
    match items.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => items.join(""),
    }
}

/// The normal sub-models with material properties (E, nu), comma separated, for messages.
pub fn material_normal_models() -> String {
    supported(Slot::Normal)
        .filter(|r| has_material(r))
        .map(|r| r.keyword)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether `row` is a normal sub-model with material properties (E, nu).
pub fn has_material(row: &SubModelInfo) -> bool {
    matches!(row.resolve, Resolve::Normal { material: true, .. })
}

/// Whether `row` is a cohesive normal sub-model (dmt, jkr).
pub fn is_cohesive(row: &SubModelInfo) -> bool {
    matches!(row.resolve, Resolve::Normal { cohesive: true, .. })
}

/// Whether the normal sub-model a spec names is cohesive.
pub fn cohesive_normal(spec: &ContactSpec) -> bool {
    lookup(Slot::Normal, &spec.normal.name).is_some_and(is_cohesive)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::parse::parse_pair_coeff;
    use crate::contact::ContactModel;

    /// `row`'s part of a line: its keyword and coefficients, every one 0.5 (valid for all of
    /// them), or `NULL` where allowed when `null`, one short when `short`.
    fn sub_model_args(row: &SubModelInfo, null: bool, short: bool) -> String {
        let n = row.coeffs.len() - usize::from(short);
        let coeffs: Vec<&str> = (0..n).map(|k| if null && row.null_allowed == Some(k) { "NULL" } else { "0.5" }).collect();
        let sub = format!("{} {}", row.keyword, coeffs.join(" "));
        if row.slot() == Slot::Normal { sub } else { format!("{} {sub}", row.slot().keyword()) }
    }

    /// A valid line with `row` in its slot and valid choices elsewhere (a material normal model,
    /// so that a `NULL` stiffness resolves).
    fn line_with(row: &SubModelInfo, null: bool) -> String {
        let mut parts = [
            "hertz/material 1e7 0.5 0.3".to_string(),
            "damping viscoelastic".into(),
            "tangential linear_history 1e3 0.5 0.5".into(),
            "rolling none".into(),
            "twisting none".into(),
            "heat none".into(),
        ];
        parts[Slot::ALL.iter().position(|&s| s == row.slot()).unwrap()] = sub_model_args(row, null, false);
        parts.join(" ")
    }

    fn parse(line: &str) -> Result<ContactSpec> {
        parse_pair_coeff(&line.split_whitespace().collect::<Vec<_>>())
    }

    #[test]
    fn every_row_parses_resolves_and_declares_what_its_model_does() {
        for row in SUB_MODELS {
            for null in [false, true] {
                if null && row.null_allowed.is_none() {
                    continue;
                }
                let line = line_with(row, null);
                let spec = parse(&line).unwrap_or_else(|e| panic!("{line}: {e}"));
                let s = spec.slot(row.slot());
                assert_eq!((s.name.as_str(), s.coeffs.len()), (row.keyword, row.coeffs.len()), "{line}");
                assert_eq!(s.coeffs.contains(&Coeff::Null), null, "{line}");
                let m = ContactModel::from_spec(&spec).unwrap_or_else(|e| panic!("{line}: {e}"));
                let name = match row.slot() {
                    Slot::Normal => m.normal.name(),
                    Slot::Damping => m.damping.name(),
                    Slot::Tangential => m.tangential.name(),
                    Slot::Rolling => m.rolling.name(),
                    Slot::Twisting => m.twisting.name(),
                    Slot::Heat => m.heat.name(),
                };
                assert_eq!(name, row.keyword, "the resolved enum's name is the row's keyword");
                if row.slot() == Slot::Normal {
                    assert_eq!(has_material(row), m.normal.material().is_some(), "{line}");
                }
                // the other slots of line_with need no history and no geometry beyond RADIUS
                let others = if row.slot() == Slot::Tangential { 0 } else { 3 };
                assert_eq!(m.history_len(), row.history_len + others, "{line}");
                assert_eq!(m.geometry.contact_point_lever, row.needs.contact_point_lever, "{line}");
            }
            if !row.coeffs.is_empty() {
                // with the sub-model last on the line, a missing coefficient is counted
                let line = match row.slot() {
                    Slot::Normal => sub_model_args(row, false, true),
                    _ => format!("hertz/material 1e7 0.5 0.3 {}", sub_model_args(row, false, true)),
                };
                let e = parse(&line).unwrap_err().to_string();
                assert!(e.contains(&format!("needs {} coefficients", row.coeffs.len())), "{line}: {e}");
            }
        }
    }

    #[test]
    fn keywords_are_unique_per_slot_and_not_listed_as_unsupported() {
        for slot in Slot::ALL {
            let names: Vec<&str> = supported(slot).map(|r| r.keyword).collect();
            assert!(!names.is_empty(), "{slot:?} has no sub-model");
            for (k, n) in names.iter().enumerate() {
                assert!(!names[k + 1..].contains(n), "{n} twice in the {slot:?} slot");
                assert!(!is_unsupported(slot, n), "{n} both supported and unsupported in the {slot:?} slot");
            }
            let unsupported: Vec<&str> = UNSUPPORTED.iter().filter(|(s, _)| *s == slot).flat_map(|(_, n)| n.iter().copied()).collect();
            for (k, n) in unsupported.iter().enumerate() {
                assert!(!unsupported[k + 1..].contains(n), "{n} twice in the unsupported {slot:?} list");
            }
        }
        assert_eq!(UNSUPPORTED.len(), Slot::ALL.len());
    }

    #[test]
    fn rows_declare_consistent_coefficients() {
        for row in SUB_MODELS {
            if let Some(k) = row.null_allowed {
                assert!(k < row.coeffs.len(), "{}", row.keyword);
            }
            if let Mix::EffectiveModulus { modulus, poisson } = row.mix {
                assert!(modulus < row.coeffs.len() && poisson < row.coeffs.len(), "{}", row.keyword);
            }
        }
        assert_eq!(nullable_coefficients(), "mindlin's, mindlin_rescale's, mindlin/force's, mindlin_rescale/force's and mindlin/liggghts's k_t");
        assert_eq!(material_normal_models(), "hertz/material, dmt, jkr");
    }
}
