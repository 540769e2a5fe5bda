//! What a `pair_coeff` line says: the sub-model chosen for each slot with its raw coefficients,
//! before mixing and resolution. Mixing works on specs, as LAMMPS mixes raw coefficients.

use super::classic::ClassicSpec;

/// A raw coefficient: a number, or `NULL` (allowed only where LAMMPS allows it: mindlin k_t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coeff {
    Value(f64),
    Null,
}

impl Coeff {
    /// The numeric value; `NULL` is only accepted where the parser allowed it, so callers that
    /// reach here with `Null` treat it as a programming error and get NaN.
    pub fn value(self) -> f64 {
        match self {
            Coeff::Value(v) => v,
            Coeff::Null => f64::NAN,
        }
    }
}

/// The slots of a granular contact model, in LAMMPS's order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    Normal,
    Damping,
    Tangential,
    Rolling,
    Twisting,
    /// Heat conduction (LAMMPS's `heat` keyword): no force, a heat flow between the particles.
    Heat,
}

impl Slot {
    pub const ALL: [Slot; 6] = [Slot::Normal, Slot::Damping, Slot::Tangential, Slot::Rolling, Slot::Twisting, Slot::Heat];

    pub fn keyword(self) -> &'static str {
        match self {
            Slot::Normal => "normal",
            Slot::Damping => "damping",
            Slot::Tangential => "tangential",
            Slot::Rolling => "rolling",
            Slot::Twisting => "twisting",
            Slot::Heat => "heat",
        }
    }
}

/// One slot's choice: the sub-model keyword and its coefficients in input order.
#[derive(Clone, Debug, PartialEq)]
pub struct SubModelSpec {
    pub name: String,
    pub coeffs: Vec<Coeff>,
}

/// A complete contact-model specification for one type pair.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSpec {
    pub normal: SubModelSpec,
    pub damping: SubModelSpec,
    pub tangential: SubModelSpec,
    pub rolling: SubModelSpec,
    pub twisting: SubModelSpec,
    /// Heat conduction between the particles (`none`, `radius`, `area`).
    pub heat: SubModelSpec,
    /// `limit_damping`: clamp the total normal force at zero (no attraction from damping).
    pub limit_damping: bool,
    /// `synchronized_verlet`: the normal of the half step (Vyas et al. 2025, Comput. Phys.
    /// Commun. 109524), [`super::geometry::GeometryNeeds::half_step_normal`].
    pub synchronized_verlet: bool,
    /// Per-pair `cutoff` keyword value, if given.
    pub cutoff: Option<f64>,
    /// True when `normal` holds mixed coefficients (hertz/material then stores E* itself).
    pub mixed: bool,
    /// A classic law (`classic/hooke` ...), which computes the forces; the slots then hold
    /// its nearest pair granular model ([`ClassicSpec::slot_equivalents`]) for what reads them.
    pub classic: Option<ClassicSpec>,
}

impl ContactSpec {
    pub fn slot(&self, slot: Slot) -> &SubModelSpec {
        match slot {
            Slot::Normal => &self.normal,
            Slot::Damping => &self.damping,
            Slot::Tangential => &self.tangential,
            Slot::Rolling => &self.rolling,
            Slot::Twisting => &self.twisting,
            Slot::Heat => &self.heat,
        }
    }

    /// The specification as a `pair_coeff` argument string (for logs and model files).
    pub fn to_args(&self) -> String {
        if let Some(c) = &self.classic {
            return c.to_args();
        }
        let mut out = Vec::new();
        for slot in Slot::ALL {
            let s = self.slot(slot);
            // heat is optional and new: a model without it reads as it did before
            if slot == Slot::Heat && s.name == "none" {
                continue;
            }
            if slot != Slot::Normal {
                out.push(slot.keyword().to_string());
            }
            out.push(s.name.clone());
            for c in &s.coeffs {
                out.push(match c {
                    Coeff::Value(v) => format!("{v}"),
                    Coeff::Null => "NULL".into(),
                });
            }
        }
        if self.limit_damping {
            out.push("limit_damping".into());
        }
        if self.synchronized_verlet {
            out.push("synchronized_verlet".into());
        }
        if let Some(c) = self.cutoff {
            out.push(format!("cutoff {c}"));
        }
        out.join(" ")
    }
}
