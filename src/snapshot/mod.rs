//! Snapshots of a granular assembly as an experiment provides them: particle ids, radii and
//! positions in a box, without overlaps, velocities or contact forces. `gnn-train predict`
//! estimates the contact forces of such a snapshot from kinematics alone (issue 23; Cheng & Wang's
//! NPMNCF task, `../shared/seeds/002_*`).
//!
//! - [`dump`]: LAMMPS and LIGGGHTS text dumps (per-atom and per-contact), refused with the file
//!   and the column when a column is missing or a value unusable;
//! - [`network`]: the contact network from a gap tolerance (cell list, periodic images);
//! - [`features`]: the kinematic edge and node features of a snapshot and its predecessor;
//! - [`npmncf`]: the normalised particle maximum normal contact force and the figures that
//!   compare two force sets on one assembly.
//!
//! Nothing here is run by the plugin.

pub mod dump;
pub mod equilibrium;
pub mod features;
pub mod network;
pub mod npmncf;
pub mod predict;
pub mod write;

use crate::contact::vec3::Vec3;

/// One snapshot: `n` particles in an orthogonal box.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Where it came from (a file name and a frame), for messages.
    pub source: String,
    pub step: i64,
    /// Atom ids (unique), types, radii [length], positions [length], each of length n.
    pub ids: Vec<i64>,
    pub types: Vec<i32>,
    pub radius: Vec<f64>,
    pub pos: Vec<Vec3>,
    /// 2 or 3 (2: every z is 0 and the box has no z extent that matters).
    pub dim: usize,
    pub box_lo: Vec3,
    pub box_hi: Vec3,
    /// Periodic along x, y, z.
    pub periodic: [bool; 3],
}

impl Snapshot {
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Box lengths [length].
    pub fn lengths(&self) -> Vec3 {
        [self.box_hi[0] - self.box_lo[0], self.box_hi[1] - self.box_lo[1], self.box_hi[2] - self.box_lo[2]]
    }

    /// Box volume [length^3] (area in 2D).
    pub fn volume(&self) -> f64 {
        let l = self.lengths();
        if self.dim == 2 { l[0] * l[1] } else { l[0] * l[1] * l[2] }
    }

    /// x_a - x_b with the nearest periodic image along periodic axes [length].
    pub fn min_image(&self, d: Vec3) -> Vec3 {
        let l = self.lengths();
        let mut out = d;
        for k in 0..self.dim {
            if self.periodic[k] {
                out[k] -= l[k] * (out[k] / l[k]).round();
            }
        }
        out
    }

    /// The same particles in `other` (matched by id): for each particle here its row there.
    /// Refuses a snapshot with other ids, another dimension or other radii.
    pub fn rows_in(&self, other: &Snapshot) -> Result<Vec<usize>, String> {
        if other.dim != self.dim {
            return Err(format!("{} is {}D but {} is {}D: both snapshots must have the same dimension", other.source, other.dim, self.source, self.dim));
        }
        if other.len() != self.len() {
            return Err(format!("{} has {} atoms but {} has {}: the previous snapshot must hold the same particles", other.source, other.len(), self.source, self.len()));
        }
        let map: std::collections::HashMap<i64, usize> = other.ids.iter().enumerate().map(|(r, &id)| (id, r)).collect();
        let mut rows = Vec::with_capacity(self.len());
        for (a, id) in self.ids.iter().enumerate() {
            let r = *map.get(id).ok_or_else(|| format!("atom id {id} of {} is not in {}", self.source, other.source))?;
            if (other.radius[r] - self.radius[a]).abs() > 1e-9 * self.radius[a] {
                return Err(format!("atom id {id} has radius {} in {} but {} in {}: not the same particles", self.radius[a], self.source, other.radius[r], other.source));
            }
            rows.push(r);
        }
        Ok(rows)
    }
}
