//! Parsing and validation of `pair_coeff I J <normal> ... [damping ...] [tangential ...]
//! [rolling ...] [twisting ...] [heat ...] [limit_damping] [synchronized_verlet] [cutoff X]`, the syntax of LAMMPS
//! `pair granular`. The sub-models, their coefficients and their range checks are the rows of
//! [`super::registry::SUB_MODELS`]; each coefficient is checked where it is read.
//!
//! A line may instead name a whole classic law, `classic/hooke`, `classic/hooke/history` or
//! `classic/hertz/history` with the arguments of LAMMPS's `gran/*` pair styles
//! ([`super::classic`]).

use super::classic::{self, parse_classic, ClassicKind};
use super::registry::{is_unsupported, keywords, lookup, nullable_coefficients};
use super::spec::{Coeff, ContactSpec, Slot, SubModelSpec};
use super::tangential;
use crate::error::{coeff_err, Result};

/// Parses a number as LAMMPS's `utils::numeric` would accept it, refusing non-finite values.
fn parse_number(model: &str, what: &str, s: &str) -> Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => coeff_err(format!("{model}: {what} = '{s}' is not a finite number")),
        Err(_) => coeff_err(format!("{model}: {what} = '{s}' is not a number")),
    }
}

fn parse_sub_model(slot: Slot, args: &[&str], iarg: &mut usize) -> Result<SubModelSpec> {
    let Some(&name) = args.get(*iarg) else {
        return coeff_err(format!("missing {} model name after '{}' (valid: {})", slot.keyword(), slot.keyword(), keywords(slot)));
    };
    *iarg += 1;
    let Some(row) = lookup(slot, name) else {
        if is_unsupported(slot, name) {
            if name == "none" {
                return coeff_err(format!("a {} model is required; 'none' is not allowed (valid: {})", slot.keyword(), keywords(slot)));
            }
            return coeff_err(format!("{} model '{name}' is not supported by pair gnn yet (supported: {})", slot.keyword(), keywords(slot)));
        }
        return coeff_err(format!("unknown {} model '{name}' (valid: {})", slot.keyword(), keywords(slot)));
    };
    let ncoeff = row.coeffs.len();
    if *iarg + ncoeff > args.len() {
        return coeff_err(format!(
            "{name} {} model needs {ncoeff} coefficients ({}), got {}",
            slot.keyword(),
            row.coeffs.join(", "),
            args.len() - *iarg
        ));
    }
    let mut coeffs = Vec::with_capacity(ncoeff);
    for (k, (&s, &what)) in args[*iarg..*iarg + ncoeff].iter().zip(row.coeffs).enumerate() {
        if s == "NULL" {
            if row.null_allowed == Some(k) {
                coeffs.push(Coeff::Null);
                continue;
            }
            return coeff_err(format!("{name}: {what} may not be NULL (only {} may)", nullable_coefficients()));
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
        return coeff_err(format!("missing normal model (valid: {}; or a classic law: {})", keywords(Slot::Normal), classic::keywords()));
    }
    if let Some(kind) = ClassicKind::from_keyword(args[0]) {
        return parse_classic_line(kind, args);
    }
    let mut iarg = 0;
    let normal = parse_sub_model(Slot::Normal, args, &mut iarg)?;
    let mut damping = None;
    let mut tangential = None;
    let mut rolling = None;
    let mut twisting = None;
    let mut heat = None;
    let mut limit_damping = false;
    let mut synchronized_verlet = false;
    let mut cutoff = None;
    while iarg < args.len() {
        let kw = args[iarg];
        iarg += 1;
        let target = match kw {
            "damping" => &mut damping,
            "tangential" => &mut tangential,
            "rolling" => &mut rolling,
            "twisting" => &mut twisting,
            "heat" => &mut heat,
            "limit_damping" => {
                limit_damping = true;
                continue;
            }
            "synchronized_verlet" => {
                synchronized_verlet = true;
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
            other => {
                return coeff_err(format!(
                    "unknown keyword '{other}' (valid: damping, tangential, rolling, twisting, heat, limit_damping, synchronized_verlet, cutoff)"
                ))
            }
        };
        let slot = match kw {
            "damping" => Slot::Damping,
            "tangential" => Slot::Tangential,
            "rolling" => Slot::Rolling,
            "twisting" => Slot::Twisting,
            _ => Slot::Heat,
        };
        *target = Some(parse_sub_model(slot, args, &mut iarg)?);
    }
    let Some(tangential) = tangential else {
        return coeff_err(format!("a tangential model is required (tangential <model> ...; valid: {})", keywords(Slot::Tangential)));
    };
    let spec = ContactSpec {
        normal,
        // LAMMPS's default damping when none is given.
        damping: damping.unwrap_or(SubModelSpec { name: "viscoelastic".into(), coeffs: vec![] }),
        tangential,
        rolling: rolling.unwrap_or_else(none_spec),
        twisting: twisting.unwrap_or_else(none_spec),
        heat: heat.unwrap_or_else(none_spec),
        limit_damping,
        synchronized_verlet,
        cutoff,
        mixed: false,
        classic: None,
    };
    validate(&spec)?;
    if spec.synchronized_verlet && !tangential::SYNCHRONIZED.contains(&spec.tangential.name.as_str()) {
        return coeff_err(format!(
            "synchronized_verlet needs a tangential model with history that supports it ({}), not {}",
            tangential::SYNCHRONIZED.join(", "),
            spec.tangential.name
        ));
    }
    Ok(spec)
}

/// A classic law's line (validated by [`parse_classic`]); its slots hold the nearest pair
/// granular model.
fn parse_classic_line(kind: ClassicKind, args: &[&str]) -> Result<ContactSpec> {
    let c = parse_classic(kind, args)?;
    let [normal, damping, tangential] = c.slot_equivalents();
    Ok(ContactSpec {
        normal,
        damping,
        tangential,
        rolling: none_spec(),
        twisting: none_spec(),
        heat: none_spec(),
        limit_damping: c.limit_damping,
        synchronized_verlet: false,
        cutoff: None,
        mixed: false,
        classic: Some(c),
    })
}

/// Checks every coefficient against its valid range: each slot's row checks what it reads, in
/// LAMMPS's slot order (the first violation is reported).
pub fn validate(spec: &ContactSpec) -> Result<()> {
    for slot in Slot::ALL {
        let name = &spec.slot(slot).name;
        let Some(row) = lookup(slot, name) else {
            return coeff_err(format!("unknown {} model '{name}'", slot.keyword()));
        };
        (row.validate)(row, spec)?;
    }
    Ok(())
}
