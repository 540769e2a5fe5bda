//! The keywords of `pair_style gnn` after the model file, in one table: the plugin asks the
//! library what a keyword is (a number or a yes/no value) and hands the value over; the library
//! validates and keeps it.

use super::implicit::ImplicitSettings;
use super::learned::TrustSettings;
use crate::error::{GnnError, Result};

/// How the plugin parses a keyword's value (LAMMPS `utils::numeric` or `utils::logical`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptionKind {
    Number,
    Logical,
}

/// The values a keyword accepts (one statement per keyword, so that every wrong value of it
/// gets the same message).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Valid {
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// Finite and >= 1.
    AtLeastOne,
    /// A whole number >= 1.
    Count,
    /// In [0, 1].
    Fraction,
    /// In [0, 0.5]: a band below a limit, as a fraction of it, that stays clear of the contacts
    /// far from the limit.
    HalfFraction,
    /// A whole number from 1 to the cores of the machine, or 0 (rayon's default).
    Threads,
    /// yes or no (the plugin's `utils::logical` gives 1 or 0).
    Logical,
}

impl Valid {
    /// Whether `value` is valid, and else what it must be.
    fn check(self, value: f64) -> std::result::Result<(), String> {
        let ok = value.is_finite()
            && match self {
                Valid::Positive => value > 0.0,
                Valid::NonNegative => value >= 0.0,
                Valid::AtLeastOne => value >= 1.0,
                Valid::Count => value >= 1.0 && value.fract() == 0.0,
                Valid::Fraction => (0.0..=1.0).contains(&value),
                Valid::HalfFraction => (0.0..=0.5).contains(&value),
                Valid::Threads => value >= 0.0 && value.fract() == 0.0 && value <= cores() as f64,
                Valid::Logical => value == 0.0 || value == 1.0,
            };
        if ok {
            return Ok(());
        }
        Err(match self {
            Valid::Positive => "finite and > 0".into(),
            Valid::NonNegative => "finite and >= 0".into(),
            Valid::AtLeastOne => "finite and >= 1".into(),
            Valid::Count => "a whole number >= 1".into(),
            Valid::Fraction => "in [0, 1]".into(),
            Valid::HalfFraction => "in [0, 0.5]".into(),
            Valid::Threads => format!("a whole number from 1 to {} (the cores of this machine), or 0 for the default", cores()),
            Valid::Logical => "yes or no".into(),
        })
    }
}

/// The cores this process may use.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// One keyword of `pair_style gnn`.
#[derive(Clone, Copy, Debug)]
pub struct StyleOption {
    pub name: &'static str,
    pub kind: OptionKind,
    /// Only with a learned model (not with `pair_style gnn none`).
    pub learned_only: bool,
    pub valid: Valid,
}

const fn opt(name: &'static str, kind: OptionKind, learned_only: bool, valid: Valid) -> StyleOption {
    StyleOption { name, kind, learned_only, valid }
}

/// Every keyword, in the order the messages list them.
pub const STYLE_OPTIONS: [StyleOption; 18] = [
    opt("cutoff", OptionKind::Number, false, Valid::Positive),
    opt("implicit", OptionKind::Logical, false, Valid::Logical),
    opt("implicit_tol", OptionKind::Number, false, Valid::Positive),
    opt("implicit_iter", OptionKind::Number, false, Valid::Count),
    opt("implicit_damping", OptionKind::Number, false, Valid::Fraction),
    opt("implicit_filter", OptionKind::Number, false, Valid::NonNegative),
    opt("implicit_friction", OptionKind::Number, false, Valid::NonNegative),
    opt("margin", OptionKind::Number, true, Valid::NonNegative),
    opt("coulomb_tol", OptionKind::Number, true, Valid::NonNegative),
    opt("max_ratio", OptionKind::Number, true, Valid::AtLeastOne),
    opt("shadow", OptionKind::Logical, true, Valid::Logical),
    opt("load_floor", OptionKind::Logical, true, Valid::Logical),
    opt("blend", OptionKind::Number, true, Valid::NonNegative),
    opt("blend_floor", OptionKind::Number, true, Valid::NonNegative),
    opt("slip", OptionKind::Logical, true, Valid::Logical),
    opt("slip_band", OptionKind::Number, true, Valid::HalfFraction),
    opt("threads", OptionKind::Number, true, Valid::Threads),
    opt("warn_fraction", OptionKind::Number, true, Valid::Fraction),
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
    /// `implicit yes`: the linearly implicit step of [`super::implicit`].
    pub implicit: bool,
    /// `implicit_tol`, `implicit_iter`, `implicit_damping`, `implicit_filter`, `implicit_friction`.
    pub implicit_solve: ImplicitSettings,
}

