//! A model driving particles: forces on the states of a data-set window and K-step rollouts with
//! the integrator LAMMPS uses (fix nve/sphere, velocity Verlet, in its half-step form:
//! v(n+1/2) = v(n-1/2) + dt F(n)/m, x(n+1) = remap(x(n)) + dt v(n+1/2), and the same for the
//! angular velocity with I = 0.4 m r^2). See `crate::dataset::window` for the states.
//!
//! The contacts of a state are the window's candidate pairs that touch in it; their tangential
//! history is the recorded one of that step (zero for a pair that does not touch in the data).
//! A rollout therefore follows the predicted positions and velocities while the history and the
//! box are those of the data (the box is prescribed by fix deform anyway). This native rollout is
//! the reference for the differentiable one the trainer uses (`crate::train::rollout`).

use crate::contact::vec3::*;
use crate::contact::{contact_geometry, contact_torques, separation, GeometryNeeds};
use crate::dataset::window::{remap, Window, SPHERE_INERTIA};
use crate::model::features::{damping_factor, edge_features, n_edge_features, OutputUnit, EDGE_DELTA_OVER_R};
use crate::model::graph::{node_features, Graph};
use crate::model::Model;
use ndarray::Array2;

/// Positions the force call sees, half-step velocities and angular velocities [N].
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    pub omega: Vec<Vec3>,
}

impl State {
    /// The recorded state of call `n` of a window.
    pub fn of_call(w: &Window, n: usize) -> State {
        let c = &w.calls[n];
        State { x: c.x.clone(), v: c.v.clone(), omega: c.omega.clone() }
    }
}

/// The contact graph of state `s` at call `n`: the candidate pairs that touch, with the call's
/// recorded history; returns the graph and the pair index of each edge.
/// `force_scale(R_eff)` is the data's analytic force scale, `unit` the model's output unit.
/// `damping` is the edge feature that is the frames' damping unit (None: 1;
/// `crate::model::features::DampingUnit::column`).
#[allow(clippy::too_many_arguments)]
pub fn state_graph(w: &Window, n: usize, s: &State, friction: bool, force_scale: &dyn Fn(f64) -> f64, unit: OutputUnit, material: &[f64], damping: Option<usize>) -> (Graph, Vec<usize>) {
    let c = &w.calls[n];
    let ng = n_edge_features(friction);
    let nf = ng + material.len();
    let (mut ei, mut ej, mut rows, mut frames, mut ids) = (vec![], vec![], vec![], vec![], vec![]);
    for (k, p) in w.pairs.iter().enumerate() {
        let st = w.pair_state(&s.x, &s.v, &s.omega, &c.box_len, p);
        let sep = separation(&st.xi, &st.xj, st.radi, st.radj);
        if !sep.touching() {
            continue;
        }
        let g = contact_geometry(&st, &sep, GeometryNeeds::default());
        let mut fx = vec![0.0; nf];
        let mut frame = edge_features(&g, friction.then_some(&c.history[k]), force_scale(g.reff), unit, &mut fx[..ng]);
        fx[ng..].copy_from_slice(material);
        frame.damping = damping_factor(damping, &fx);
        frames.push(frame);
        rows.extend(fx);
        ei.push(p.i);
        ej.push(p.j);
        ids.push(k);
    }
    let n_nodes = w.radius.len();
    let node_x = node_features(n_nodes, &ei, &ej, &w.radius, None);
    let edge_x = Array2::from_shape_vec((ei.len(), nf), rows).expect("rows of nf features");
    (Graph { n_nodes, edge_i: ei, edge_j: ej, edge_x, node_x, frames, agg: None }, ids)
}

/// Per-atom force and torque of the model in state `s` at call `n`.
/// `material`: the values of the model's material inputs for the window's law.
pub fn model_forces(model: &Model, w: &Window, n: usize, s: &State, force_scale: &dyn Fn(f64) -> f64, material: &[f64]) -> (Vec<Vec3>, Vec<Vec3>) {
    let (g, _) = state_graph(w, n, s, model.meta.friction, force_scale, model.meta.output_unit, material, model.meta.damping_column());
    let p = model.predict(&g);
    let nn = w.radius.len();
    let (mut f, mut t) = (vec![[0.0; 3]; nn], vec![[0.0; 3]; nn]);
    for (e, fr) in g.frames.iter().enumerate() {
        let (i, j) = (g.edge_i[e] as usize, g.edge_j[e] as usize);
        let force = add3(&scale3(p.fn_total[e], &fr.n), &p.ft[e]);
        f[i] = add3(&f[i], &force);
        f[j] = sub3(&f[j], &force);
        // lever arms as pair granular (delta from the feature delta/R)
        let delta = g.edge_x[[e, EDGE_DELTA_OVER_R]] * w.radius[i] * w.radius[j] / (w.radius[i] + w.radius[j]);
        let (ti, tj) = contact_torques(&fr.n, &p.ft[e], w.radius[i], w.radius[j], delta);
        t[i] = add3(&t[i], &ti);
        t[j] = add3(&t[j], &tj);
    }
    (f, t)
}

