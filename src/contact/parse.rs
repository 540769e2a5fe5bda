//! Parsing and validation of `pair_coeff I J <normal> ... [damping ...] [tangential ...]
//! [rolling ...] [twisting ...] [limit_damping] [cutoff X]`, the syntax of LAMMPS
//! `pair granular`. Each coefficient is checked where it is read.

use super::spec::{Coeff, ContactSpec, Slot, SubModelSpec};
use crate::error::{coeff_err, Result};

/// Names and coefficient counts of the sub-models pair gnn implements, per slot.
fn supported(slot: Slot) -> &'static [(&'static str, usize)] {
    match slot {
        Slot::Normal => &[("hooke", 2), ("hertz", 2), ("hertz/material", 3)],
        Slot::Damping => &[("velocity", 0), ("mass_velocity", 0), ("viscoelastic", 0), ("tsuji", 0), ("coeff_restitution", 0)],
        Slot::Tangential => &[("linear_nohistory", 2), ("linear_history", 3), ("mindlin", 3), ("mindlin/liggghts", 3)],
        Slot::Rolling => &[("none", 0)],
        Slot::Twisting => &[("none", 0)],
    }
}

/// Sub-models that LAMMPS has but pair gnn does not implement yet (refused with a clear message).
fn known_unsupported(slot: Slot) -> &'static [&'static str] {
    match slot {
        Slot::Normal => &["dmt", "jkr", "mdr", "none"],
        Slot::Damping => &["mdr", "none"],
        Slot::Tangential => &["mindlin_rescale", "mindlin/force", "mindlin_rescale/force", "linear_history_static", "mindlin_static", "none"],
        Slot::Rolling => &["sds"],
        Slot::Twisting => &["marshall", "sds"],
    }
}

/// The tangential models whose k_t may be `NULL` (8 G* from the normal model's E and nu).
pub fn allows_null_stiffness(name: &str) -> bool {
    matches!(name, "mindlin" | "mindlin/liggghts")
}

fn names(slot: Slot) -> String {
    supported(slot).iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

/// Parses a number as LAMMPS's `utils::numeric` would accept it, refusing non-finite values.
fn parse_number(model: &str, what: &str, s: &str) -> Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => coeff_err(format!("{model}: {what} = '{s}' is not a finite number")),
        Err(_) => coeff_err(format!("{model}: {what} = '{s}' is not a number")),
    }
}

/// Parameter names of each sub-model, for messages.
fn param_names(name: &str) -> &'static [&'static str] {
    match name {
        "hooke" | "hertz" => &["k_n", "damping coefficient"],
        "hertz/material" => &["Young's modulus E", "damping coefficient", "Poisson's ratio nu"],
        "linear_nohistory" => &["x_gamma_t", "mu"],
        "linear_history" | "mindlin" | "mindlin/liggghts" => &["k_t", "x_gamma_t", "mu"],
        _ => &[],
    }
}

fn parse_sub_model(slot: Slot, args: &[&str], iarg: &mut usize) -> Result<SubModelSpec> {
    let Some(&name) = args.get(*iarg) else {
        return coeff_err(format!("missing {} model name after '{}' (valid: {})", slot.keyword(), slot.keyword(), names(slot)));
    };
    *iarg += 1;
    let Some(&(_, ncoeff)) = supported(slot).iter().find(|(n, _)| *n == name) else {
        if known_unsupported(slot).contains(&name) {
            if name == "none" {
                return coeff_err(format!("a {} model is required; 'none' is not allowed (valid: {})", slot.keyword(), names(slot)));
            }
            return coeff_err(format!("{} model '{name}' is not supported by pair gnn yet (supported: {})", slot.keyword(), names(slot)));
        }
        return coeff_err(format!("unknown {} model '{name}' (valid: {})", slot.keyword(), names(slot)));
    };
    if *iarg + ncoeff > args.len() {
        return coeff_err(format!(
            "{name} {} model needs {ncoeff} coefficients ({}), got {}",
            slot.keyword(),
            param_names(name).join(", "),
            args.len() - *iarg
        ));
    }
    let mut coeffs = Vec::with_capacity(ncoeff);
    for (k, &s) in args[*iarg..*iarg + ncoeff].iter().enumerate() {
        let what = param_names(name).get(k).copied().unwrap_or("coefficient");
        if s == "NULL" {
            if allows_null_stiffness(name) && k == 0 {
                coeffs.push(Coeff::Null);
                continue;
            }
            return coeff_err(format!("{name}: {what} may not be NULL (only mindlin's and mindlin/liggghts's k_t may)"));
        }
        coeffs.push(Coeff::Value(parse_number(name, what, s)?));
    }
    *iarg += ncoeff;
    Ok(SubModelSpec { name: name.to_string(), coeffs })
}

