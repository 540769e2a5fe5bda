//! A resolved contact model of one type pair: one sub-model per slot, ready to evaluate, built
//! by the rows of [`super::registry::SUB_MODELS`] that the spec names.

use super::classic::ClassicLaw;
use super::damping::DampingModel;
use super::heat::HeatModel;
use super::lanes::LaneLaw;
use super::geometry::{contact_geometry, contact_geometry_step, ContactGeometry, GeometryNeeds, PairState, Separation};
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
    /// Heat conduction (no force: a heat flow, which the force loops accumulate when some type
    /// pair conducts).
    pub heat: HeatModel,
    pub limit_damping: bool,
    /// `synchronized_verlet`: the history models project their history a second time, onto the
    /// full-step normal.
    pub synchronized_verlet: bool,
    /// What the slots need from the geometry: the contact radius a = sqrt(R_eff delta), the
    /// contact-point lever of LIGGGHTS's friction law.
    pub geometry: GeometryNeeds,
    /// Where each slot's history starts among the contact's values, and their number.
    layout: HistoryLayout,
    /// A classic law (`classic/hooke` ...), which then computes the forces in its own
    /// arithmetic ([`ClassicLaw::contact`]); the slots hold its nearest pair granular model, for
    /// what reads them (stable timestep, force scale, friction coefficient).
    pub classic: Option<ClassicLaw>,
    /// The model as the vectorised law computes it, when it can ([`LaneLaw::of`]).
    pub lane: Option<LaneLaw>,
}

/// The history of one contact: each slot's values in slot order (normal, damping, tangential,
/// rolling, twisting, heat; heat keeps none), as LAMMPS lays them out (`history_index` of each
/// sub-model).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HistoryLayout {
    /// First value of each slot, in [`Slot::ALL`] order.
    pub at: [usize; 6],
    /// Values per contact.
    pub len: usize,
}

impl HistoryLayout {
    /// Each slot right after the previous one, with `lens[k]` values for slot `k`.
    pub fn packed(lens: [usize; 6]) -> HistoryLayout {
        let mut at = [0; 6];
        let mut len = 0;
        for (a, n) in at.iter_mut().zip(lens) {
            *a = len;
            len += n;
        }
        HistoryLayout { at, len }
    }

    /// First value of `slot`.
    #[inline(always)]
    pub fn start(&self, slot: Slot) -> usize {
        self.at[slot as usize]
    }

    /// Number of values of the `k`-th slot (in [`Slot::ALL`] order).
    pub fn slot_len(&self, k: usize) -> usize {
        if k + 1 < self.at.len() { self.at[k + 1] - self.at[k] } else { self.len - self.at[k] }
    }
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
        let twisting = match w.resolve { Resolve::Twisting(build) => build(&spec.twisting.coeffs, &tangential), _ => mismatch() };
        let h = row(spec, Slot::Heat)?;
        let heat = match h.resolve { Resolve::Heat(build) => build(&spec.heat.coeffs), _ => mismatch() };
        let rows = [n, d, t, r, w, h];
        // a model in contact beyond touching keeps its flag as its normal slot's history
        debug_assert_eq!(normal.beyond_contact(), n.history_len == 1);
        let geometry = GeometryNeeds {
            contact_radius: rows.iter().any(|r| r.needs.contact_radius),
            contact_point_lever: rows.iter().any(|r| r.needs.contact_point_lever),
            relative_rotation: rows.iter().any(|r| r.needs.relative_rotation),
            half_step_normal: spec.synchronized_verlet,
        };
        let mut model = ContactModel {
            normal,
            damping,
            tangential,
            rolling,
            twisting,
            heat,
            limit_damping: spec.limit_damping,
            synchronized_verlet: spec.synchronized_verlet,
            geometry,
            layout: HistoryLayout::packed(rows.map(|r| r.history_len)),
            classic: spec.classic.as_ref().map(|c| c.resolve()),
            lane: None,
        };
        model.lane = LaneLaw::of(&model);
        Ok(model)
    }

    /// History values per contact that this model uses.
    #[inline(always)]
    pub fn history_len(&self) -> usize {
        self.layout.len
    }

    /// Where each slot's history lies among the contact's values.
    #[inline(always)]
    pub fn history_layout(&self) -> &HistoryLayout {
        &self.layout
    }

    /// Places the slots' history at `layout` (the table's, common to all type pairs, so that a
    /// value's meaning does not depend on the type pair, as in LAMMPS); every slot of this model
    /// must fit before the next slot's start.
    pub fn set_history_layout(&mut self, layout: HistoryLayout) {
        for k in 0..Slot::ALL.len() {
            let (n, room) = (self.layout.slot_len(k), layout.slot_len(k));
            assert!(n <= room, "slot {k}: {n} history values do not fit in {room}");
        }
        self.layout = layout;
    }

    /// The history values (indices in this model's layout) that keep their sign when a contact's
    /// history passes from the listing (i, j) to (j, i) (LAMMPS's `transfer_history_factor`
    /// +1): the previous contact radius of the `_rescale` tangential models. All others are
    /// negated.
    pub fn history_kept_sign(&self) -> Option<usize> {
        match self.tangential {
            TangentialModel::MindlinRescale { .. } | TangentialModel::MindlinRescaleForce { .. } => Some(self.layout.start(Slot::Tangential) + 3),
            _ => None,
        }
    }

    /// The history values of `slot` among the contact's `history` (this model's
    /// [`ContactModel::history_len`] values or more).
    #[inline(always)]
    pub fn slot_history<'h>(&self, slot: Slot, history: &'h mut [f64]) -> &'h mut [f64] {
        let k = slot as usize;
        let at = self.layout.at[k];
        &mut history[at..at + self.layout.slot_len(k)]
    }

    /// Read-only [`ContactModel::slot_history`].
    #[inline(always)]
    pub fn slot_history_ref<'h>(&self, slot: Slot, history: &'h [f64]) -> &'h [f64] {
        let k = slot as usize;
        let at = self.layout.at[k];
        &history[at..at + self.layout.slot_len(k)]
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
        self.normal.touches(sep, history[self.layout.start(Slot::Normal)] != 0.0)
    }

    /// Records in `history` that the pair is in contact at this call (the flag that
    /// [`ContactModel::in_contact`] reads at the next one; nothing for other models).
    #[inline(always)]
    pub fn mark_in_contact(&self, history: &mut [f64]) {
        if self.normal.beyond_contact() {
            history[self.layout.start(Slot::Normal)] = 1.0;
        }
    }

    /// The geometry of a contact in a force call of timestep `dt` (the half-step normal of
    /// synchronized_verlet reads it), with the contact radius the normal model defines (JKR's
    /// differs from sqrt(delta R_eff)).
    #[inline(always)]
    pub fn contact_geometry_step(&self, s: &PairState, sep: &Separation, dt: f64) -> ContactGeometry {
        let mut g = contact_geometry_step(s, sep, self.geometry, dt);
        if let NormalModel::Jkr { .. } = self.normal {
            g.contact_radius = self.normal.contact_radius(g.reff, g.dr);
        }
        g
    }

    /// [`ContactModel::contact_geometry_step`] outside a force call: the full-step normal.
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
