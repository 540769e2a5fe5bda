//! The material coefficients of a deck against the ranges a model was trained on
//! (`ModelMeta::trained_ranges`). The network does not take nu, e or mu as inputs: they are
//! those of its training data, so a type pair whose nu, e or mu lies outside the trained ranges
//! would get learned forces of another material. Such a pair never takes a learned force (it
//! falls back, counted as outside the envelope), and init warns naming the type pairs,
//! coefficients and ranges. E and the radii are not compared: the features scale them out
//! exactly (F_s and v_s = sqrt(F_s R / m) carry E*, and Mindlin's k_t and every damping law are
//! E* times functions of nu, e and the dimensionless state; `crate::model::features`), so a
//! stiffer material at the same dimensionless state is the same input, and where its states
//! differ (smaller overlaps, slower relative motion) the envelope and the accuracy floor judge
//! them.

use super::table::TypePairTable;
use crate::model::features::MaterialInput;
use crate::contact::normal::NormalModel;
use crate::contact::ContactModel;
use std::collections::BTreeMap;

/// Relative tolerance of the comparison (the ranges are those of the training runs' decks).
const TOL: f64 = 1e-9;

/// The coefficients of `m` that a trained range can speak for, those a model may take as
/// inputs (`MaterialInput::coefficient_of`): nu of hertz/material, the restitution coefficient
/// of the tsuji and coeff_restitution damping, mu (E is scaled out: module docs).
fn coefficients(m: &ContactModel) -> Vec<(&'static str, f64)> {
    [MaterialInput::Poisson, MaterialInput::Restitution, MaterialInput::Friction].into_iter().filter_map(|i| i.coefficient_of(m).ok().map(|v| (i.coefficient(), v))).collect()
}

/// The type pairs (i <= j, 1-based) of `table` with a coefficient outside `ranges`, and for each
/// the coefficients and their ranges, e.g. `e = 0.9 (trained 0.5 to 0.5)`. A coefficient without
/// a recorded range is not compared.
pub fn outside_trained_ranges(table: &TypePairTable, ranges: &BTreeMap<String, [f64; 2]>) -> Vec<(usize, usize, Vec<String>)> {
    let n = table.ntypes();
    let mut out = vec![];
    for i in 1..=n {
        for j in i..=n {
            let Some(m) = table.model(i, j) else { continue };
            let bad: Vec<String> = coefficients(m)
                .into_iter()
                .filter_map(|(k, v)| {
                    let [lo, hi] = *ranges.get(k)?;
                    let w = TOL * lo.abs().max(hi.abs());
                    (!(v >= lo - w && v <= hi + w)).then(|| format!("{k} = {v} (trained {lo} to {hi})"))
                })
                .collect();
            if !bad.is_empty() {
                out.push((i, j, bad));
            }
        }
    }
    out
}

/// The type pairs (i <= j) of `table` whose normal model is cohesive (dmt, jkr) while the
/// model's training data had no cohesion (`trained_cohesive` false), as
/// [`outside_trained_ranges`] gives them: the network never saw adhesion (nor, for JKR, contacts
/// beyond touching), so such a pair takes the analytic force.
pub fn cohesive_outside_training(table: &TypePairTable, trained_cohesive: bool) -> Vec<(usize, usize, Vec<String>)> {
    let n = table.ntypes();
    let mut out = vec![];
    if trained_cohesive {
        return out;
    }
    for i in 1..=n {
        for j in i..=n {
            let Some(m) = table.model(i, j) else { continue };
            if let NormalModel::Dmt { cohesion, .. } | NormalModel::Jkr { cohesion, .. } = m.normal {
                out.push((i, j, vec![format!("{} cohesion gamma = {cohesion} (trained without cohesion)", m.normal.name())]));
            }
        }
    }
    out
}

/// The type pairs (both orders) that never take a learned force; empty by default (none).
#[derive(Clone, Debug, Default)]
pub struct TypePairMask {
    /// ntypes + 1 (types are 1-based), and one flag per (i, j) at i * side + j.
    side: usize,
    outside: Vec<bool>,
}