fn none_spec() -> SubModelSpec {
    SubModelSpec { name: "none".into(), coeffs: vec![] }
}

/// Parses the arguments of a pair_coeff line after the two type ranges.
pub fn parse_pair_coeff(args: &[&str]) -> Result<ContactSpec> {
    if args.is_empty() {
        return coeff_err(format!("missing normal model (valid: {})", names(Slot::Normal)));
    }
    let mut iarg = 0;
    let normal = parse_sub_model(Slot::Normal, args, &mut iarg)?;
    let mut damping = None;
    let mut tangential = None;
    let mut rolling = None;
    let mut twisting = None;
    let mut limit_damping = false;
    let mut cutoff = None;
    while iarg < args.len() {
        let kw = args[iarg];
        iarg += 1;
        let target = match kw {
            "damping" => &mut damping,
            "tangential" => &mut tangential,
            "rolling" => &mut rolling,
            "twisting" => &mut twisting,
            "limit_damping" => {
                limit_damping = true;
                continue;
            }
            "cutoff" => {
                let Some(&s) = args.get(iarg) else { return coeff_err("cutoff keyword needs a value") };
                let c = parse_number("cutoff", "value", s)?;
                if c <= 0.0 {
                    return coeff_err(format!("cutoff = {c} must be > 0"));
                }
                cutoff = Some(c);
                iarg += 1;
                continue;
            }
            "heat" => return coeff_err("heat models are not supported by pair gnn"),
            "synchronized_verlet" => return coeff_err("synchronized_verlet is not supported by pair gnn"),
            other => {
                return coeff_err(format!(
                    "unknown keyword '{other}' (valid: damping, tangential, rolling, twisting, limit_damping, cutoff)"
                ))
            }
        };
        let slot = match kw {
            "damping" => Slot::Damping,
            "tangential" => Slot::Tangential,
            "rolling" => Slot::Rolling,
            _ => Slot::Twisting,
        };
        *target = Some(parse_sub_model(slot, args, &mut iarg)?);
    }
    let Some(tangential) = tangential else {
        return coeff_err(format!("a tangential model is required (tangential <model> ...; valid: {})", names(Slot::Tangential)));
    };
    let spec = ContactSpec {
        normal,
        // LAMMPS's default damping when none is given.
        damping: damping.unwrap_or(SubModelSpec { name: "viscoelastic".into(), coeffs: vec![] }),
        tangential,
        rolling: rolling.unwrap_or_else(none_spec),
        twisting: twisting.unwrap_or_else(none_spec),
        limit_damping,
        cutoff,
        mixed: false,
    };
    validate(&spec)?;
    Ok(spec)
}

/// Checks every coefficient against its valid range.
pub fn validate(spec: &ContactSpec) -> Result<()> {
    let n = &spec.normal;
    let c = |k: usize| n.coeffs[k].value();
    match n.name.as_str() {
        "hooke" | "hertz" => {
            if !(c(0) >= 0.0) {
                return coeff_err(format!("{} normal model: k_n = {} must be >= 0", n.name, c(0)));
            }
        }
        "hertz/material" => {
            if !(c(0) > 0.0) {
                return coeff_err(format!("hertz/material normal model: Young's modulus E = {} must be > 0", c(0)));
            }
            if !spec.mixed && !(c(2) > -1.0 && c(2) <= 0.5) {
                return coeff_err(format!("hertz/material normal model: Poisson's ratio nu = {} must be in (-1, 0.5]", c(2)));
            }
        }
        _ => {}
    }
    let damp = c(1);
    match spec.damping.name.as_str() {
        "tsuji" | "coeff_restitution" => {
            if !(damp > 0.0 && damp <= 1.0) {
                return coeff_err(format!(
                    "{} normal model with {} damping: restitution coefficient e = {damp} must be in (0, 1]",
                    n.name, spec.damping.name
                ));
            }
        }
        _ => {
            if !(damp >= 0.0) {
                return coeff_err(format!("{} normal model: damping coefficient = {damp} must be >= 0", n.name));
            }
        }
    }
    let t = &spec.tangential;
    for (k, coeff) in t.coeffs.iter().enumerate() {
        if let Coeff::Value(v) = coeff {
            if !(*v >= 0.0) {
                let what = param_names(&t.name).get(k).copied().unwrap_or("coefficient");
                return coeff_err(format!("{} tangential model: {what} = {v} must be >= 0", t.name));
            }
        }
    }
    if allows_null_stiffness(&t.name) && t.coeffs[0] == Coeff::Null && n.name != "hertz/material" {
        return coeff_err(format!(
            "{} tangential model with k_t = NULL needs a normal model with material properties (hertz/material), not {}",
            t.name, n.name
        ));
    }
    Ok(())
}