/// One step from call `n` (forces `f`, torques `t` of that call) to the state of call n + 1.
pub fn advance(w: &Window, n: usize, s: &State, f: &[Vec3], t: &[Vec3]) -> State {
    let dt = w.dt;
    let nn = w.radius.len();
    let mut out = State { x: Vec::with_capacity(nn), v: Vec::with_capacity(nn), omega: Vec::with_capacity(nn) };
    for a in 0..nn {
        let (m, r) = (w.mass[a], w.radius[a]);
        let v = add3(&s.v[a], &scale3(dt / m, &f[a]));
        let om = add3(&s.omega[a], &scale3(dt / (SPHERE_INERTIA * m * r * r), &t[a]));
        let u = remap(&s.x[a], &w.box_lo[n - 1], &w.box_hi[n - 1], &w.box_lo[n], &w.box_hi[n], w.dim);
        out.x.push(add3(&u, &scale3(dt, &v)));
        out.v.push(v);
        out.omega.push(om);
    }
    out
}

/// The states of calls n0 + 1 ..= n0 + k predicted from the recorded state of call n0 (n0 >= 1).
pub fn rollout(model: &Model, w: &Window, n0: usize, k: usize, force_scale: &dyn Fn(f64) -> f64, material: &[f64]) -> Vec<State> {
    assert!(n0 >= 1 && n0 + k < w.frames(), "rollout beyond the window");
    let mut s = State::of_call(w, n0);
    let mut out = Vec::with_capacity(k);
    for step in 0..k {
        let (f, t) = model_forces(model, w, n0 + step, &s, force_scale, material);
        s = advance(w, n0 + step, &s, &f, &t);
        out.push(s.clone());
    }
    out
}

/// Errors of a model on a window, against the recorded trajectory.
#[derive(Clone, Copy, Debug, Default)]
pub struct WindowErrors {
    /// Relative RMS error of the one-step accelerations F/m over all atoms and calls 1..W-2:
    /// sqrt(sum |a_model - a_fd|^2 / sum |a_fd|^2), a_fd from positions alone.
    pub accel_rel_rmse: f64,
    /// Largest position error after `k` rollout steps, over all atoms and start calls, in mean
    /// particle diameters.
    pub rollout_max_diam: f64,
    /// RMS of the same error divided by dt^2 sigma_a k (k + 1) / 2 (sigma_a: RMS acceleration):
    /// the acceleration error that the position error amounts to, relative.
    pub rollout_rel: f64,
    pub rollout_steps: usize,
}

/// One-step accelerations and K-step rollouts of `model` on window `w`; `accel_fd[n - 1]` are the
/// recorded finite-difference accelerations of call n (`win/accel_fd`).
pub fn window_errors(model: &Model, w: &Window, accel_fd: &[Vec<Vec3>], k: usize, force_scale: &dyn Fn(f64) -> f64, material: &[f64]) -> WindowErrors {
    let nn = w.radius.len();
    let (mut num, mut den) = (0.0, 0.0);
    for (m, a_fd) in accel_fd.iter().enumerate() {
        let n = m + 1;
        let (f, _) = model_forces(model, w, n, &State::of_call(w, n), force_scale, material);
        for a in 0..nn {
            num += lensq3(&sub3(&scale3(1.0 / w.mass[a], &f[a]), &a_fd[a]));
            den += lensq3(&a_fd[a]);
        }
    }
    let sigma_a = (den / (accel_fd.len() * nn) as f64).sqrt();
    let diam = 2.0 * w.radius.iter().sum::<f64>() / nn as f64;
    let (mut worst, mut sq, mut cnt) = (0.0f64, 0.0, 0usize);
    if k > 0 {
        let c = (k * (k + 1)) as f64 / 2.0;
        for n0 in 1..w.frames().saturating_sub(k) {
            let pred = rollout(model, w, n0, k, force_scale, material);
            let truth = &w.calls[n0 + k].x;
            for a in 0..nn {
                let e = len3(&sub3(&pred[k - 1].x[a], &truth[a]));
                worst = worst.max(e / diam);
                sq += (e / (w.dt * w.dt * sigma_a * c)).powi(2);
                cnt += 1;
            }
        }
    }
    WindowErrors {
        accel_rel_rmse: (num / den).sqrt(),
        rollout_max_diam: worst,
        rollout_rel: if cnt > 0 { (sq / cnt as f64).sqrt() } else { f64::NAN },
        rollout_steps: k,
    }
}
