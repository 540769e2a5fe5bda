//! The losses from positions alone: K-step autoregressive rollouts on the windows of the training
//! runs, differentiable in tch, with the integrator LAMMPS uses (see `crate::eval::rollout`, the
//! native version this mirrors step by step, and `crate::dataset::window` for the states).
//!
//! From the recorded state of call n0 (positions x, half-step velocities v and angular
//! velocities w), each step builds the contacts of the current predicted positions among the
//! window's candidate pairs, evaluates the network, and advances
//!   v <- v + dt F/m,  w <- w + dt T/(0.4 m r^2),  x <- remap(x) + dt v.
//! The loss is the multi-step loss of the design,
//!   L = sum_k lambda_k mean_atoms |x_hat(n0+k) - x(n0+k)|^2 / (dt^2 sigma_a k(k+1)/2)^2 / sum_k lambda_k,
//! lambda_k = decay^(k-1), sigma_a the RMS recorded acceleration of the training windows. The
//! divisor is the position error that a constant relative acceleration error of 1 gives after k
//! steps, so every term is of order (acceleration error / sigma_a)^2; the k = 1 term is exactly
//! the one-step acceleration loss |a_hat - a_fd|^2 / sigma_a^2 with a_fd from positions alone.

use super::stats::Stats;
use crate::contact::torque_lever;
use super::net::TchNet;
use crate::dataset::window::{Window, SPHERE_INERTIA};
use crate::model::features::OutputUnit;
use tch::{Kind, Tensor};

/// What a rollout batch needs, as tensors (f64 unless said otherwise).
pub struct RolloutBatch {
    pub k: usize,
    /// Initial state [N,3].
    x0: Tensor,
    v0: Tensor,
    w0: Tensor,
    inv_mass: Tensor,
    inv_inertia: Tensor,
    radius: Tensor,
    /// Candidate pairs: node rows (int64 [P]) and constants [P] / [P,1].
    pi: Tensor,
    pj: Tensor,
    radi: Tensor,
    radj: Tensor,
    reff: Tensor,
    fs: Tensor,
    vs: Tensor,
    /// Per step k (call n0 + k): periodic shift of each pair [P,3], recorded history [P,3],
    /// remap u = a + b x [N,3] each, target positions of call n0 + k + 1 [N,3].
    shift: Vec<Tensor>,
    hist: Vec<Tensor>,
    remap_a: Vec<Tensor>,
    remap_b: Vec<Tensor>,
    target: Vec<Tensor>,
    /// dt per node [N,1] and the loss divisors dt^2 sigma_a k(k+1)/2 per node, per step [N,1].
    dt: Tensor,
    scale: Vec<Tensor>,
    /// Sample of each candidate pair (int64 [P]) and the number of samples.
    sample: Tensor,
    samples: i64,
    /// With recorded pressures (strided trajectories), per step: the recorded virial pressure
    /// tensor of each sample [S,6], its volume [S,1] and the pressure scale [S,1] (the mean of
    /// the recorded normal components, at least 1e-12 of the largest).
    pressure: Option<Vec<(Tensor, Tensor, Tensor)>>,
    /// With friction, for a coarse model: the Coulomb bound (1 + tol) mu of each pair [P,1],
    /// onto which the tangential force is scaled as the pair style does at a coarse timestep.
    coulomb: Option<Tensor>,
}

fn t2(v: &[[f64; 3]]) -> Tensor {
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    Tensor::from_slice(&flat).view([v.len() as i64, 3])
}

fn col(v: &[f64]) -> Tensor {
    Tensor::from_slice(v).view([v.len() as i64, 1])
}

/// RMS recorded acceleration |a| over all atoms and calls of the given windows (the accelerations
/// are the `win/accel_fd` tensors, [W-2][N]).
pub fn sigma_a(accels: &[&Vec<Vec<[f64; 3]>>]) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for a in accels {
        for frame in a.iter() {
            for v in frame {
                s += v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                n += 1;
            }
        }
    }
    (s / n.max(1) as f64).sqrt()
}

