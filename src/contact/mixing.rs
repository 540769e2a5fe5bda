//! Mixing of two type's specs into the spec of the mixed pair (i, j), as LAMMPS
//! `GranularModel::mix_coeffs` does: every slot must name the same sub-model; coefficients mix
//! by the rule its row declares ([`Mix`]): geometrically, except hertz/material's modulus
//! (effective modulus E* of the two materials); a `NULL` (mindlin's stiffness) stays NULL if
//! either side is NULL.

use super::normal::effective_youngs_modulus;
use super::registry::{lookup, Mix, SubModelInfo};
use super::spec::{Coeff, ContactSpec, Slot, SubModelSpec};
use crate::error::{GnnError, Result};

fn mix_geom(a: f64, b: f64) -> f64 {
    (a * b).sqrt()
}

/// Mixes one slot's coefficients (the same sub-model on both sides) by its row's rule; a name
/// not in the table mixes geometrically.
fn mix_slot(slot: Slot, a: &SubModelSpec, b: &SubModelSpec) -> SubModelSpec {
    let mut coeffs: Vec<Coeff> = a
        .coeffs
        .iter()
        .zip(&b.coeffs)
        .map(|(x, y)| match (x, y) {
            (Coeff::Value(x), Coeff::Value(y)) => Coeff::Value(mix_geom(*x, *y)),
            _ => Coeff::Null,
        })
        .collect();
    if let Some(SubModelInfo { mix: Mix::EffectiveModulus { modulus, poisson }, .. }) = lookup(slot, &a.name) {
        let v = |s: &SubModelSpec, k: usize| s.coeffs[k].value();
        coeffs[*modulus] = Coeff::Value(effective_youngs_modulus(v(a, *modulus), v(b, *modulus), v(a, *poisson), v(b, *poisson)));
    }
    SubModelSpec { name: a.name.clone(), coeffs }
}

/// Mixes the specs of types `itype` (`a`) and `jtype` (`b`).
///
/// A classic law mixes only with the same law (kind and coefficients), which the pair then
/// takes: the classic pair styles have one set of coefficients, and no rule of theirs says how
/// two would combine.
pub fn mix_specs(itype: usize, jtype: usize, a: &ContactSpec, b: &ContactSpec) -> Result<ContactSpec> {
    if a.classic.is_some() || b.classic.is_some() {
        if a.classic.as_ref().map(|c| c.resolve()) == b.classic.as_ref().map(|c| c.resolve()) {
            return Ok(ContactSpec { mixed: true, ..a.clone() });
        }
        let name = |s: &ContactSpec| s.classic.as_ref().map_or_else(|| "a pair granular model".to_string(), |c| format!("'{}'", c.to_args()));
        return Err(GnnError::Mixing(format!(
            "types {itype} and {jtype} have different laws ({} vs {}); a classic law mixes only with the same law: \
             set pair_coeff {itype} {jtype} explicitly",
            name(a),
            name(b)
        )));
    }
    for slot in Slot::ALL {
        let (sa, sb) = (a.slot(slot), b.slot(slot));
        if sa.name != sb.name {
            return Err(GnnError::Mixing(format!(
                "granular models of types {itype} and {jtype} differ in the {} slot ({} vs {}) and cannot be mixed: \
                 set pair_coeff {itype} {jtype} explicitly",
                slot.keyword(),
                sa.name,
                sb.name
            )));
        }
    }
    Ok(ContactSpec {
        normal: mix_slot(Slot::Normal, &a.normal, &b.normal),
        damping: mix_slot(Slot::Damping, &a.damping, &b.damping),
        tangential: mix_slot(Slot::Tangential, &a.tangential, &b.tangential),
        rolling: mix_slot(Slot::Rolling, &a.rolling, &b.rolling),
        twisting: mix_slot(Slot::Twisting, &a.twisting, &b.twisting),
        heat: mix_slot(Slot::Heat, &a.heat, &b.heat),
        limit_damping: a.limit_damping || b.limit_damping,
        // pair granular's mixing leaves it off, even when both types have it (the wheel's
        // GranularModel::mix_coeffs)
        synchronized_verlet: false,
        cutoff: match (a.cutoff, b.cutoff) {
            (Some(x), Some(y)) => Some(x.max(y)),
            (x, y) => x.or(y),
        },
        mixed: true,
        classic: None,
    })
}