impl TypePairMask {
    /// The mask of the pairs in `outside` (from [`outside_trained_ranges`]); no storage when
    /// there are none.
    pub fn new(ntypes: usize, outside: &[(usize, usize, Vec<String>)]) -> TypePairMask {
        if outside.is_empty() {
            return TypePairMask::default();
        }
        let side = ntypes + 1;
        let mut v = vec![false; side * side];
        for &(i, j, _) in outside {
            v[i * side + j] = true;
            v[j * side + i] = true;
        }
        TypePairMask { side, outside: v }
    }

    /// Whether types (i, j) are outside (1-based).
    #[inline(always)]
    pub fn contains(&self, i: usize, j: usize) -> bool {
        !self.outside.is_empty() && self.outside[i * self.side + j]
    }
}

/// The material inputs of a model (`crate::model::features::MaterialInput`) for every type
/// pair, both orders; no storage for a model without them.
#[derive(Clone, Debug, Default)]
pub struct TypePairInputs {
    side: usize,
    n: usize,
    values: Vec<[f64; MaterialInput::ALL.len()]>,
}

impl TypePairInputs {
    /// The values of `inputs` for every type pair of `table`, and the pairs whose law has no
    /// value for one of them (with why, as [`outside_trained_ranges`] gives its pairs): those
    /// never take a learned force.
    pub fn new(table: &TypePairTable, inputs: &[MaterialInput]) -> (TypePairInputs, Vec<(usize, usize, Vec<String>)>) {
        if inputs.is_empty() {
            return (TypePairInputs::default(), vec![]);
        }
        let n = table.ntypes();
        let side = n + 1;
        let mut values = vec![[0.0; MaterialInput::ALL.len()]; side * side];
        let mut without = vec![];
        for i in 1..=n {
            for j in i..=n {
                let Some(m) = table.model(i, j) else { continue };
                let mut v = [0.0; MaterialInput::ALL.len()];
                let mut why = vec![];
                for (k, input) in inputs.iter().enumerate() {
                    match input.value(m) {
                        Ok(x) => v[k] = x,
                        Err(e) => why.push(format!("the model takes {} as an input, and {e}", input.coefficient())),
                    }
                }
                values[i * side + j] = v;
                values[j * side + i] = v;
                if !why.is_empty() {
                    without.push((i, j, why));
                }
            }
        }
        (TypePairInputs { side, n: inputs.len(), values }, without)
    }

    /// Writes the inputs of types (i, j) (1-based) into `out` (length: the model's inputs).
    #[inline(always)]
    pub fn write(&self, i: usize, j: usize, out: &mut [f64]) {
        if self.n > 0 {
            out[..self.n].copy_from_slice(&self.values[i * self.side + j][..self.n]);
        }
    }
}

/// Adds the type pairs of `more` to `outside` (both as [`outside_trained_ranges`] gives them),
/// a pair already there taking the new reasons after its own.
pub fn add_reasons(outside: &mut Vec<(usize, usize, Vec<String>)>, more: Vec<(usize, usize, Vec<String>)>) {
    for (i, j, why) in more {
        match outside.iter_mut().find(|(a, b, _)| (*a, *b) == (i, j)) {
            Some((_, _, w)) => w.extend(why),
            None => outside.push((i, j, why)),
        }
    }
}

