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
pub fn mix_specs(itype: usize, jtype: usize, a: &ContactSpec, b: &ContactSpec) -> Result<ContactSpec> {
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
        limit_damping: a.limit_damping || b.limit_damping,
        cutoff: match (a.cutoff, b.cutoff) {
            (Some(x), Some(y)) => Some(x.max(y)),
            (x, y) => x.or(y),
        },
        mixed: true,
    })
}