impl Default for StyleSettings {
    fn default() -> Self {
        StyleSettings { cutoff: None, warn_fraction: 0.1, implicit: false, implicit_solve: ImplicitSettings::default() }
    }
}

/// Threads of the network's thread pool: None keeps rayon's default.
pub type Threads = Option<usize>;

/// Validates `value` for keyword `o` (its [`Valid`]) and stores it.
pub fn apply(o: &StyleOption, value: f64, trust: &mut TrustSettings, settings: &mut StyleSettings, threads: &mut Threads) -> Result<()> {
    o.valid.check(value).map_err(|why| GnnError::Coeff(format!("keyword {} = {value} must be {why}", o.name)))?;
    match o.name {
        "cutoff" => settings.cutoff = Some(value),
        "margin" => trust.margin = value,
        "coulomb_tol" => trust.coulomb_tol = value,
        "max_ratio" => trust.max_ratio = value,
        "shadow" => trust.shadow = value != 0.0,
        "load_floor" => trust.load_floor = value != 0.0,
        "blend" => trust.blend = value,
        "blend_floor" => trust.blend_floor = value,
        "slip" => trust.slip = value != 0.0,
        "slip_band" => trust.slip_band = value,
        "threads" => *threads = (value >= 1.0).then_some(value as usize),
        "warn_fraction" => settings.warn_fraction = value,
        "implicit" => settings.implicit = value != 0.0,
        "implicit_tol" => settings.implicit_solve.tol = value,
        "implicit_iter" => settings.implicit_solve.max_iter = value.min(1e9) as usize,
        "implicit_damping" => settings.implicit_solve.damping = value,
        "implicit_filter" => settings.implicit_solve.filter = value,
        "implicit_friction" => settings.implicit_solve.friction = value,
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
            let v = if matches!(o.valid, Valid::HalfFraction) { 0.5 } else { 1.0 };
            apply(o, v, &mut t, &mut s, &mut th).unwrap();
            assert!(lookup(o.name, true).is_ok());
            assert_eq!(lookup(o.name, false).is_ok(), !o.learned_only);
        }
        assert_eq!(lookup("margin", false).unwrap_err().to_string(), "unknown keyword 'margin' for gnn none (valid: cutoff, implicit, implicit_tol, implicit_iter, implicit_damping, implicit_filter, implicit_friction)");
        assert_eq!(
            lookup("x", true).unwrap_err().to_string(),
            "unknown keyword 'x' (valid: cutoff, implicit, implicit_tol, implicit_iter, implicit_damping, implicit_filter, implicit_friction, margin, coulomb_tol, max_ratio, shadow, load_floor, blend, blend_floor, slip, slip_band, threads, warn_fraction)"
        );
        let (mut t, mut s, mut th) = (TrustSettings::default(), StyleSettings::default(), None);
        let o = lookup("max_ratio", true).unwrap();
        // every wrong value of a keyword gets the same message
        for v in [0.5, 0.0, -1.0, f64::NAN] {
            assert_eq!(apply(o, v, &mut t, &mut s, &mut th).unwrap_err().to_string(), format!("keyword max_ratio = {v} must be finite and >= 1"));
        }
        // slip_band: at most half the Coulomb limit
        let o = lookup("slip_band", true).unwrap();
        apply(o, 0.5, &mut t, &mut s, &mut th).unwrap();
        assert_eq!(t.slip_band, 0.5);
        assert_eq!(apply(o, 0.6, &mut t, &mut s, &mut th).unwrap_err().to_string(), "keyword slip_band = 0.6 must be in [0, 0.5]");
        // implicit_iter: a count (1.5 iterations is not one)
        let o = lookup("implicit_iter", false).unwrap();
        apply(o, 25.0, &mut t, &mut s, &mut th).unwrap();
        assert_eq!(s.implicit_solve.max_iter, 25);
        for v in [1.5, 0.0, f64::INFINITY] {
            assert_eq!(apply(o, v, &mut t, &mut s, &mut th).unwrap_err().to_string(), format!("keyword implicit_iter = {v} must be a whole number >= 1"));
        }
        // threads: bounded by the cores (a huge pool takes minutes to start)
        let o = lookup("threads", true).unwrap();
        let n = cores();
        apply(o, n as f64, &mut t, &mut s, &mut th).unwrap();
        assert_eq!(th, Some(n));
        apply(o, 0.0, &mut t, &mut s, &mut th).unwrap();
        assert_eq!(th, None);
        for v in [(n + 1) as f64, 100000.0, 1.5, -1.0] {
            let e = apply(o, v, &mut t, &mut s, &mut th).unwrap_err().to_string();
            assert_eq!(e, format!("keyword threads = {v} must be a whole number from 1 to {n} (the cores of this machine), or 0 for the default"));
        }
    }
}
