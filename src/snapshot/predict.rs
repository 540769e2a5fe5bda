//! Contact forces of a snapshot from kinematics alone, with a kinematic model
//! (`ModelMeta::kinematic`): the contact network (given, or detected at the model's gap
//! tolerance), the kinematic graph against the previous snapshot, the network's outputs
//! y = F_n / F_ref, and F_ref from the mean stress when it is known.

use super::features::kinematic_graph;
use super::network::{contact_network, edges_of_pairs, Edge};
use super::npmncf::npmncf;
use super::Snapshot;
use crate::dataset::kinematic::forces_from_outputs;
use crate::model::Model;

/// What the forces are measured in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceUnits {
    /// Force units of the dump (the mean stress was given).
    Absolute,
    /// Multiples of the snapshot's l-weighted mean normal force (no stress given).
    RelativeToMean,
}

/// The prediction of one snapshot.
pub struct Predicted {
    /// The contact network (rows of the current snapshot, i < j) and each contact's normal
    /// force (>= 0, along the unit normal from j to i).
    pub edges: Vec<Edge>,
    pub fnorm: Vec<f64>,
    pub units: ForceUnits,
    /// Per particle: NPMNCF (None without contacts), the largest normal force and the contacts.
    pub npmncf: Vec<Option<f64>>,
    pub fmax: Vec<f64>,
    pub contacts: Vec<usize>,
    /// Norm of the affine strain increment between the snapshots.
    pub strain_increment: f64,
    /// Contacts whose features lie outside the model's trained ranges.
    pub outside_envelope: usize,
}

/// Predicts the contact forces of `cur`. `contacts`: the network as pairs of rows (None: detect
/// it at `gap` or the model's gap tolerance); `pressure`: the mean stress (compression > 0)
/// [pressure], which makes the forces absolute through the virial sum F_n l = dim p V.
pub fn predict(model: &Model, cur: &Snapshot, prev: &Snapshot, contacts: Option<&[(usize, usize)]>, pressure: Option<f64>, gap: Option<f64>, progress: &mut dyn FnMut(&str)) -> Result<Predicted, String> {
    let input = model.meta.kinematic.ok_or("not a kinematic model")?;
    if model.meta.dim != cur.dim {
        return Err(format!("{} is {}D but the model is {}D", cur.source, cur.dim, model.meta.dim));
    }
    for d in 0..cur.dim {
        if !cur.periodic[d] {
            return Err(format!(
                "{}: the box is not periodic along {}: the kinematic models know periodic assemblies only (walls and their forces are not modelled)",
                cur.source,
                ["x", "y", "z"][d]
            ));
        }
    }
    if pressure.is_some() && !(cur.volume() > 0.0) {
        return Err(format!("{}: --pressure needs a box of positive volume (the virial sum F_n l = dim p V)", cur.source));
    }
    let t0 = std::time::Instant::now();
    let edges = match contacts {
        Some(p) => edges_of_pairs(cur, p),
        None => contact_network(cur, gap.unwrap_or(input.gap_tolerance)),
    };
    progress(&format!("contact network: {} contacts among {} particles ({}, {:.1} s)", edges.len(), cur.len(), if contacts.is_some() { "given" } else { "detected" }, t0.elapsed().as_secs_f64()));
    if edges.is_empty() {
        return Err(format!("{}: no contacts at gap tolerance {}: nothing to predict", cur.source, gap.unwrap_or(input.gap_tolerance)));
    }
    let kg = kinematic_graph(cur, prev, &edges, input.gap_feature)?;
    progress(&format!("features: affine strain increment {:.3e} ({:.1} s)", kg.fit.magnitude, t0.elapsed().as_secs_f64()));
    let outside_envelope = model.inside_envelope(&kg.graph, 0.0).iter().filter(|&&b| !b).count();
    let p = model.predict(&kg.graph);
    progress(&format!("network: {} contacts ({:.1} s)", edges.len(), t0.elapsed().as_secs_f64()));
    let virial = pressure.map(|p| cur.dim as f64 * p * cur.volume());
    let fnorm = forces_from_outputs(&p.fn_total, &kg.lengths, virial);
    let n = cur.len();
    let pairs: Vec<(usize, usize)> = edges.iter().map(|e| (e.i, e.j)).collect();
    let mut fmax = vec![0.0f64; n];
    let mut deg = vec![0usize; n];
    for (&(i, j), &f) in pairs.iter().zip(&fnorm) {
        fmax[i] = fmax[i].max(f);
        fmax[j] = fmax[j].max(f);
        deg[i] += 1;
        deg[j] += 1;
    }
    Ok(Predicted {
        npmncf: npmncf(n, &pairs, &fnorm),
        edges,
        fnorm,
        units: if pressure.is_some() { ForceUnits::Absolute } else { ForceUnits::RelativeToMean },
        fmax,
        contacts: deg,
        strain_increment: kg.fit.magnitude,
        outside_envelope,
    })
}