/// The warning text, or None when every pair is inside.
pub fn describe(outside: &[(usize, usize, Vec<String>)], coarse: bool) -> Option<String> {
    (!outside.is_empty()).then(|| {
        let pairs: Vec<String> = outside.iter().map(|(i, j, b)| format!("{i}-{j}: {}", b.join(", "))).collect();
        let what = if coarse { "take the clamped network force (a coarse-step model has no analytic fallback at its timestep)" } else { "fall back to the analytic law" };
        format!("type pairs with coefficients outside the ranges the model was trained on {what}: {}", pairs.join("; "))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::parse::parse_pair_coeff;

    fn table(coeffs: &[(usize, usize, &str)]) -> TypePairTable {
        let mut t = TypePairTable::new(2);
        for &(i, j, c) in coeffs {
            let words: Vec<&str> = c.split_whitespace().collect();
            t.set(i, i, j, j, &parse_pair_coeff(&words).unwrap()).unwrap();
        }
        t.init(false).unwrap();
        t
    }

    #[test]
    fn a_pair_outside_a_trained_range_is_named_with_its_coefficient_and_range() {
        let ranges: BTreeMap<String, [f64; 2]> = [("E", [1e7, 1e7]), ("nu", [0.3, 0.3]), ("e", [0.5, 0.5]), ("mu", [0.1, 0.5])].iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let law = |big_e: f64, e: f64, nu: f64, mu: f64| format!("hertz/material {big_e} {e} {nu} damping coeff_restitution tangential mindlin NULL 1.0 {mu}");
        // 2-2: e outside, mu inside; 1-2: glass's E, which the features scale out, is not compared
        let (a, b, glass) = (law(1e7, 0.5, 0.3, 0.5), law(1e7, 0.9, 0.3, 0.3), law(7e10, 0.5, 0.3, 0.5));
        let t = table(&[(1, 1, a.as_str()), (2, 2, b.as_str()), (1, 2, glass.as_str())]);
        let out = outside_trained_ranges(&t, &ranges);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!((out[0].0, out[0].1), (2, 2));
        assert_eq!(out[0].2, vec!["e = 0.9 (trained 0.5 to 0.5)".to_string()], "mu 0.3 lies inside [0.1, 0.5]");
        // nu is compared (it sets k_t / k_n, which the features do not scale out)
        let soft_nu = law(7e10, 0.5, 0.45, 0.5);
        let out_nu = outside_trained_ranges(&table(&[(1, 1, a.as_str()), (2, 2, soft_nu.as_str()), (1, 2, a.as_str())]), &ranges);
        assert_eq!(out_nu, vec![(2, 2, vec!["nu = 0.45 (trained 0.3 to 0.3)".to_string()])]);
        let u = TypePairMask::new(2, &out);
        assert!(u.contains(2, 2) && !u.contains(1, 1) && !u.contains(1, 2) && !u.contains(2, 1));
        assert!(!TypePairMask::new(2, &[]).contains(2, 2));
        let msg = describe(&out, false).unwrap();
        assert!(msg.contains("2-2: e = 0.9 (trained 0.5 to 0.5)") && msg.contains("fall back"), "{msg}");
        // no ranges recorded (a file written before they were): nothing is compared
        assert!(outside_trained_ranges(&t, &BTreeMap::new()).is_empty());
        assert!(describe(&[], false).is_none());
    }

    #[test]
    fn every_type_pair_gets_its_laws_material_inputs_and_a_law_without_one_is_named() {
        use crate::model::features::restitution_damping_ratio;
        let a = "hertz/material 1e7 0.3 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
        let b = "hertz/material 1e7 0.9 0.25 damping tsuji tangential mindlin NULL 1.0 0.2";
        let c = "hertz/material 1e7 0.5 0.3 damping mass_velocity tangential mindlin NULL 1.0 0.5";
        let t = table(&[(1, 1, a), (2, 2, b), (1, 2, c)]);
        let (inputs, without) = TypePairInputs::new(&t, &[MaterialInput::Restitution, MaterialInput::Friction]);
        let got = |i, j| {
            let mut v = [f64::NAN; 2];
            inputs.write(i, j, &mut v);
            v
        };
        assert_eq!(got(1, 1), [restitution_damping_ratio(0.3), 0.5]);
        assert_eq!(got(2, 2), [restitution_damping_ratio(0.9), 0.2]);
        assert_eq!(got(2, 1), got(1, 2), "both orders");
        assert_eq!(without, vec![(1, 2, vec!["the model takes e as an input, and damping mass_velocity has no restitution coefficient".to_string()])]);
        // a model without material inputs writes nothing and names no pair
        let (none, w) = TypePairInputs::new(&t, &[]);
        let mut v: [f64; 0] = [];
        none.write(1, 2, &mut v);
        assert!(w.is_empty());
    }

    #[test]
    fn a_cohesive_pair_under_a_model_trained_without_cohesion_never_takes_a_learned_force() {
        let hertz = "hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5";
        let jkr = "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5";
        let t = table(&[(1, 1, hertz), (2, 2, jkr), (1, 2, hertz)]);
        let out = cohesive_outside_training(&t, false);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!((out[0].0, out[0].1), (2, 2));
        assert_eq!(out[0].2, vec!["jkr cohesion gamma = 2 (trained without cohesion)".to_string()]);
        assert!(TypePairMask::new(2, &out).contains(2, 2));
        assert!(cohesive_outside_training(&t, true).is_empty());
    }
}
