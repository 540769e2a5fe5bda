//! A sliding contact takes the Coulomb limit of its learned normal force (`slip yes`, the
//! default; `src/pair/slip.rs`): one contact of two spheres of the shipped model m0 at a fixed
//! overlap, sheared at a constant tangential velocity through `PairStyle::compute` as pair gnn
//! runs it, so that its tangential spring grows (the contact sticks) until the law's Coulomb
//! limit (it slides). While the law slides, |F_t| is mu |F_n| of the force applied to round-off
//! and `compute pair gnn` counts the contact; with `slip no` it is the network's, off by its
//! error. The turn onto the limit is continuous: along the path the tangential force has no
//! jump above the size of one step of the spring with the band (`slip_band`, 0.05 by default),
//! and the hard switch (`slip_band 0`) jumps by the network's error.

mod common;
use common::two_sphere_call;
use lammps_gnn::contact::vec3::*;
use lammps_gnn::model::Model;
use lammps_gnn::pair::style::PairStyle;
use lammps_gnn::pair::LearnedStats;
use std::path::PathBuf;

// The overlap DELTA (delta / R_eff = 0.02) lies inside m0's envelope and above its accuracy floor
// (0.0108).
use common::sheared_pair::{DELTA, DT, MASS, R};
/// Tangential speed of j [m/s]: the spring grows by 6.9e-9 m a step, and would reach the
/// Coulomb limit (about 0.4 delta for Hertz-Mindlin at mu 0.5) after about 290 steps. After
/// FAST steps (mobilisation about 0.85) j slows to SPEED / 100, so that one step of the spring
/// (3.4e-5 of the limit) is far below the network's error: the band of the turn (mobilisation
/// 0.95 to 1) begins about 3900 slow steps later and takes about 1500.
const SPEED: f64 = 2e-3;
const FAST: usize = 240;
const STEPS: usize = 9000;

fn m0() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lammps-inputs/models/m0.gnn")
}

/// pair gnn with m0 and its analytic law from the model file on type 1 1, one thread, margin 0.2,
/// and the keywords `options`.
fn style(options: &[(&str, f64)]) -> (PairStyle, f64) {
    let path = m0();
    let model = Model::load(&path).unwrap();
    let mut s = PairStyle::default();
    s.set_ntypes(1).unwrap();
    let words: Vec<&str> = model.meta.analytic.split_whitespace().collect();
    s.pair_coeff(1, 1, 1, 1, &words).unwrap();
    s.load_model(&path).unwrap();
    s.set_option("threads", 1.0).unwrap();
    s.set_option("margin", 0.2).unwrap();
    for &(k, v) in options {
        s.set_option(k, v).unwrap();
    }
    s.init(false).unwrap();
    // mu: the last coefficient of the law (tangential mindlin NULL x_gamma mu)
    let mu: f64 = words.last().unwrap().parse().unwrap();
    (s, mu)
}

/// One force call: sphere i at the origin, j on +x at distance 2R - DELTA moving along y at
/// `speed`. Returns the force on j, the torques on i and j, and the call's statistics.
fn call(style: &mut PairStyle, speed: f64, first: bool) -> (Vec3, [Vec3; 2], LearnedStats) {
    let (f, torque, stats) = two_sphere_call(style, [2.0 * R - DELTA, 0.0, 0.0], [0.0, speed, 0.0], R, MASS, DT, first);
    (f[1], torque, stats)
}

struct Path {
    /// Per step: |F_t| / (mu |F_n|) of the force on j, |F_t| [N], the slip count, the fallback count.
    mobilised: Vec<f64>,
    ft: Vec<f64>,
    slipping: Vec<u64>,
    fallback: Vec<u64>,
}

