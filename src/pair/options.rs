//! The keywords of `pair_style gnn` after the model file, in one table: the plugin asks the
//! library what a keyword is (a number or a yes/no value) and hands the value over; the library
//! validates and keeps it.

use super::learned::TrustSettings;
use crate::error::{GnnError, Result};

/// How the plugin parses a keyword's value (LAMMPS `utils::numeric` or `utils::logical`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptionKind {
    Number,
    Logical,
}

/// One keyword of `pair_style gnn`.
#[derive(Clone, Copy, Debug)]
pub struct StyleOption {
    pub name: &'static str,
    pub kind: OptionKind,
    /// Only with a learned model (not with `pair_style gnn none`).
    pub learned_only: bool,
}

const fn opt(name: &'static str, kind: OptionKind, learned_only: bool) -> StyleOption {
    StyleOption { name, kind, learned_only }
}

/// Every keyword, in the order the messages list them.
pub const STYLE_OPTIONS: [StyleOption; 8] = [
    opt("cutoff", OptionKind::Number, false),
    opt("margin", OptionKind::Number, true),
    opt("coulomb_tol", OptionKind::Number, true),
    opt("max_ratio", OptionKind::Number, true),
    opt("shadow", OptionKind::Logical, true),
    opt("load_floor", OptionKind::Logical, true),
    opt("threads", OptionKind::Number, true),
    opt("warn_fraction", OptionKind::Number, true),
];

fn names(learned: bool) -> String {
    STYLE_OPTIONS.iter().filter(|o| learned || !o.learned_only).map(|o| o.name).collect::<Vec<_>>().join(", ")
}

/// The keyword `name` for a pair style with (`learned`) or without a model; an unknown keyword
/// is refused with the list of valid ones.
pub fn lookup(name: &str, learned: bool) -> Result<&'static StyleOption> {
    match STYLE_OPTIONS.iter().find(|o| o.name == name) {
        Some(o) if learned || !o.learned_only => Ok(o),
        _ if !learned => Err(GnnError::Coeff(format!("unknown keyword '{name}' for gnn none (valid: {})", names(false)))),
        _ => Err(GnnError::Coeff(format!("unknown keyword '{name}' (valid: {})", names(true)))),
    }
}

/// The values of the keywords other than the trust settings and the thread count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StyleSettings {
    /// Global neighbour cutoff [length] (`pair_style granular X`), None: from the radii.
    pub cutoff: Option<f64>,
    /// The fallback fraction above which the plugin warns.
    pub warn_fraction: f64,
}

impl Default for StyleSettings {
    fn default() -> Self {
        StyleSettings { cutoff: None, warn_fraction: 0.1 }
    }
}

/// Threads of the network's thread pool: None keeps rayon's default.
pub type Threads = Option<usize>;

/// Validates `value` for keyword `o` and stores it.
pub fn apply(o: &StyleOption, value: f64, trust: &mut TrustSettings, settings: &mut StyleSettings, threads: &mut Threads) -> Result<()> {
    let n = o.name;
    if !value.is_finite() || value < 0.0 {
        return Err(GnnError::Coeff(format!("keyword {n} = {value} must be finite and >= 0")));
    }
    let bad = |why: &str| Err(GnnError::Coeff(format!("keyword {n} = {value} must be {why}")));
    match n {
        "cutoff" if value > 0.0 => settings.cutoff = Some(value),
        "cutoff" => return bad("> 0"),
        "margin" => trust.margin = value,
        "coulomb_tol" => trust.coulomb_tol = value,
        "max_ratio" if value >= 1.0 => trust.max_ratio = value,
        "max_ratio" => return bad(">= 1"),
        "shadow" => trust.shadow = value != 0.0,
        "load_floor" => trust.load_floor = value != 0.0,
        "threads" if value >= 1.0 && value.fract() == 0.0 => *threads = Some(value as usize),
        "threads" if value == 0.0 => *threads = None,
        "threads" => return bad("a whole number >= 1"),
        "warn_fraction" if value <= 1.0 => settings.warn_fraction = value,
        "warn_fraction" => return bad("in [0, 1]"),
        other => unreachable!("keyword {other} is in STYLE_OPTIONS but not applied"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_keyword_is_applied_and_unknown_ones_are_refused() {
        for o in &STYLE_OPTIONS {
            let (mut t, mut s, mut th) = (TrustSettings::default(), StyleSettings::default(), None);
            apply(o, 1.0, &mut t, &mut s, &mut th).unwrap();
            assert!(lookup(o.name, true).is_ok());
            assert_eq!(lookup(o.name, false).is_ok(), !o.learned_only);
        }
        assert_eq!(lookup("margin", false).unwrap_err().to_string(), "unknown keyword 'margin' for gnn none (valid: cutoff)");
        assert_eq!(
            lookup("x", true).unwrap_err().to_string(),
            "unknown keyword 'x' (valid: cutoff, margin, coulomb_tol, max_ratio, shadow, load_floor, threads, warn_fraction)"
        );
        let (mut t, mut s, mut th) = (TrustSettings::default(), StyleSettings::default(), None);
        let o = lookup("max_ratio", true).unwrap();
        assert_eq!(apply(o, 0.5, &mut t, &mut s, &mut th).unwrap_err().to_string(), "keyword max_ratio = 0.5 must be >= 1");
        assert_eq!(apply(o, -1.0, &mut t, &mut s, &mut th).unwrap_err().to_string(), "keyword max_ratio = -1 must be finite and >= 0");
    }
}
