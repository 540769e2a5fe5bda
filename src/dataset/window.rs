//! The dense window of a run (`win/*`, W consecutive steps) turned back into what each step's
//! force computation saw: positions, velocities, angular velocities, box and contact list with
//! the tangential history. This is what training from positions alone needs (the acceleration
//! and rollout losses of `crate::train::rollout`).
//!
//! LAMMPS's velocity Verlet with `fix deform ... remap x` does, in step n:
//!   v(n-1/2) = v(n-1) + dt/2 f(n-1)/m,   x_int(n) = u(n-1) + dt v(n-1/2),
//!   forces at x_int(n) with v(n-1/2), omega(n-1/2), in the box of step n-1,
//!   v(n) = v(n-1/2) + dt/2 f(n)/m,       u(n) = remap(x_int(n)) (box of step n-1 onto box n),
//! where u(n) is the dumped (unwrapped) position. So the force call of step n >= 1 sees
//!   x_int(n) = unremap(u(n)),  v(n-1/2) = (x_int(n) - u(n-1)) / dt,
//!   omega(n-1/2) = omega(n-1) + dt/2 T(n-1) / (0.4 m r^2)           (fix nve/sphere),
//! all from dumped values; frame 0 is the run's setup call (full-step v(0), no history update).
//! The history starts from the snapshot that precedes the window and advances with the run's
//! analytic model, exactly as the pair style does at inference (its analytic pass updates the
//! history of every contact before the network reads it). The analytic forces summed along the
//! reconstructed calls equal the recorded per-atom forces, which proves the reconstruction (tested).

use super::RunData;
use crate::contact::vec3::*;
use crate::contact::{evaluate, separation, ContactModel, PairState};
use crate::error::{GnnError, Result};
use std::collections::HashMap;

/// Moment-of-inertia factor of a solid sphere (I = 0.4 m r^2), as fix nve/sphere.
pub const SPHERE_INERTIA: f64 = 0.4;

/// One pair of the window's candidate list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowPair {
    pub i: u32,
    pub j: u32,
    /// Periodic image of j: the branch vector is x_i - x_j + image * L [lengths of the box].
    pub image: [f64; 3],
}

/// What the force call of one step saw. Vectors are 3-component (z = 0 in 2D).
#[derive(Clone, Debug)]
pub struct ForceCall {
    pub step: i64,
    /// Positions [N] [m], velocities [m/s], angular velocities [rad/s] the forces used.
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    pub omega: Vec<Vec3>,
    /// Periodic box lengths of the call [m].
    pub box_len: Vec3,
    /// Whether the call advanced the history (false for the setup call, frame 0).
    pub history_update: bool,
    /// Tangential history of each pair after this call (the value its force used), zero for a
    /// pair that does not touch; [pairs] [m].
    pub history: Vec<Vec3>,
    /// Recorded virial pressure tensor of the frame (xx yy zz xy xz yz, positive in
    /// compression, LAMMPS order: branch x_i - x_j first, force on i second) [pressure]; only
    /// the strided trajectories record it.
    pub pressure: Option<[f64; 6]>,
    /// Recorded per-atom force and torque of the call.
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    /// The same from the run's analytic model along the reconstructed states.
    pub analytic_force: Vec<Vec3>,
    pub analytic_torque: Vec<Vec3>,
}

/// Which recorded frames make a window: the tensor prefix (`win` or `traj`), the frame rows,
/// the timestep between them, and whether they are coarse steps (see `Window::coarse_from_run`).
struct Frames {
    key: &'static str,
    index: Vec<usize>,
    dt: f64,
    coarse: bool,
}

/// A run's window, reconstructed.
#[derive(Clone, Debug)]
pub struct Window {
    pub dim: usize,
    pub dt: f64,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Pairs that come within 5% of contact during the window, oriented as in the snapshot.
    pub pairs: Vec<WindowPair>,
    /// Force calls of frames 0..W.
    pub calls: Vec<ForceCall>,
    /// Box (lo, hi) of every frame, after the frame's remap [m].
    pub box_lo: Vec<Vec3>,
    pub box_hi: Vec<Vec3>,
    /// Dumped (unwrapped, remapped) positions u(n) [W][N].
    pub u: Vec<Vec<Vec3>>,
}

fn vec_of(a: &ndarray::ArrayViewD<f64>, idx: &[usize], d: usize) -> Vec3 {
    let mut v = [0.0; 3];
    let mut ix = idx.to_vec();
    ix.push(0);
    for (k, x) in v.iter_mut().enumerate().take(d) {
        *ix.last_mut().unwrap() = k;
        *x = a[ix.as_slice()];
    }
    v
}