fn shear(options: &[(&str, f64)]) -> Path {
    let (mut s, mu) = style(options);
    let mut p = Path { mobilised: vec![], ft: vec![], slipping: vec![], fallback: vec![] };
    for k in 0..STEPS {
        let (f, torque, st) = call(&mut s, if k < FAST { SPEED } else { 0.01 * SPEED }, k == 0);
        // the torques are those of the tangential force applied (pair granular's lever R - delta/2
        // on both; n = x_i - x_j over its length, along -x; the force on i is -f)
        let n = [-1.0, 0.0, 0.0];
        let ft_i = [0.0, -f[1], -f[2]];
        let want = scale3(-(R - 0.5 * DELTA), &cross3(&n, &ft_i));
        for t in torque {
            assert!(len3(&sub3(&t, &want)) <= 1e-12 * len3(&want), "step {k}: torque {t:?}, of the force {want:?}");
        }
        // n is along x: F_n = f_x, F_t = (0, f_y, f_z)
        let ft = (f[1] * f[1] + f[2] * f[2]).sqrt();
        p.mobilised.push(ft / (mu * f[0].abs()));
        p.ft.push(ft);
        p.slipping.push(st.slipping);
        p.fallback.push(st.fallback);
    }
    p
}

/// The largest change of |F_t| between consecutive slow steps (from FAST to `n`) over the median
/// one: of order 1 for a force continuous along the path, of order jump / step for a jump.
fn largest_jump(ft: &[f64], n: usize) -> f64 {
    let d: Vec<f64> = ft[FAST + 1..n].windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let mut sorted = d.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    d.iter().fold(0.0f64, |a, &x| a.max(x)) / median
}

#[test]
fn a_sliding_learned_contact_takes_the_coulomb_limit_of_its_learned_normal_force() {
    let pinned = shear(&[]);
    let free = shear(&[("slip", 0.0)]);
    assert!(pinned.fallback.iter().chain(&free.fallback).all(|&n| n == 0), "the contact must take learned forces throughout");
    // the band begins at mobilisation 0.95
    let first_slip = pinned.slipping.iter().position(|&n| n == 1).expect("the contact never slid");
    assert!(first_slip > FAST && first_slip < STEPS - 3000, "slid at step {first_slip}");
    assert!(pinned.slipping[..first_slip].iter().all(|&n| n == 0));
    let sliding = STEPS - 1000..STEPS;
    assert!(pinned.slipping[sliding.clone()].iter().all(|&n| n == 1));
    assert!(free.slipping.iter().all(|&n| n == 0), "slip no counts nothing");
    for k in sliding.clone() {
        assert!((pinned.mobilised[k] - 1.0).abs() < 1e-12, "step {k}: |F_t| / mu |F_n| = {}", pinned.mobilised[k]);
    }
    // the network's own tangential force is off the limit by its error
    let off = sliding.map(|k| (free.mobilised[k] - 1.0).abs()).fold(0.0, common::nan_max);
    assert!(off > 1e-4, "the network's F_t is already on the Coulomb limit to {off}");
    // well before the limit (mobilisation below 0.9) the force is the network's, unchanged
    for k in 0..first_slip {
        if pinned.mobilised[k] < 0.9 {
            assert_eq!(pinned.ft[k], free.ft[k], "step {k}");
        }
    }
    println!("slip from step {first_slip}; slip no: |F_t| / mu |F_n| up to {off:.3e} off 1");
}

#[test]
fn the_turn_onto_the_coulomb_limit_is_continuous_with_the_band_and_jumps_without() {
    let banded = shear(&[]);
    let hard = shear(&[("slip_band", 0.0)]);
    // through the band (mobilisation 0.95 to 1) and 1000 steps into sliding
    let n = banded.slipping.iter().position(|&n| n == 1).unwrap() + 2500;
    let (jb, jh) = (largest_jump(&banded.ft, n), largest_jump(&hard.ft, n));
    println!("largest step of |F_t| over the median, slow steps: band 0.05 {jb:.3}, hard {jh:.3}");
    // the band turns the force onto the limit over 5% of it, at most 15/8 times as steeply as
    // the spring (the smoothstep's slope) plus the spring's own slope
    assert!(jb < 4.0, "the banded turn jumps: {jb}");
    // the hard switch jumps by the network's error at the limit (about 0.2% of F_t, some 50 steps)
    assert!(jh > 10.0, "the hard switch does not jump: {jh} against {jb}");
}
