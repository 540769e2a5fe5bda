//! The per-type-pair table of contact models: explicit `pair_coeff` lines, then mixing for the
//! pairs left unset, as LAMMPS `PairGranular::coeff` and `init_one` do.

use crate::contact::mixing::mix_specs;
use crate::contact::spec::{ContactSpec, Slot};
use crate::contact::model::HistoryLayout;
use crate::contact::lanes::LaneKind;
use crate::contact::ContactModel;
use crate::error::{GnnError, Result};

/// Contact models of every type pair (1-based types, symmetric).
#[derive(Clone, Debug, Default)]
pub struct TypePairTable {
    ntypes: usize,
    /// Explicit specs, index `i * (ntypes + 1) + j` with i <= j.
    explicit: Vec<Option<ContactSpec>>,
    /// Resolved models for all (i, j) after [`TypePairTable::init`], symmetric.
    models: Vec<Option<ContactModel>>,
    /// Resolved specs (explicit or mixed), symmetric.
    resolved: Vec<Option<ContactSpec>>,
    /// Some type pair's model conducts heat (set by [`TypePairTable::init`]).
    conducts_heat: bool,
    /// The common lane kind of all models ([`TypePairTable::lane_kind`]).
    lane_kind: Option<LaneKind>,
    /// Every type pair has a model ([`TypePairTable::is_complete`]).
    complete: bool,
}

impl TypePairTable {
    pub fn new(ntypes: usize) -> Self {
        let n = (ntypes + 1) * (ntypes + 1);
        TypePairTable { ntypes, explicit: vec![None; n], models: vec![None; n], resolved: vec![None; n], conducts_heat: false, lane_kind: None, complete: false }
    }

    pub fn ntypes(&self) -> usize {
        self.ntypes
    }

    #[inline(always)]
    fn idx(&self, i: usize, j: usize) -> usize {
        i * (self.ntypes + 1) + j
    }

    /// Sets the spec of all pairs (i, j) with ilo <= i <= ihi, max(jlo, i) <= j <= jhi; returns
    /// how many pairs were set (LAMMPS's rule: 0 is an error).
    pub fn set(&mut self, ilo: usize, ihi: usize, jlo: usize, jhi: usize, spec: &ContactSpec) -> Result<usize> {
        if ilo < 1 || jlo < 1 || ihi > self.ntypes || jhi > self.ntypes || ilo > ihi || jlo > jhi {
            return Err(GnnError::Abi(format!(
                "type range {ilo}*{ihi} {jlo}*{jhi} outside 1..{} or empty",
                self.ntypes
            )));
        }
        let mut count = 0;
        for i in ilo..=ihi {
            for j in jlo.max(i)..=jhi {
                let k = self.idx(i, j);
                self.explicit[k] = Some(spec.clone());
                count += 1;
            }
        }
        if count == 0 {
            return Err(GnnError::Coeff("incorrect type ranges: no type pair was set".into()));
        }
        Ok(count)
    }

    /// Forgets the spec given to pair (i, j) (either order): `init` mixes it again.
    pub fn unset(&mut self, i: usize, j: usize) -> Result<()> {
        if i < 1 || j < 1 || i > self.ntypes || j > self.ntypes {
            return Err(GnnError::Abi(format!("type pair {i} {j} outside 1..{}", self.ntypes)));
        }
        let k = self.idx(i.min(j), i.max(j));
        self.explicit[k] = None;
        Ok(())
    }

    /// Resolves every pair: explicit ones as given, others mixed from (i, i) and (j, j). As a
    /// sub-style of `pair_style hybrid` (`sub_style`), a pair with no pair_coeff that cannot be
    /// mixed belongs to another sub-style and is left without a model (hybrid itself checks that
    /// every pair has a style); otherwise it is an error.
    pub fn init(&mut self, sub_style: bool) -> Result<()> {
        for i in 1..=self.ntypes {
            for j in i..=self.ntypes {
                let (k1, k2) = (self.idx(i, j), self.idx(j, i));
                let spec = match &self.explicit[k1] {
                    Some(s) => s.clone(),
                    None => {
                        let (Some(a), Some(b)) = (&self.explicit[self.idx(i, i)], &self.explicit[self.idx(j, j)]) else {
                            if sub_style {
                                self.models[k1] = None;
                                self.models[k2] = None;
                                self.resolved[k1] = None;
                                self.resolved[k2] = None;
                                continue;
                            }
                            return Err(GnnError::Mixing(format!(
                                "all pair coeffs are not set: type pair {i} {j} has no pair_coeff and cannot be mixed \
                                 (types {i} and {j} each need one)"
                            )));
                        };
                        mix_specs(i, j, a, b)?
                    }
                };
                let model = ContactModel::from_spec(&spec)?;
                self.models[k1] = Some(model.clone());
                self.models[k2] = Some(model);
                self.resolved[k1] = Some(spec.clone());
                self.resolved[k2] = Some(spec);
            }
        }
        self.align_history();
        self.conducts_heat = self.models.iter().flatten().any(|m| m.heat.conducts());
        let mut kinds = self.models.iter().flatten().map(|m| m.lane.map(|l| l.kind));
        let first = kinds.next().flatten();
        self.lane_kind = if kinds.all(|k| k.is_some() && k == first) { first } else { None };
        self.complete = (1..=self.ntypes).all(|i| (1..=self.ntypes).all(|j| self.model(i, j).is_some()));
        Ok(())
    }

