//! Figures of a kinematic model on every snapshot (after the first) of recorded runs: NPMNCF
//! Pearson and R^2, contact-force relative error and force-chain overlap
//! (`crate::snapshot::npmncf::Agreement`), at a given position noise, against the axial strain.
//! The forces are scaled by the recorded mean stress (the boundary stress of the run).

use crate::dataset::kinematic::{balanced_forces, forces_from_outputs, kinematic_sample};
use crate::dataset::RunData;
use crate::model::file::KinematicInput;
use crate::model::Model;
use crate::snapshot::npmncf::{agreement, Agreement};

/// The figures of one snapshot.
#[derive(Clone, Debug)]
pub struct SnapshotFigures {
    pub run: String,
    pub snapshot: usize,
    pub step: i64,
    pub strain: f64,
    pub noise: f64,
    pub agreement: Agreement,
    /// The same after balancing the predicted forces by static equilibrium
    /// (`crate::dataset::kinematic::balanced_forces`).
    pub balanced: Agreement,
}

/// Figures of every snapshot s >= 1 of `run` at position noise `noise` (a fraction of the
/// radius), the contact network detected at the model's gap tolerance.
pub fn evaluate_run(model: &Model, name: &str, run: &RunData, noise: f64, seed: u64) -> Result<Vec<SnapshotFigures>, String> {
    let k = model.meta.kinematic.ok_or("not a kinematic model")?;
    let input = KinematicInput { position_noise: noise, ..k };
    let mut out = vec![];
    for s in 1..run.snapshots() {
        let smp = kinematic_sample(run, s, &input, seed ^ ((s as u64) << 32)).map_err(|e| format!("run {name}: {e}"))?;
        let p = model.predict(&smp.labelled.graph);
        let f = forces_from_outputs(&p.fn_total, &smp.lengths, Some(smp.virial_trace));
        let a = agreement(run.atoms(), &smp.rec_pairs, &smp.rec_fn, &smp.pairs, &f);
        let fb = balanced_forces(&smp.labelled.graph, &smp.lengths, &f);
        let b = agreement(run.atoms(), &smp.rec_pairs, &smp.rec_fn, &smp.pairs, &fb);
        out.push(SnapshotFigures { run: name.to_string(), snapshot: s, step: smp.step, strain: smp.strain, noise, agreement: a, balanced: b });
    }
    Ok(out)
}

/// CSV of the figures (one row per snapshot).
pub fn figures_csv(rows: &[SnapshotFigures]) -> String {
    let mut s = String::from("run,snapshot,step,axial_strain,noise,npmncf_pearson,npmncf_r2,force_rel_error,chain_overlap,recorded_contacts,predicted_contacts,common_contacts,balanced_pearson,balanced_r2,balanced_force_rel_error,balanced_chain_overlap\n");
    for r in rows {
        let (a, b) = (&r.agreement, &r.balanced);
        s += &format!(
            "{},{},{},{:.6e},{},{:.6},{:.6},{:.6},{:.6},{},{},{},{:.6},{:.6},{:.6},{:.6}\n",
            r.run, r.snapshot, r.step, r.strain, r.noise, a.pearson, a.r2, a.force_rel_error, a.chain_overlap, a.recorded_contacts, a.predicted_contacts, a.common_contacts, b.pearson, b.r2, b.force_rel_error, b.chain_overlap
        );
    }
    s
}
