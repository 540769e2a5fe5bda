//! A resolved contact model of one type pair: one sub-model per slot, ready to evaluate, built
//! by the rows of [`super::registry::SUB_MODELS`] that the spec names.

use super::classic::ClassicLaw;
use super::damping::DampingModel;
use super::geometry::{contact_geometry, ContactGeometry, GeometryNeeds, PairState, Separation};
use super::normal::NormalModel;
use super::registry::{lookup, Resolve, SubModelInfo};
use super::rolling::RollingModel;
use super::spec::{ContactSpec, Slot};
use super::tangential::TangentialModel;
use super::twisting::TwistingModel;
use crate::error::{coeff_err, Result};

/// The slots of a granular contact (LAMMPS `GranularModel`), resolved to parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactModel {
    pub normal: NormalModel,
    pub damping: DampingModel,
    pub tangential: TangentialModel,
    pub rolling: RollingModel,
    pub twisting: TwistingModel,
    pub limit_damping: bool,
    /// What the slots need from the geometry: the contact radius a = sqrt(R_eff delta), the
    /// contact-point lever of LIGGGHTS's friction law.
    pub geometry: GeometryNeeds,
    /// History values per contact, summed over the slots' rows.
    history_len: usize,
    /// A classic law (`classic/hooke` ...), which then computes the forces in its own
    /// arithmetic ([`ClassicLaw::contact`]); the slots hold its nearest pair granular model, for
    /// what reads them (stable timestep, force scale, friction coefficient).
    pub classic: Option<ClassicLaw>,
    /// Where each slot's history values start, in slot order (LAMMPS's `history_index`): slot k
    /// holds `history[history_at[k]..history_at[k + 1]]`.
    history_at: [usize; 6],
}

/// The row of the sub-model that `spec` names in `slot`.
fn row(spec: &ContactSpec, slot: Slot) -> Result<&'static SubModelInfo> {
    let name = &spec.slot(slot).name;
    match lookup(slot, name) {
        Some(row) => Ok(row),
        None => coeff_err(format!("unknown {} model '{name}'", slot.keyword())),
    }
}

impl ContactModel {
    /// Resolves a (validated) spec into kernel parameters, slot by slot in LAMMPS's order.
    pub fn from_spec(spec: &ContactSpec) -> Result<ContactModel> {
        // lookup(slot, ..) only returns rows of that slot, so each match has one arm that applies
        let mismatch = || -> ! { unreachable!("registry::lookup returned a row of another slot") };
        let n = row(spec, Slot::Normal)?;
        let normal = match n.resolve { Resolve::Normal { build, .. } => build(spec), _ => mismatch() };
        let d = row(spec, Slot::Damping)?;
        let damping = match d.resolve { Resolve::Damping(build) => build(&normal), _ => mismatch() };
        let t = row(spec, Slot::Tangential)?;
        let tangential = match t.resolve { Resolve::Tangential(build) => build(t, &spec.tangential.coeffs, &normal)?, _ => mismatch() };
        let r = row(spec, Slot::Rolling)?;
        let rolling = match r.resolve { Resolve::Rolling(build) => build(&spec.rolling.coeffs), _ => mismatch() };
        let w = row(spec, Slot::Twisting)?;
        let twisting = match w.resolve { Resolve::Twisting(build) => build(&spec.twisting.coeffs), _ => mismatch() };
        let rows = [n, d, t, r, w];
        let mut history_at = [0; 6];
        for (k, r) in rows.iter().enumerate() {
            history_at[k + 1] = history_at[k] + r.history_len;
        }
        // a model in contact beyond touching keeps its flag as its normal slot's history
        debug_assert_eq!(normal.beyond_contact(), n.history_len == 1);
        let geometry = GeometryNeeds {
            contact_radius: rows.iter().any(|r| r.needs.contact_radius),
            contact_point_lever: rows.iter().any(|r| r.needs.contact_point_lever),
        };
        Ok(ContactModel {
            normal,
            damping,
            tangential,
            rolling,
            twisting,
            limit_damping: spec.limit_damping,
            geometry,
            history_len: history_at[5],
            history_at,
            classic: spec.classic.as_ref().map(|c| c.resolve()),
        })
    }

    /// History values per contact that this model uses.
    #[inline(always)]
    pub fn history_len(&self) -> usize {
        self.history_len
    }

    /// The history values of `slot` among the contact's `history` (this model's
    /// [`ContactModel::history_len`] values or more).
    #[inline(always)]
    pub fn slot_history<'h>(&self, slot: Slot, history: &'h mut [f64]) -> &'h mut [f64] {
        let k = slot as usize;
        &mut history[self.history_at[k]..self.history_at[k + 1]]
    }

    /// Read-only [`ContactModel::slot_history`].
    #[inline(always)]
    pub fn slot_history_ref<'h>(&self, slot: Slot, history: &'h [f64]) -> &'h [f64] {
        let k = slot as usize;
        &history[self.history_at[k]..self.history_at[k + 1]]
    }

    /// Whether the pair of separation `sep` and stored `history` is in contact: overlapping, or
    /// for a model in contact beyond touching (JKR) whose flag says the pair was in contact at
    /// the previous call, closer than the pull-off distance. A model without that flag reads no
    /// history (`history` may then be empty).
    #[inline(always)]
    pub fn in_contact(&self, sep: &Separation, history: &[f64]) -> bool {
        if !self.normal.beyond_contact() {
            return sep.touching();
        }
        self.normal.touches(sep, history[self.history_at[0]] != 0.0)
    }

    /// Records in `history` that the pair is in contact at this call (the flag that
    /// [`ContactModel::in_contact`] reads at the next one; nothing for other models).
    #[inline(always)]
    pub fn mark_in_contact(&self, history: &mut [f64]) {
        if self.normal.beyond_contact() {
            history[self.history_at[0]] = 1.0;
        }
    }

    /// The geometry of a contact, with the contact radius the normal model defines (JKR's
    /// differs from sqrt(delta R_eff)).
    #[inline(always)]
    pub fn contact_geometry(&self, s: &PairState, sep: &Separation) -> ContactGeometry {
        let mut g = contact_geometry(s, sep, self.geometry);
        if let NormalModel::Jkr { .. } = self.normal {
            g.contact_radius = self.normal.contact_radius(g.reff, g.dr);
        }
        g
    }
}

/// The analytic model of a recorded pair_coeff line ("pair_coeff * * hertz/material ..." or its
/// arguments after the type pair): the normalised arguments and the model.
pub fn analytic_model(pair_coeff: &str) -> std::result::Result<(String, ContactModel), String> {
    let args: Vec<&str> = pair_coeff.split_whitespace().collect();
    let start = if args.first() == Some(&"pair_coeff") { 3 } else { 0 };
    let spec = super::parse::parse_pair_coeff(&args[start.min(args.len())..]).map_err(|e| e.to_string())?;
    let model = ContactModel::from_spec(&spec).map_err(|e| e.to_string())?;
    Ok((args[start.min(args.len())..].join(" "), model))
}