/// Angular quantity (omega, torque): 3 columns in 3D, the z column in 2D.
fn rot_of(a: &ndarray::ArrayViewD<f64>, w: usize, n: usize, d: usize) -> Vec3 {
    if d == 3 {
        vec_of(a, &[w, n], 3)
    } else {
        [0.0, 0.0, a[[w, n, 0]]]
    }
}

/// The position of `u` before the remap from box (lo_prev, hi_prev) onto (lo, hi).
pub fn unremap(u: &Vec3, lo_prev: &Vec3, hi_prev: &Vec3, lo: &Vec3, hi: &Vec3, d: usize) -> Vec3 {
    let mut x = *u;
    for k in 0..d {
        x[k] = lo_prev[k] + (u[k] - lo[k]) * ((hi_prev[k] - lo_prev[k]) / (hi[k] - lo[k]));
    }
    x
}

/// The remap of fix deform: box (lo_prev, hi_prev) affinely onto (lo, hi).
pub fn remap(x: &Vec3, lo_prev: &Vec3, hi_prev: &Vec3, lo: &Vec3, hi: &Vec3, d: usize) -> Vec3 {
    let mut u = *x;
    for k in 0..d {
        u[k] = lo[k] + (x[k] - lo_prev[k]) * ((hi[k] - lo[k]) / (hi_prev[k] - lo_prev[k]));
    }
    u
}

impl Window {
    /// The pair state of `pair` with positions `x`, velocities `v` and angular velocities
    /// `omega` [N] in a periodic box of lengths `box_len`: x_i is the branch vector
    /// x_i - x_j + image L and x_j the origin. Serves the recorded calls and predicted states.
    pub fn pair_state(&self, x: &[Vec3], v: &[Vec3], omega: &[Vec3], box_len: &Vec3, p: &WindowPair) -> PairState {
        let (i, j) = (p.i as usize, p.j as usize);
        let dx = [0, 1, 2].map(|k| x[i][k] - x[j][k] + p.image[k] * box_len[k]);
        PairState::from_branch(dx, [v[i], v[j]], [omega[i], omega[j]], [self.radius[i], self.radius[j]], [self.mass[i], self.mass[j]])
    }

    /// Reconstructs the window of `run`; `model` is the run's analytic model (it advances the
    /// history). Fails for a run without a window.
    pub fn from_run(run: &RunData, model: &ContactModel) -> Result<Window> {
        if !run.has("win/pos") {
            return Err(GnnError::File { path: "win/*".into(), msg: "the run has no window (wlen = 0)".into() });
        }
        let nw = run.i64("win/step")?.len();
        Self::from_frames(run, model, &Frames { key: "win", index: (0..nw).collect(), dt: run.meta.dt, coarse: false })
    }

    /// The strided trajectories of `run` (`traj/*`, see scripts/gnndata/convert.py) as windows of
    /// coarse steps of `stride` run steps (a multiple of the recorded `traj/stride`): one window
    /// per trajectory, its calls `stride` steps apart, dt = stride * the run's dt. The half-step
    /// velocity of coarse call n is (x_int(n) - u(n-1)) / dt as for the dense window (the mean
    /// velocity over the coarse step); its angular velocity the mean of the recorded ones at the
    /// two ends; the history advances with the analytic model at the coarse dt, as the pair
    /// style's analytic pass does in a coarse run. Empty for a run without trajectories.
    pub fn coarse_from_run(run: &RunData, model: &ContactModel, stride: usize) -> Result<Vec<Window>> {
        if !run.has("traj/pos") {
            return Ok(vec![]);
        }
        let err = |m: String| GnnError::File { path: "traj/*".into(), msg: m };
        let rec = run.i64("traj/stride")?.iter().next().copied().unwrap_or(0) as usize;
        if stride == 0 || rec == 0 || stride % rec != 0 {
            return Err(err(format!("stride {stride} is not a multiple of the recorded trajectory stride {rec}")));
        }
        let m = stride / rec;
        let off: Vec<usize> = run.i64("traj/offset")?.iter().map(|&o| o as usize).collect();
        let mut out = vec![];
        for t in 0..off.len().saturating_sub(1) {
            let index: Vec<usize> = (off[t]..off[t + 1]).step_by(m).collect();
            if index.len() < 3 {
                return Err(err(format!("trajectory {t} has {} frames at stride {stride}: at least 3 are needed", index.len())));
            }
            out.push(Self::from_frames(run, model, &Frames { key: "traj", index, dt: run.meta.dt * stride as f64, coarse: true })?);
        }
        Ok(out)
    }

    /// Second differences of the calls' positions, (v(n+1/2) - v(n-1/2)) / dt for the calls
    /// n = 1..W-2 [W-2][N]: for the dense window exactly the recorded `win/accel_fd`.
    pub fn accelerations(&self) -> Vec<Vec<Vec3>> {
        (1..self.frames().saturating_sub(1))
            .map(|n| self.calls[n + 1].v.iter().zip(&self.calls[n].v).map(|(a, b)| scale3(1.0 / self.dt, &sub3(a, b))).collect())
            .collect()
    }