    /// Whether some type pair's model conducts heat (a `heat radius` or `heat area` sub-model):
    /// the force loops then need the per-atom temperature and heatflow, and accumulate the heat
    /// flows; otherwise they do no heat work at all. Valid after [`TypePairTable::init`].
    #[inline(always)]
    pub fn conducts_heat(&self) -> bool {
        self.conducts_heat
    }

    /// The sub-models of the vectorised law ([`crate::contact::lanes`]) when every type pair
    /// with a model has the same ones and the lane law computes them; None otherwise (the
    /// contact-by-contact loop then runs). Valid after [`TypePairTable::init`].
    #[inline(always)]
    pub fn lane_kind(&self) -> Option<LaneKind> {
        self.lane_kind
    }

    /// Whether every type pair has a model (after [`TypePairTable::init`]; false as a sub-style of
    /// `pair_style hybrid` with pairs of another sub-style): the force loops may then test a
    /// listed pair for touching before they look its model up.
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// The first type pair (i <= j) whose model conducts heat, for messages.
    pub fn first_conducting_pair(&self) -> Option<(usize, usize)> {
        (1..=self.ntypes).flat_map(|i| (i..=self.ntypes).map(move |j| (i, j))).find(|&(i, j)| self.model(i, j).is_some_and(|m| m.heat.conducts()))
    }

    /// Gives every model the same history layout, each slot as long as its longest among the
    /// type pairs (as `PairGranular::init_style` lays the history out), so that a history value
    /// means the same for every type pair (its sign at a transfer depends on it).
    fn align_history(&mut self) {
        let mut lens = [0usize; Slot::ALL.len()];
        for m in self.models.iter().flatten() {
            let l = m.history_layout();
            for (k, n) in lens.iter_mut().enumerate() {
                *n = (*n).max(l.slot_len(k));
            }
        }
        let layout = HistoryLayout::packed(lens);
        for m in self.models.iter_mut().flatten() {
            m.set_history_layout(layout);
        }
    }

    /// The resolved model of types (i, j); `None` before [`TypePairTable::init`].
    #[inline(always)]
    pub fn model(&self, i: usize, j: usize) -> Option<&ContactModel> {
        self.models.get(self.idx(i, j)).and_then(|m| m.as_ref())
    }

    /// The resolved spec of types (i, j).
    pub fn spec(&self, i: usize, j: usize) -> Option<&ContactSpec> {
        self.resolved.get(self.idx(i, j)).and_then(|m| m.as_ref())
    }

    /// Largest history length over all pairs (0: no history storage at all).
    pub fn history_len(&self) -> usize {
        self.models.iter().flatten().map(|m| m.history_len()).max().unwrap_or(0)
    }

    /// Which of the [`TypePairTable::history_len`] values of a contact keep their sign when its
    /// history passes from the listing (i, j) to (j, i) ([`ContactModel::history_kept_sign`];
    /// the others are negated). Valid after [`TypePairTable::init`].
    pub fn history_kept_signs(&self) -> Vec<bool> {
        let mut keep = vec![false; self.history_len()];
        for k in self.models.iter().flatten().filter_map(|m| m.history_kept_sign()) {
            keep[k] = true;
        }
        keep
    }

    /// Dense table of resolved models for the kernel, index `i * (ntypes + 1) + j`.
    pub fn dense(&self) -> &[Option<ContactModel>] {
        &self.models
    }

    /// The type pairs whose resolved sub-models (by slot keyword; the heat slot aside, which is
    /// no force) differ from `training`'s, the analytic model a learned model's data came from,
    /// as one sentence per differing pair (empty: none differ). Valid after
    /// [`TypePairTable::init`].
    pub fn sub_models_differing_from(&self, training: &ContactSpec) -> Vec<String> {
        let mut out = Vec::new();
        for i in 1..=self.ntypes {
            for j in i..=self.ntypes {
                let Some(spec) = self.spec(i, j) else { continue };
                // a classic law differs as a whole (its slots only approximate it)
                if let Some(c) = spec.classic.as_ref().filter(|_| spec.classic != training.classic) {
                    out.push(format!("types {i} {j}: the classic law {} (of {})", c.kind.keyword(), c.kind.lammps_style()));
                    continue;
                }
                // heat is no force: every contact takes the fallback's heat flow, learned or not
                let diff: Vec<String> = Slot::ALL
                    .iter()
                    .filter(|&&slot| slot != Slot::Heat && spec.slot(slot).name != training.slot(slot).name)
                    .map(|&slot| format!("{} {} (trained on {})", slot.keyword(), spec.slot(slot).name, training.slot(slot).name))
                    .collect();
                if !diff.is_empty() {
                    out.push(format!("types {i} {j}: {}", diff.join(", ")));
                }
            }
        }
        out
    }
}