impl RolloutBatch {
    /// The samples (window, start call n0 >= 1) as one batch of `k` steps; `force_scale(w, R)` is
    /// the force scale of window w's analytic model.
    pub fn new(samples: &[(&Window, usize)], k: usize, sigma_a: f64, force_scale: &dyn Fn(usize, f64) -> f64, window_ids: &[usize]) -> RolloutBatch {
        let (mut x0, mut v0, mut w0, mut im, mut ii, mut rad) = (vec![], vec![], vec![], vec![], vec![], vec![]);
        let (mut pi, mut pj, mut radi, mut radj, mut reff, mut fs, mut vs) = (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
        let mut shift = vec![vec![]; k];
        let mut hist = vec![vec![]; k];
        let mut ra = vec![vec![]; k];
        let mut rb = vec![vec![]; k];
        let mut target = vec![vec![]; k];
        let mut scale = vec![vec![]; k];
        let mut dts = vec![];
        let mut psample = vec![];
        let has_p = samples.iter().all(|(w, n0)| (0..k).all(|st| w.calls[n0 + st].pressure.is_some()));
        let mut press: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = vec![(vec![], vec![], vec![]); k];
        let mut off = 0i64;
        for (s, &(w, n0)) in samples.iter().enumerate() {
            assert!(n0 >= 1 && n0 + k < w.frames(), "rollout sample beyond the window");
            let c0 = &w.calls[n0];
            let nn = w.radius.len();
            x0.extend_from_slice(&c0.x);
            v0.extend_from_slice(&c0.v);
            w0.extend_from_slice(&c0.omega);
            for a in 0..nn {
                im.push(1.0 / w.mass[a]);
                ii.push(1.0 / (SPHERE_INERTIA * w.mass[a] * w.radius[a] * w.radius[a]));
                rad.push(w.radius[a]);
                dts.push(w.dt);
            }
            for p in &w.pairs {
                let (i, j) = (p.i as usize, p.j as usize);
                psample.push(s as i64);
                pi.push(off + i as i64);
                pj.push(off + j as i64);
                let (ri, rj) = (w.radius[i], w.radius[j]);
                let r = ri * rj / (ri + rj);
                let (mi, mj) = (w.mass[i], w.mass[j]);
                let f = force_scale(window_ids[s], r);
                radi.push(ri);
                radj.push(rj);
                reff.push(r);
                fs.push(f);
                vs.push((f * r / (mi * mj / (mi + mj))).sqrt());
            }
            for step in 0..k {
                let n = n0 + step;
                let c = &w.calls[n];
                for (q, p) in w.pairs.iter().enumerate() {
                    shift[step].push([0, 1, 2].map(|dd| p.image[dd] * c.box_len[dd]));
                    hist[step].push(c.history[q]);
                }
                // u = lo_n + (x - lo_{n-1}) L_n / L_{n-1}
                let (lo0, hi0, lo1, hi1) = (w.box_lo[n - 1], w.box_hi[n - 1], w.box_lo[n], w.box_hi[n]);
                let d = w.dim;
                let b = [0, 1, 2].map(|dd| if dd < d { (hi1[dd] - lo1[dd]) / (hi0[dd] - lo0[dd]) } else { 1.0 });
                let a = [0, 1, 2].map(|dd| if dd < d { lo1[dd] - lo0[dd] * b[dd] } else { 0.0 });
                let cdiv = w.dt * w.dt * sigma_a * ((step + 1) * (step + 2)) as f64 / 2.0;
                for _ in 0..nn {
                    ra[step].push(a);
                    rb[step].push(b);
                    scale[step].push(cdiv);
                }
                target[step].extend_from_slice(&w.calls[n + 1].x);
                if has_p {
                    // the pressure of the state the forces of call n see
                    let pr = w.calls[n].pressure.expect("recorded pressure");
                    let l = c.box_len;
                    let vol = (0..w.dim).map(|dd| l[dd]).product::<f64>();
                    let mean = (pr[0] + pr[1] + if w.dim == 3 { pr[2] } else { 0.0 }) / w.dim as f64;
                    let big = pr.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                    press[step].0.extend_from_slice(&pr);
                    press[step].1.push(vol);
                    press[step].2.push(mean.abs().max(1e-12 * big).max(f64::MIN_POSITIVE));
                }
            }
            off += nn as i64;
        }
        RolloutBatch {
            k,
            x0: t2(&x0),
            v0: t2(&v0),
            w0: t2(&w0),
            inv_mass: col(&im),
            inv_inertia: col(&ii),
            radius: col(&rad),
            pi: Tensor::from_slice(&pi),
            pj: Tensor::from_slice(&pj),
            radi: col(&radi),
            radj: col(&radj),
            reff: col(&reff),
            fs: col(&fs),
            vs: col(&vs),
            shift: shift.iter().map(|v| t2(v)).collect(),
            hist: hist.iter().map(|v| t2(v)).collect(),
            remap_a: ra.iter().map(|v| t2(v)).collect(),
            remap_b: rb.iter().map(|v| t2(v)).collect(),
            target: target.iter().map(|v| t2(v)).collect(),
            dt: col(&dts),
            scale: scale.iter().map(|v| col(v)).collect(),
            sample: Tensor::from_slice(&psample),
            samples: samples.len() as i64,
            pressure: has_p.then(|| press.iter().map(|(p, v, sc)| (Tensor::from_slice(p).view([-1, 6]), col(v), col(sc))).collect()),
            coulomb: None,
        }
    }

    /// The tangential force of every step scaled onto (1 + `tol`) mu |F_n|, `mu[s]` the friction
    /// coefficient of sample s: what `pair_style gnn` does to a coarse model's contact above the
    /// Coulomb bound (`coulomb_tol`), so that training rolls out what LAMMPS will run.
    pub fn with_coulomb_cap(mut self, mu: &[f64], tol: f64) -> RolloutBatch {
        assert_eq!(mu.len() as i64, self.samples, "one friction coefficient per sample");
        let m: Vec<f64> = mu.iter().map(|m| m * (1.0 + tol)).collect();
        self.coulomb = Some(Tensor::from_slice(&m).index_select(0, &self.sample).unsqueeze(1));
        self
    }
}

fn norm_rows(a: &Tensor) -> Tensor {
    (a.square().sum_dim_intlist(1, true, Kind::Double) + 1e-300).sqrt()
}

/// Per-atom force and torque of the network in state (x, v, w) at step `k` of the batch [N,3],
/// and the virial sum_c b_a f_b of each sample (components xx yy zz xy xz yz) [S,6].
fn forces(net: &TchNet, b: &RolloutBatch, st: &Stats, friction: bool, kind: Kind, k: usize, x: &Tensor, v: &Tensor, w: &Tensor) -> (Tensor, Tensor, Tensor) {
    let dx_all = x.index_select(0, &b.pi) - x.index_select(0, &b.pj) + &b.shift[k];
    let r_all = norm_rows(&dx_all);
    let radsum = &b.radi + &b.radj;
    let touch = (&radsum - &r_all).squeeze_dim(1).gt(0.0).nonzero().squeeze_dim(1);
    let sel = |t: &Tensor| t.index_select(0, &touch);
    let (dx, r, pi, pj) = (sel(&dx_all), sel(&r_all), sel(&b.pi), sel(&b.pj));
    let (radi, radj, reff, fs, vs) = (sel(&b.radi), sel(&b.radj), sel(&b.reff), sel(&b.fs), sel(&b.vs));
    let delta = &radi + &radj - &r;
    let n = &dx / &r;
    let vr = v.index_select(0, &pi) - v.index_select(0, &pj);
    let vn = (&vr * &n).sum_dim_intlist(1, true, Kind::Double);
    let vt = &vr - &vn * &n;
    let wr = &radi * w.index_select(0, &pi) + &radj * w.index_select(0, &pj);
    let vtr = &vt - wr.linalg_cross(&n, 1);
    let vtn = &vtr / &vs;
    let mut cols = vec![&delta / &reff, &vn / &vs];
    let h = sel(&b.hist[k]);
    let xi = &h / &reff;
    if friction {
        cols.push(norm_rows(&vtn));
        cols.push(norm_rows(&xi));
        cols.push((&xi * &vtn).sum_dim_intlist(1, true, Kind::Double));
        cols.push((&xi * &n).sum_dim_intlist(1, true, Kind::Double));
    }
    let ex = Tensor::cat(&cols, 1);
    let nn = x.size()[0];
    // node features: contacts / 6 and radius over the mean radius of the contacting neighbours
    let ones = Tensor::ones_like(&r);
    let deg = Tensor::zeros([nn, 1], (Kind::Double, x.device())).index_add(0, &pi, &ones).index_add(0, &pj, &ones);
    let rsum = Tensor::zeros([nn, 1], (Kind::Double, x.device())).index_add(0, &pi, &radj).index_add(0, &pj, &radi);
    let ratio = (&b.radius * &deg / rsum.clamp_min(1e-300)).where_self(&deg.gt(0.0), &Tensor::ones_like(&deg));
    let nx = Tensor::cat(&[&deg / 6.0, ratio], 1);
    let norm = |t: &Tensor, nz: &crate::model::normalization::Normalizer| {
        let m = Tensor::from_slice(nz.mean.as_slice().unwrap()).view([1, -1]);
        let s = Tensor::from_slice(nz.std.as_slice().unwrap()).view([1, -1]);
        ((t - m) / s).to_kind(kind)
    };
    let o = net.forward(&norm(&ex, &st.edge), &norm(&nx, &st.node), &pi, &pj).to_kind(Kind::Double);
    let y0 = o.select(1, 0).unsqueeze(1) * st.out.scale[0] + st.out.shift[0];
    // the output scales F_o of the model's unit in this state (features::OutputUnit::scales)
    let (fs, fst) = {
        // the contact loads (L_n, L_t) of features::contact_loads
        let loads = |exponent: f64| {
            let d = &delta / &reff;
            let (elastic, spring, viscous) = if exponent == 1.5 {
                let s = d.sqrt();
                (&d * &s, s.shallow_clone(), s.sqrt())
            } else if exponent == 1.0 {
                (d.shallow_clone(), d.ones_like(), d.ones_like())
            } else {
                (d.pow_tensor_scalar(exponent), d.pow_tensor_scalar(exponent - 1.0), d.pow_tensor_scalar(0.5 * (exponent - 1.0)))
            };
            let ln = (elastic + (&vn / &vs).abs() * &viscous).clamp_min(f64::MIN_POSITIVE);
            let lt = (spring * norm_rows(&xi) + norm_rows(&vtn) * &viscous).clamp_min(f64::MIN_POSITIVE);
            (ln, lt)
        };
        match st.unit {
            OutputUnit::ForceScale => (fs.shallow_clone(), fs),
            OutputUnit::ContactLoad { exponent } => {
                let (ln, lt) = loads(exponent);
                (&fs * ln, &fs * lt)
            }
            OutputUnit::TangentialLoad { exponent } => (fs.shallow_clone(), &fs * loads(exponent).1),
        }
    };
    let fnl = &fs * y0;
    let mut fvec = &fnl * &n;
    let nn3 = [nn, 3];
    let mut torque = Tensor::zeros(nn3, (Kind::Double, x.device()));
    if friction {
        let bxi = &xi / (norm_rows(&xi) + st.basis_eps[0]);
        let bv = &vtn / (norm_rows(&vtn) + st.basis_eps[1]);
        let c1 = o.select(1, 1).unsqueeze(1) * st.out.scale[1];
        let c2 = o.select(1, 2).unsqueeze(1) * st.out.scale[2];
        let mut ft = &fst * (c1 * bxi + c2 * bv);
        if let Some(cap) = &b.coulomb {
            // onto the bound, as the pair style: |F_t| <= (1 + tol) mu |F_n|
            let bound = cap.index_select(0, &touch) * fnl.abs();
            let mag = norm_rows(&ft);
            ft = &ft * (&bound / &mag).clamp_max(1.0);
        }
        let tq = -n.linalg_cross(&ft, 1);
        torque = torque.index_add(0, &pi, &(torque_lever(radi.shallow_clone(), delta.shallow_clone()) * &tq)).index_add(0, &pj, &(torque_lever(radj.shallow_clone(), delta.shallow_clone()) * &tq));
        fvec = fvec + ft;
    }
    let force = Tensor::zeros(nn3, (Kind::Double, x.device())).index_add(0, &pi, &fvec).index_add(0, &pj, &(-&fvec));
    let comp = |a: i64, c: i64| dx.select(1, a).unsqueeze(1) * fvec.select(1, c).unsqueeze(1);
    let per_pair = Tensor::cat(&[comp(0, 0), comp(1, 1), comp(2, 2), comp(0, 1), comp(0, 2), comp(1, 2)], 1);
    let virial = Tensor::zeros([b.samples, 6], (Kind::Double, x.device())).index_add(0, &b.sample.index_select(0, &touch), &per_pair);
    (force, torque, virial)
}

/// Predicted positions of the K steps, [N,3] each.
pub fn rollout(net: &TchNet, b: &RolloutBatch, st: &Stats, friction: bool, kind: Kind) -> Vec<Tensor> {
    rollout_with_virial(net, b, st, friction, kind).into_iter().map(|(x, _)| x).collect()
}

/// Predicted positions of the K steps [N,3] and the virial of the forces that moved them to
/// there (step k's forces, at the positions of step k - 1) [S,6].
fn rollout_with_virial(net: &TchNet, b: &RolloutBatch, st: &Stats, friction: bool, kind: Kind) -> Vec<(Tensor, Tensor)> {
    let (mut x, mut v, mut w) = (b.x0.shallow_clone(), b.v0.shallow_clone(), b.w0.shallow_clone());
    let mut out = Vec::with_capacity(b.k);
    for k in 0..b.k {
        let (f, t, vir) = forces(net, b, st, friction, kind, k, &x, &v, &w);
        v = &v + &b.dt * &b.inv_mass * f;
        w = &w + &b.dt * &b.inv_inertia * t;
        x = &b.remap_a[k] + &b.remap_b[k] * &x + &b.dt * &v;
        out.push((x.shallow_clone(), vir));
    }
    out
}

/// The multi-step loss of a batch (module doc) and its per-step terms; with `stress_weight` > 0
/// and recorded pressures (coarse windows), plus stress_weight times the mean over steps and
/// samples of |P_hat - P|^2 / p^2 over the six components, P_hat = sum_c b (x) f / V of the
/// forces each step applies, P the recorded virial pressure of the same state, p its mean
/// normal component (so that `compute pressure` in a coarse run gives DEM's stress).
pub fn rollout_loss(net: &TchNet, b: &RolloutBatch, st: &Stats, friction: bool, kind: Kind, decay: f64, stress_weight: f64) -> (Tensor, Vec<f64>) {
    let xs = rollout_with_virial(net, b, st, friction, kind);
    let (mut total, mut wsum, mut terms) = (Tensor::from(0.0f64), 0.0, vec![]);
    let mut stress = Tensor::from(0.0f64);
    for (k, (x, vir)) in xs.iter().enumerate() {
        let e = ((x - &b.target[k]) / &b.scale[k]).square().sum_dim_intlist(1, false, Kind::Double).mean(Kind::Double);
        let lam = decay.powi(k as i32);
        terms.push(e.double_value(&[]));
        total = total + e * lam;
        wsum += lam;
        if let (Some(p), true) = (&b.pressure, stress_weight > 0.0) {
            let (rec, vol, scale) = &p[k];
            stress = stress + ((vir / vol - rec) / scale).square().sum_dim_intlist(1, false, Kind::Double).mean(Kind::Double) / b.k as f64;
        }
    }
    (total / wsum + stress * stress_weight, terms)
}