    fn from_frames(run: &RunData, model: &ContactModel, frames: &Frames) -> Result<Window> {
        let key = frames.key;
        let err = |m: String| GnnError::File {
            path: format!("{key}/*"),
            msg: m,
        };
        if model.normal.beyond_contact() {
            // its contacts' flag of being in contact beyond touching is not recorded in the runs
            return Err(err(format!("the {} normal model (in contact beyond touching) is not supported in training data", model.normal.name())));
        }
        let d = run.meta.dim;
        let dt = frames.dt;
        let friction = run.meta.friction;
        let pos = run.f64(&format!("{key}/pos"))?;
        let image = run.i32(&format!("{key}/image"))?;
        let vel = run.f64(&format!("{key}/vel"))?;
        let frc = run.f64(&format!("{key}/force"))?;
        let lo = run.f64(&format!("{key}/box_lo"))?;
        let hi = run.f64(&format!("{key}/box_hi"))?;
        let all_steps = run.i64(&format!("{key}/step"))?;
        let (omg, trq) = if friction {
            (Some(run.f64(&format!("{key}/omega"))?), Some(run.f64(&format!("{key}/torque"))?))
        } else {
            (None, None)
        };
        let fi = &frames.index;
        let press_key = format!("{key}/pressure");
        let press = if run.has(&press_key) { Some(run.f64(&press_key)?) } else { None };
        let steps: Vec<i64> = fi.iter().map(|&f| all_steps[f]).collect();
        let radius: Vec<f64> = run.f64("node/radius")?.iter().copied().collect();
        let mass: Vec<f64> = run.f64("node/mass")?.iter().copied().collect();
        let (nw, n) = (fi.len(), pos.shape()[1]);
        if nw < 3 {
            return Err(err(format!("window of {nw} frames: at least 3 are needed")));
        }
        let box_lo: Vec<Vec3> = (0..nw).map(|w| vec_of(&lo, &[fi[w]], d)).collect();
        let box_hi: Vec<Vec3> = (0..nw).map(|w| vec_of(&hi, &[fi[w]], d)).collect();
        let lens: Vec<Vec3> = (0..nw)
            .map(|w| {
                [0, 1, 2].map(|k| {
                    if k < d {
                        box_hi[w][k] - box_lo[w][k]
                    } else {
                        0.0
                    }
                })
            })
            .collect();
        let blen = |w: usize| lens[w];
        let u: Vec<Vec<Vec3>> = (0..nw)
            .map(|w| {
                let l = blen(w);
                (0..n)
                    .map(|a| {
                        let p = vec_of(&pos, &[fi[w], a], d);
                        [0, 1, 2].map(|k| {
                            if k < d {
                                p[k] + image[[fi[w], a, k]] as f64 * l[k]
                            } else {
                                0.0
                            }
                        })
                    })
                    .collect()
            })
            .collect();
        let zero = vec![[0.0; 3]; n];
        let rot = |a: &Option<ndarray::ArrayViewD<f64>>, w: usize| -> Vec<Vec3> {
            match a {
                Some(a) => (0..n).map(|k| rot_of(a, fi[w], k, d)).collect(),
                None => zero.clone(),
            }
        };

        // candidate pairs: within 5% of contact at frame 0, oriented as in the snapshot
        let snap_steps = run.i64("snap/step")?;
        let s0 = snap_steps
            .iter()
            .position(|&s| s == steps[0])
            .ok_or_else(|| {
                err(format!(
                    "no snapshot at the window's first step {}",
                    steps[0]
                ))
            })?;
        let idx = run.i64("edge/index")?;
        let hist = if run.meta.history {
            Some(run.f64("edge/history")?)
        } else {
            None
        };
        let mut snap_hist: HashMap<(u32, u32), Vec3> = HashMap::new();
        for e in run.edges(s0) {
            let h = hist.as_ref().map_or([0.0; 3], |h| vec_of(h, &[e], d));
            snap_hist.insert((idx[[e, 0]] as u32, idx[[e, 1]] as u32), h);
        }
        let l0 = blen(0);
        // a coarse window spans many more steps: candidates within 10% of contact
        let margin = if frames.coarse { 1.10 } else { 1.05 };
        let mut pairs = Vec::new();
        let mut hist0 = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let mut dx = sub3(&u[0][i], &u[0][j]);
                let mut img = [0.0; 3];
                for k in 0..d {
                    img[k] = -(dx[k] / l0[k]).round();
                    dx[k] += img[k] * l0[k];
                }
                let rs = radius[i] + radius[j];
                if lensq3(&dx) < (margin * rs) * (margin * rs) {
                    let (a, b) = (i as u32, j as u32);
                    if let Some(h) = snap_hist.get(&(b, a)) {
                        pairs.push(WindowPair {
                            i: b,
                            j: a,
                            image: scale3(-1.0, &img),
                        });
                        hist0.push(*h);
                    } else {
                        pairs.push(WindowPair {
                            i: a,
                            j: b,
                            image: img,
                        });
                        hist0.push(snap_hist.get(&(a, b)).copied().unwrap_or([0.0; 3]));
                    }
                }
            }
        }
        let found = pairs
            .iter()
            .filter(|p| snap_hist.contains_key(&(p.i, p.j)))
            .count();
        if found != snap_hist.len() {
            return Err(err(format!(
                "{} of the snapshot's {} contacts are not among the window's pairs",
                snap_hist.len() - found,
                snap_hist.len()
            )));
        }

        let mut w = Window {
            dim: d,
            dt,
            radius,
            mass,
            pairs,
            calls: Vec::with_capacity(nw),
            box_lo,
            box_hi,
            u,
        };
        let mut h = hist0;
        for f in 0..nw {
            let (x, v, omega, box_len, upd) = if f == 0 {
                (
                    w.u[0].clone(),
                    (0..n).map(|a| vec_of(&vel, &[fi[0], a], d)).collect::<Vec<_>>(),
                    rot(&omg, 0),
                    blen(0),
                    false,
                )
            } else {
                let x: Vec<Vec3> = (0..n)
                    .map(|a| {
                        unremap(
                            &w.u[f][a],
                            &w.box_lo[f - 1],
                            &w.box_hi[f - 1],
                            &w.box_lo[f],
                            &w.box_hi[f],
                            d,
                        )
                    })
                    .collect();
                let v = (0..n)
                    .map(|a| scale3(1.0 / dt, &sub3(&x[a], &w.u[f - 1][a])))
                    .collect();
                let (o, t) = (rot(&omg, f - 1), rot(&trq, f - 1));
                let om = if frames.coarse {
                    let o1 = rot(&omg, f);
                    (0..n).map(|a| scale3(0.5, &add3(&o[a], &o1[a]))).collect()
                } else {
                    (0..n)
                        .map(|a| {
                            add3(
                                &o[a],
                                &scale3(
                                    0.5 * dt / (SPHERE_INERTIA * w.mass[a] * w.radius[a] * w.radius[a]),
                                    &t[a],
                                ),
                            )
                        })
                        .collect()
                };
                (x, v, om, blen(f - 1), true)
            };
            let mut call = ForceCall {
                step: steps[f],
                x,
                v,
                omega,
                box_len,
                history_update: upd,
                history: vec![],
                pressure: press.as_ref().map(|p| [0, 1, 2, 3, 4, 5].map(|c| p[[fi[f], c]])),
                force: (0..n).map(|a| vec_of(&frc, &[fi[f], a], d)).collect(),
                torque: rot(&trq, f),
                analytic_force: vec![],
                analytic_torque: vec![],
            };
            // advance the history with the analytic model, as the pair style's analytic pass,
            // and sum the analytic forces (to compare with the recorded ones)
            let hl = model.history_len();
            let (mut af, mut at) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
            for (k, p) in w.pairs.iter().enumerate() {
                let st = w.pair_state(&call.x, &call.v, &call.omega, &call.box_len, p);
                let sep = separation(&st.xi, &st.xj, st.radi, st.radj);
                if !sep.touching() {
                    h[k] = [0.0; 3];
                    continue;
                }
                let g = model.contact_geometry(&st, &sep);
                let mut buf = vec![0.0; hl];
                if hl > 0 {
                    buf[..3].copy_from_slice(&h[k]);
                }
                let cf = evaluate(model, &g, &mut buf, upd, dt);
                if hl > 0 {
                    h[k] = [buf[0], buf[1], buf[2]];
                }
                let (i, j) = (p.i as usize, p.j as usize);
                af[i] = add3(&af[i], &cf.force);
                af[j] = sub3(&af[j], &cf.force);
                at[i] = add3(&at[i], &cf.torque_i);
                at[j] = add3(&at[j], &cf.torque_j);
            }
            call.history = h.clone();
            call.analytic_force = af;
            call.analytic_torque = at;
            w.calls.push(call);
        }
        Ok(w)
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.calls.len()
    }
}

/// The recorded finite-difference accelerations of a run's window, [W-2][N] (3 components).
pub fn recorded_accelerations(run: &RunData) -> Result<Vec<Vec<Vec3>>> {
    let a = run.f64("win/accel_fd")?;
    let (nw, n, d) = (a.shape()[0], a.shape()[1], a.shape()[2]);
    Ok((0..nw).map(|f| (0..n).map(|i| [0, 1, 2].map(|k| if k < d { a[[f, i, k]] } else { 0.0 })).collect()).collect())
}
