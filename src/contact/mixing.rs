//! Mixing of two type's specs into the spec of the mixed pair (i, j), as LAMMPS
//! `GranularModel::mix_coeffs` does: every slot must name the same sub-model; coefficients mix
//! geometrically, except hertz/material's modulus (effective modulus E* of the two materials)
//! and mindlin's `NULL` stiffness (stays NULL if either side is NULL).

use super::normal::effective_youngs_modulus;
use super::spec::{Coeff, ContactSpec, Slot, SubModelSpec};
use crate::error::{GnnError, Result};

fn mix_geom(a: f64, b: f64) -> f64 {
    (a * b).sqrt()
}

fn mix_plain(a: &SubModelSpec, b: &SubModelSpec) -> SubModelSpec {
    let coeffs = a
        .coeffs
        .iter()
        .zip(&b.coeffs)
        .map(|(x, y)| match (x, y) {
            (Coeff::Value(x), Coeff::Value(y)) => Coeff::Value(mix_geom(*x, *y)),
            _ => Coeff::Null,
        })
        .collect();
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
    let normal = if a.normal.name == "hertz/material" {
        let (ea, da, na) = (a.normal.coeffs[0].value(), a.normal.coeffs[1].value(), a.normal.coeffs[2].value());
        let (eb, db, nb) = (b.normal.coeffs[0].value(), b.normal.coeffs[1].value(), b.normal.coeffs[2].value());
        SubModelSpec {
            name: a.normal.name.clone(),
            coeffs: vec![
                Coeff::Value(effective_youngs_modulus(ea, eb, na, nb)),
                Coeff::Value(mix_geom(da, db)),
                Coeff::Value(mix_geom(na, nb)),
            ],
        }
    } else {
        mix_plain(&a.normal, &b.normal)
    };
    Ok(ContactSpec {
        normal,
        damping: mix_plain(&a.damping, &b.damping),
        tangential: mix_plain(&a.tangential, &b.tangential),
        rolling: mix_plain(&a.rolling, &b.rolling),
        twisting: mix_plain(&a.twisting, &b.twisting),
        limit_damping: a.limit_damping || b.limit_damping,
        cutoff: match (a.cutoff, b.cutoff) {
            (Some(x), Some(y)) => Some(x.max(y)),
            (x, y) => x.or(y),
        },
        mixed: true,
    })
}
