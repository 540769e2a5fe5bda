//! Kinematic features of a snapshot's contact network: what a tomography experiment measures
//! (positions and radii of two consecutive snapshots), without overlaps, velocities or forces.
//!
//! The affine strain increment between the snapshots, dE = sym(G), comes from the least-squares
//! fit dx_a = G (x_a - x_mean) + c over all particles (dx with the nearest periodic image); its
//! Frobenius norm e = |dE| scales every displacement feature, so that the features do not
//! depend on the strain interval or the rate. D = dev(-dE) / |dev(dE)| is the unit direction of
//! deviatoric compression. With n the unit normal from j to i, l = |x_i - x_j|, R_mean the mean
//! radius of the snapshot and dx_ij the change of the pair's separation x_i - x_j (nearest
//! periodic image in each snapshot; dx_i - dx_j away from periodic faces):
//!
//! Edge features (invariant under rotations of the assembly and under exchanging i and j):
//!   load_nn              n . D . n
//!   affine_nn            -n . dE . n / e
//!   reff_over_rmean      R_eff / R_mean, R_eff = R_i R_j / (R_i + R_j)
//!   radius_contrast      |R_i - R_j| / (R_i + R_j)
//!   approach_over_affine -dx_ij . n / (e l)
//!   slip_over_affine     |dx_ij - (dx_ij . n) n| / (e l)
//!   balanced_fn          the normal force of the uniform prior balanced by equilibrium
//!                        (`super::equilibrium::balance`, prior 1 on every contact, the virial
//!                        kept: in units of F_ref), which carries the force balance of every
//!                        particle into the features
//!   gap_over_r           (l - R_i - R_j) / ((R_i + R_j) / 2)   (only models trained on noisy
//!                        positions: with exact positions it would be the overlap itself)
//! Node features:
//!   contacts_over_6, radius_over_neighbour_mean (as the contact model's), radius_over_mean
//!   R / R_mean, nonaffine_over_affine |dx_a - G (x_a - x_mean) - c| / (e R_mean).
//! The network's output y is F_n / F_ref, with F_ref the l-weighted mean normal force of the
//! snapshot, sum_c F_n,c l_c / sum_c l_c. A known boundary stress gives F_ref through the virial:
//! sum_c F_n,c l_c = tr(sigma) V (frictional contacts: the tangential force is normal to l).
//! Particle rotations are not used: a sphere dump holds no orientation.

use super::network::Edge;
use super::Snapshot;
use crate::contact::vec3::*;
use crate::model::features::EdgeFrame;
use crate::model::graph::Graph;
use ndarray::Array2;

/// Edge feature names without and with the gap.
pub const KINEMATIC_EDGE_FEATURES: [&str; 7] = ["load_nn", "affine_nn", "reff_over_rmean", "radius_contrast", "approach_over_affine", "slip_over_affine", "balanced_fn"];
pub const GAP_FEATURE: &str = "gap_over_r";
pub const KINEMATIC_NODE_FEATURES: [&str; 4] = ["contacts_over_6", "radius_over_neighbour_mean", "radius_over_mean", "nonaffine_over_affine"];
pub const KINEMATIC_OUTPUTS: [&str; 1] = ["fn_over_fref"];

/// The balance of the `balanced_fn` feature: weight of the tangential forces in the norm, CG
/// tolerance (relative residual) and iteration cap.
pub const BALANCE_TANGENTIAL_WEIGHT: f64 = 0.1;
pub const BALANCE_TOL: f64 = 1e-8;
pub const BALANCE_MAX_ITER: usize = 20000;
/// The largest relative residual of the balance that the features accept.
pub const BALANCE_ACCEPT: f64 = 1e-5;

/// The edge feature names of a kinematic model, with or without the gap.
pub fn kinematic_edge_feature_names(gap: bool) -> Vec<&'static str> {
    let mut v = KINEMATIC_EDGE_FEATURES.to_vec();
    if gap {
        v.push(GAP_FEATURE);
    }
    v
}

/// The affine fit of the displacements between two snapshots.
#[derive(Clone, Copy, Debug)]
pub struct AffineFit {
    /// Displacement gradient G [dimensionless], rows x, y, z.
    pub grad: [[f64; 3]; 3],
    /// Mean previous position [length] and the translation c [length].
    pub centre: Vec3,
    pub shift: Vec3,
    /// |sym(G)| (Frobenius).
    pub magnitude: f64,
}

