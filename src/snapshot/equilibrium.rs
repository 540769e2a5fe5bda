//! Force inference from static equilibrium: the contact forces closest to a prior that balance
//! every particle's force and torque and reproduce the boundary stress's virial.
//!
//! Unknowns per contact c (unit normal n from j to i, branch length l): the normal force f_n and
//! a tangential force t = P_n u (P_n = I - n n^T, so t is normal to n). Contact points
//! x_i - R_i n and x_j + R_j n give, on i: F = f_n n + t and torque -R_i n x t; on j: -F and
//! torque -R_j n x t. The constraints B x = b are, per particle a with contacts,
//!   sum_c s_ac (f_n n + t) = 0            (3 rows; s = +1 on i, -1 on j)
//!   sum_c -n x t = 0                      (3 rows, the torque over R_a)
//! and sum_c f_n l_c / l_mean = W / l_mean (the virial trace W = sum f_n l = dim p V, or, without a
//! known stress, the prior's own). The solution of
//!   min sum_c (f_n - p_c)^2 + |t|^2 / w_t  subject to B x = b
//! is x = x0 - M^-1 B^T lambda with (B M^-1 B^T) lambda = B x0 - b, M^-1 = diag(1, w_t): solved
//! matrix-free by conjugate gradients with a Jacobi preconditioner. B B^T is singular (the total
//! force of a periodic assembly is zero identically), but the system is consistent, and CG stays
//! in its range. Rattlers (no contacts) have no rows. This is the least-squares form of the
//! force inference of photoelastic and tomography studies; the prior carries what equilibrium
//! leaves free (a hyperstatic network has more unknowns than equations).

use crate::contact::vec3::*;

/// The result of a projection.
#[derive(Clone, Debug)]
pub struct Balanced {
    /// Normal forces (not clipped: a negative value is a tension the prior and the
    /// constraints together ask for) and tangential forces on i.
    pub fnorm: Vec<f64>,
    pub ft: Vec<Vec3>,
    /// CG iterations and the final relative residual |B x - b| / |b|.
    pub iterations: usize,
    pub residual: f64,
}

/// Contacts as seen by the solver.
pub struct Network<'a> {
    pub n_nodes: usize,
    pub edge_i: &'a [u32],
    pub edge_j: &'a [u32],
    /// Unit normals from j to i and branch lengths.
    pub normals: &'a [Vec3],
    pub lengths: &'a [f64],
}

impl Network<'_> {
    fn rows(&self) -> usize {
        6 * self.n_nodes + 1
    }

    /// y = B x for x = (f_n, u).
    fn apply(&self, fnorm: &[f64], u: &[Vec3], lmean: f64, y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let n6 = 6 * self.n_nodes;
        for c in 0..fnorm.len() {
            let n = self.normals[c];
            let t = sub3(&u[c], &scale3(dot3(&u[c], &n), &n));
            let f = add3(&scale3(fnorm[c], &n), &t);
            let tq = scale3(-1.0, &cross3(&n, &t));
            let (i, j) = (self.edge_i[c] as usize, self.edge_j[c] as usize);
            for d in 0..3 {
                y[6 * i + d] += f[d];
                y[6 * j + d] -= f[d];
                y[6 * i + 3 + d] += tq[d];
                y[6 * j + 3 + d] += tq[d];
            }
            y[n6] += fnorm[c] * self.lengths[c] / lmean;
        }
    }

    /// (g_n, g_u) = B^T v.
    fn apply_t(&self, v: &[f64], lmean: f64, gn: &mut [f64], gu: &mut [Vec3]) {
        let n6 = 6 * self.n_nodes;
        for c in 0..gn.len() {
            let n = self.normals[c];
            let (i, j) = (self.edge_i[c] as usize, self.edge_j[c] as usize);
            let df = [v[6 * i] - v[6 * j], v[6 * i + 1] - v[6 * j + 1], v[6 * i + 2] - v[6 * j + 2]];
            let st = [v[6 * i + 3] + v[6 * j + 3], v[6 * i + 4] + v[6 * j + 4], v[6 * i + 5] + v[6 * j + 5]];
            gn[c] = dot3(&n, &df) + v[n6] * self.lengths[c] / lmean;
            let pf = sub3(&df, &scale3(dot3(&df, &n), &n));
            gu[c] = add3(&pf, &cross3(&n, &st));
        }
    }
}