impl AffineFit {
    pub fn strain(&self) -> [[f64; 3]; 3] {
        let g = &self.grad;
        let mut e = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                e[a][b] = 0.5 * (g[a][b] + g[b][a]);
            }
        }
        e
    }

    /// The affine displacement at previous position x.
    pub fn at(&self, x: &Vec3) -> Vec3 {
        let y = sub3(x, &self.centre);
        let mut u = self.shift;
        for a in 0..3 {
            for b in 0..3 {
                u[a] += self.grad[a][b] * y[b];
            }
        }
        u
    }
}

fn solve_sym(m: [[f64; 3]; 3], rhs: Vec3, dim: usize) -> Option<Vec3> {
    // Gaussian elimination on the dim x dim block; a pivot below 1e-10 of the mean diagonal is a
    // rank-deficient system (collinear or too few particles)
    let scale = (0..dim).map(|k| m[k][k].abs()).sum::<f64>() / dim as f64;
    let mut a = m;
    let mut b = rhs;
    for c in 0..dim {
        let p = (c..dim).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        if a[p][c].abs() <= 1e-10 * scale {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in 0..dim {
            if r != c {
                let f = a[r][c] / a[c][c];
                for k in 0..dim {
                    a[r][k] -= f * a[c][k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    let mut x = [0.0; 3];
    for c in 0..dim {
        x[c] = b[c] / a[c][c];
    }
    Some(x)
}

/// Displacements from `prev` to `cur` of the particles of `cur` (`rows`: their rows in `prev`).
pub fn displacements(cur: &Snapshot, prev: &Snapshot, rows: &[usize]) -> Vec<Vec3> {
    (0..cur.len()).map(|a| cur.min_image(sub3(&cur.pos[a], &prev.pos[rows[a]]))).collect()
}

/// The least-squares affine fit of displacements `dx` at previous positions.
pub fn affine_fit(prev: &Snapshot, rows: &[usize], dx: &[Vec3]) -> Result<AffineFit, String> {
    let dim = prev.dim;
    let n = dx.len() as f64;
    let mut centre = [0.0; 3];
    let mut shift = [0.0; 3];
    for (a, d) in dx.iter().enumerate() {
        centre = add3(&centre, &prev.pos[rows[a]]);
        shift = add3(&shift, d);
    }
    centre = scale3(1.0 / n, &centre);
    shift = scale3(1.0 / n, &shift);
    let (mut yy, mut uy) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
    for (a, d) in dx.iter().enumerate() {
        let y = sub3(&prev.pos[rows[a]], &centre);
        let u = sub3(d, &shift);
        for p in 0..dim {
            for q in 0..dim {
                yy[p][q] += y[p] * y[q];
                uy[p][q] += u[p] * y[q];
            }
        }
    }
    let mut grad = [[0.0; 3]; 3];
    for p in 0..dim {
        // row p of G solves G_p . YY = UY_p (YY symmetric)
        let g = solve_sym(yy, uy[p], dim).ok_or_else(|| format!("{}: the particles do not span the box: no affine strain can be fitted", prev.source))?;
        grad[p] = g;
    }
    let mut f = AffineFit { grad, centre, shift, magnitude: 0.0 };
    let e = f.strain();
    f.magnitude = e.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
    Ok(f)
}

/// A snapshot's kinematic graph and what turns its outputs into forces.
#[derive(Clone, Debug)]
pub struct KinematicGraph {
    /// Edges are the network's pairs (rows of the current snapshot); frames hold n and F_s = 1.
    pub graph: Graph,
    /// Branch lengths l [length], per edge.
    pub lengths: Vec<f64>,
    pub fit: AffineFit,
}

/// The kinematic graph of `cur` over `edges`, with the displacements since `prev`.
pub fn kinematic_graph(cur: &Snapshot, prev: &Snapshot, edges: &[Edge], gap_feature: bool) -> Result<KinematicGraph, String> {
    let rows = cur.rows_in(prev)?;
    let dx = displacements(cur, prev, &rows);
    let fit = affine_fit(prev, &rows, &dx)?;
    let e = fit.magnitude;
    if !(e > 0.0) || !e.is_finite() {
        return Err(format!("{} and {}: the affine strain increment between them is {e}: the snapshots must differ by a deformation", prev.source, cur.source));
    }
    let strain = fit.strain();
    let tr = (0..cur.dim).map(|k| strain[k][k]).sum::<f64>() / cur.dim as f64;
    let mut dev = [[0.0; 3]; 3];
    for a in 0..cur.dim {
        for b in 0..cur.dim {
            dev[a][b] = -(strain[a][b] - if a == b { tr } else { 0.0 });
        }
    }
    let dn = dev.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
    let rmean = cur.radius.iter().sum::<f64>() / cur.len() as f64;
    let quad = |m: &[[f64; 3]; 3], n: &Vec3| -> f64 { (0..3).map(|a| (0..3).map(|b| n[a] * m[a][b] * n[b]).sum::<f64>()).sum() };
    let names = kinematic_edge_feature_names(gap_feature);
    // the network's indices, branch lengths and unit normals (from j to i), once
    let (edge_i, edge_j): (Vec<u32>, Vec<u32>) = edges.iter().map(|e| (e.i as u32, e.j as u32)).unzip();
    let lengths: Vec<f64> = edges.iter().map(|e| len3(&e.branch)).collect();
    if let Some(k) = lengths.iter().position(|&l| !(l > 0.0)) {
        return Err(format!("{}: atoms {} and {} are at the same position", cur.source, cur.ids[edges[k].i], cur.ids[edges[k].j]));
    }
    let normals: Vec<Vec3> = edges.iter().zip(&lengths).map(|(e, l)| scale3(1.0 / l, &e.branch)).collect();
    let net = super::equilibrium::Network { n_nodes: cur.len(), edge_i: &edge_i, edge_j: &edge_j, normals: &normals, lengths: &lengths };
    let balanced = super::equilibrium::balance(&net, &vec![1.0; edges.len()], None, BALANCE_TANGENTIAL_WEIGHT, BALANCE_TOL, BALANCE_MAX_ITER);
    if !(balanced.residual <= BALANCE_ACCEPT) {
        return Err(format!(
            "{}: the contact network cannot be balanced (equilibrium residual {:.1e} after {} iterations): the features assume a periodic assembly in static equilibrium",
            cur.source, balanced.residual, balanced.iterations
        ));
    }
    let mut edge_x = Array2::zeros((edges.len(), names.len()));
    for (k, ed) in edges.iter().enumerate() {
        let (ri, rj) = (cur.radius[ed.i], cur.radius[ed.j]);
        let (l, n) = (lengths[k], normals[k]);
        // the change of the pair's separation (nearest images in both boxes), so that a contact
        // across a periodic face of a deforming box gets its own relative displacement
        let du = sub3(&ed.branch, &prev.min_image(sub3(&prev.pos[rows[ed.i]], &prev.pos[rows[ed.j]])));
        let dun = dot3(&du, &n);
        let dut = sub3(&du, &scale3(dun, &n));
        let x = [
            if dn > 0.0 { quad(&dev, &n) / dn } else { 0.0 },
            -quad(&strain, &n) / e,
            ri * rj / (ri + rj) / rmean,
            (ri - rj).abs() / (ri + rj),
            -dun / (e * l),
            len3(&dut) / (e * l),
            balanced.fnorm[k],
            (l - ri - rj) / (0.5 * (ri + rj)),
        ];
        for (c, v) in edge_x.row_mut(k).iter_mut().zip(x) {
            *c = v;
        }
    }
    let frames: Vec<EdgeFrame> = normals.iter().map(|&n| EdgeFrame::new(n, [0.0; 3], [0.0; 3], 1.0)).collect();
    let base = crate::model::graph::node_features(cur.len(), &edge_i, &edge_j, &cur.radius, None);
    let mut node_x = Array2::zeros((cur.len(), KINEMATIC_NODE_FEATURES.len()));
    for a in 0..cur.len() {
        node_x[[a, 0]] = base[[a, 0]];
        node_x[[a, 1]] = base[[a, 1]];
        node_x[[a, 2]] = cur.radius[a] / rmean;
        let na = sub3(&dx[a], &fit.at(&prev.pos[rows[a]]));
        node_x[[a, 3]] = len3(&na) / (e * rmean);
    }
    let graph = Graph { n_nodes: cur.len(), edge_i, edge_j, edge_x, node_x, frames, agg: None };
    Ok(KinematicGraph { graph, lengths, fit })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_fit_recovers_a_homogeneous_deformation_and_features_are_scale_free() {
        let mut prev = Snapshot { source: "prev".into(), step: 0, ids: vec![], types: vec![], radius: vec![], pos: vec![], dim: 3, box_lo: [0.0; 3], box_hi: [10.0; 3], periodic: [false; 3] };
        let mut r = 5u64;
        let mut u = || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            (r >> 11) as f64 / (1u64 << 53) as f64
        };
        for a in 0..200 {
            prev.ids.push(a + 1);
            prev.types.push(1);
            prev.radius.push(0.5);
            prev.pos.push([10.0 * u(), 10.0 * u(), 10.0 * u()]);
        }
        let g = [[1e-4, 2e-5, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, -3e-3]];
        let deform = |s: &Snapshot, k: f64| {
            let mut c = s.clone();
            for x in c.pos.iter_mut() {
                let y = *x;
                for a in 0..3 {
                    x[a] = y[a] + k * (g[a][0] * y[0] + g[a][1] * y[1] + g[a][2] * y[2]) + 0.1;
                }
            }
            c
        };
        let cur = deform(&prev, 1.0);
        let rows: Vec<usize> = (0..200).collect();
        let dx = displacements(&cur, &prev, &rows);
        let fit = affine_fit(&prev, &rows, &dx).unwrap();
        for a in 0..3 {
            for b in 0..3 {
                assert!((fit.grad[a][b] - g[a][b]).abs() < 1e-12, "G[{a}][{b}] = {} vs {}", fit.grad[a][b], g[a][b]);
            }
        }
        // a star network cannot be in equilibrium: refused, not featurised
        let star: Vec<Edge> = (1..200).map(|j| Edge { i: 0, j, branch: super::super::network::branch(&cur, 0, j) }).collect();
        assert!(kinematic_graph(&cur, &prev, &star, true).unwrap_err().contains("cannot be balanced"));
        // a periodic simple cubic lattice of touching spheres under a homogeneous deformation of
        // the box: the features do not depend on its size, the balanced force is uniform, the
        // approach equals the affine normal strain and nothing is non-affine
        let lattice = |g: [f64; 3]| {
            let mut s = Snapshot { source: "lattice".into(), step: 0, ids: vec![], types: vec![], radius: vec![], pos: vec![], dim: 3, box_lo: [0.0; 3], box_hi: [5.0 * (1.0 + g[0]), 5.0 * (1.0 + g[1]), 5.0 * (1.0 + g[2])], periodic: [true; 3] };
            for a in 0..125 {
                let (x, y, z) = ((a % 5) as f64, ((a / 5) % 5) as f64, (a / 25) as f64);
                s.ids.push(a as i64 + 1);
                s.types.push(1);
                s.radius.push(0.5);
                s.pos.push([(x + 0.5) * (1.0 + g[0]), (y + 0.5) * (1.0 + g[1]), (z + 0.5) * (1.0 + g[2])]);
            }
            s
        };
        let rest = lattice([0.0; 3]);
        let graph_at = |k: f64| {
            let cur = lattice([k * 1e-4, k * 2e-4, -k * 3e-3]);
            let edges = super::super::network::contact_network(&cur, 0.02);
            assert_eq!(edges.len(), 375, "6 neighbours each");
            kinematic_graph(&cur, &rest, &edges, false).unwrap()
        };
        let (a, b) = (graph_at(1.0), graph_at(0.5));
        for c in [0, 1, 4, 5] {
            for k in 0..375 {
                assert!((a.graph.edge_x[[k, c]] - b.graph.edge_x[[k, c]]).abs() < 4e-3, "feature {c} edge {k}");
            }
        }
        assert!(a.graph.edge_x.column(6).iter().all(|v| (v - 1.0).abs() < 1e-6), "the uniform prior is balanced already");
        assert!(a.graph.node_x.column(3).iter().all(|v| v.abs() < 1e-6));
        for k in 0..375 {
            assert!((a.graph.edge_x[[k, 4]] - a.graph.edge_x[[k, 1]]).abs() < 5e-3 * (1.0 + a.graph.edge_x[[k, 1]].abs()));
        }
    }
}