/// The forces closest to `prior_fn` (tangential prior 0) that satisfy equilibrium and the virial
/// `virial` (None: the prior's own, sum p_c l_c). `wt`: the weight of the tangential forces
/// against the normal ones in the norm (small: tangential forces are costly).
pub fn balance(net: &Network, prior_fn: &[f64], virial: Option<f64>, wt: f64, tol: f64, max_iter: usize) -> Balanced {
    let ne = prior_fn.len();
    let nr = net.rows();
    let lmean = net.lengths.iter().sum::<f64>() / ne.max(1) as f64;
    let w = virial.unwrap_or_else(|| prior_fn.iter().zip(net.lengths).map(|(f, l)| f * l).sum());
    let zero_u = vec![[0.0; 3]; ne];
    let mut r = vec![0.0; nr];
    net.apply(prior_fn, &zero_u, lmean, &mut r);
    r[nr - 1] -= w / lmean;
    // K v = B M^-1 B^T v
    let (mut gn, mut gu) = (vec![0.0; ne], vec![[0.0; 3]; ne]);
    let mut kv = |v: &[f64], out: &mut [f64]| {
        net.apply_t(v, lmean, &mut gn, &mut gu);
        for g in gu.iter_mut() {
            *g = scale3(wt, g);
        }
        net.apply(&gn, &gu, lmean, out);
    };
    // Jacobi preconditioner: the diagonal of K
    let mut diag = vec![0.0; nr];
    for c in 0..ne {
        let n = net.normals[c];
        for a in [net.edge_i[c] as usize, net.edge_j[c] as usize] {
            for d in 0..3 {
                diag[6 * a + d] += n[d] * n[d] + wt * (1.0 - n[d] * n[d]);
                diag[6 * a + 3 + d] += wt * (1.0 - n[d] * n[d]);
            }
        }
        diag[nr - 1] += (net.lengths[c] / lmean).powi(2);
    }
    let pre: Vec<f64> = diag.iter().map(|&d| if d > 1e-300 { 1.0 / d } else { 0.0 }).collect();
    let bnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    let scale = (w / lmean).abs().max(1e-300);
    let mut lam = vec![0.0; nr];
    let mut z: Vec<f64> = r.iter().zip(&pre).map(|(a, b)| a * b).collect();
    let mut p = z.clone();
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let mut kp = vec![0.0; nr];
    let mut it = 0;
    let mut res = bnorm / scale;
    while it < max_iter && res > tol {
        kv(&p, &mut kp);
        let pkp: f64 = p.iter().zip(&kp).map(|(a, b)| a * b).sum();
        if !(pkp > 0.0) {
            break;
        }
        let alpha = rz / pkp;
        for k in 0..nr {
            lam[k] += alpha * p[k];
            r[k] -= alpha * kp[k];
        }
        res = r.iter().map(|v| v * v).sum::<f64>().sqrt() / scale;
        for k in 0..nr {
            z[k] = r[k] * pre[k];
        }
        let rz2: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz2 / rz;
        rz = rz2;
        for k in 0..nr {
            p[k] = z[k] + beta * p[k];
        }
        it += 1;
    }
    net.apply_t(&lam, lmean, &mut gn, &mut gu);
    let fnorm: Vec<f64> = prior_fn.iter().zip(&gn).map(|(p, g)| p - g).collect();
    let ft: Vec<Vec3> = (0..ne)
        .map(|c| {
            let n = net.normals[c];
            let u = scale3(-wt, &gu[c]);
            sub3(&u, &scale3(dot3(&u, &n), &n))
        })
        .collect();
    Balanced { fnorm, ft, iterations: it, residual: res }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_periodic_ring_is_balanced_exactly_and_a_balanced_prior_is_kept() {
        // three spheres on a periodic line: contacts 1-0, 2-1 and 0-2 (through the boundary), all
        // with normal +x; equilibrium makes the three forces equal, the virial sets them to W / 3
        let normals = [[1.0, 0.0, 0.0]; 3];
        let (ei, ej) = ([1u32, 2, 0], [0u32, 1, 2]);
        let lengths = [1.0, 1.0, 1.0];
        let net = Network { n_nodes: 3, edge_i: &ei, edge_j: &ej, normals: &normals, lengths: &lengths };
        let b = balance(&net, &[2.0, 1.0, 0.5], Some(3.0), 0.1, 1e-13, 1000);
        assert!(b.residual < 1e-12, "{b:?}");
        assert!(b.fnorm.iter().all(|f| (f - 1.0).abs() < 1e-10) && b.ft.iter().all(|t| len3(t) < 1e-10), "{b:?}");
        // a balanced prior comes back unchanged, without iterations
        let b = balance(&net, &[1.5, 1.5, 1.5], None, 0.1, 1e-12, 100);
        assert!(b.fnorm.iter().all(|f| (f - 1.5).abs() < 1e-12) && b.iterations == 0, "{b:?}");
    }
}
