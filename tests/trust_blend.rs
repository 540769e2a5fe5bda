//! The switch between learned and analytic forces is continuous (issue 18): one contact of two
//! spheres driven slowly across the shipped model m0's accuracy floor and back, and across the
//! upper edge of its envelope (delta/R) and back, through `PairStyle::compute` as pair gnn runs
//! it. With the blend bands (the default) the normal force has no jump above the network's
//! round-off along each leg, the closed cycle's work beyond the analytic law's is no more than
//! the learned law's own (that of the hard switch), and the work that `compute pair gnn` reports
//! relative to the analytic law is the one computed here. With the hard switch (`blend 0`,
//! `blend_floor 0`) the same test sees the jump.

mod common;
use common::two_sphere_call;
use lammps_gnn::model::Model;
use lammps_gnn::pair::style::PairStyle;
use lammps_gnn::pair::LearnedStats;
use std::path::PathBuf;

const R: f64 = 0.5e-3;
/// R_eff of two equal spheres.
const REFF: f64 = 0.25e-3;
/// Mass of a sphere of radius R at 2500 kg/m^3 (the training material).
const MASS: f64 = 1.308996938995747e-6;
/// The training runs' timestep [s].
const DT: f64 = 3.46159330208942e-6;
/// Approach speed [m/s]: v_n / v_s about 1e-4, well inside the envelope's velocity range.
const SPEED: f64 = 1e-3;

fn m0() -> PathBuf {
    shipped("m0.gnn")
}

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lammps-inputs/models").join(name)
}

/// pair gnn with m0 (or none), its analytic law from the model file on type 1 1, one thread,
/// margin 0.2 (so that the untouched tangential features, 0, lie well inside), and the bands of
/// the file unless `hard`.
fn style(learned: bool, hard: bool) -> PairStyle {
    style_of(&m0(), learned, hard)
}

/// [`style`] with the model file `path`.
fn style_of(path: &std::path::Path, learned: bool, hard: bool) -> PairStyle {
    let model = Model::load(path).unwrap();
    let mut s = PairStyle::default();
    s.set_ntypes(1).unwrap();
    let words: Vec<&str> = model.meta.analytic.split_whitespace().collect();
    s.pair_coeff(1, 1, 1, 1, &words).unwrap();
    if learned {
        s.load_model(path).unwrap();
        s.set_option("threads", 1.0).unwrap();
        s.set_option("margin", 0.2).unwrap();
        if hard {
            s.set_option("blend", 0.0).unwrap();
            s.set_option("blend_floor", 0.0).unwrap();
        }
    }
    s.init(false).unwrap();
    s
}

/// One force call per step: sphere i at the origin, j on +x at distance 2R - delta moving with
/// velocity `vj` along x. Returns the force on j along x and the call's statistics.
fn call(style: &mut PairStyle, delta: f64, vj: f64, first: bool) -> (f64, LearnedStats) {
    let (f, _, stats) = two_sphere_call(style, [2.0 * R - delta, 0.0, 0.0], [vj, 0.0, 0.0], R, MASS, DT, first);
    (f[1][0], stats)
}

/// One leg: the overlaps from `from` to `to` [m] in steps of SPEED * DT.
fn leg(from: f64, to: f64) -> Vec<f64> {
    let n = ((to - from).abs() / (SPEED * DT)).round() as usize;
    (0..=n).map(|k| from + (to - from) * k as f64 / n as f64).collect()
}

struct Cycle {
    /// Force on j along x at each step of each leg.
    forces: [Vec<f64>; 2],
    /// The work of the contact on j over the closed cycle [J] (trapezoids).
    work: f64,
    /// Per step: the fallback count, the contacts in a band, and the library's work relative to
    /// the analytic law.
    stats: Vec<LearnedStats>,
}

/// Drives the contact from overlap `lo` to `hi` and back (the velocity of j follows the motion).
fn cycle(style: &mut PairStyle, lo: f64, hi: f64) -> Cycle {
    let (up, down) = (leg(lo, hi), leg(hi, lo));
    let mut forces = [vec![], vec![]];
    let mut stats = vec![];
    let mut work = 0.0;
    let mut first = true;
    for (k, (path, vj)) in [(&up, -SPEED), (&down, SPEED)].into_iter().enumerate() {
        for (n, &d) in path.iter().enumerate() {
            let (fx, st) = call(style, d, vj, first);
            first = false;
            if n > 0 {
                // x_j = 2R - delta: dx_j = -(d - d_prev)
                work += 0.5 * (fx + forces[k][n - 1]) * -(d - path[n - 1]);
            }
            forces[k].push(fx);
            stats.push(st);
        }
    }
    Cycle { forces, work, stats }
}

/// The largest second difference of the force along each leg over the median first
/// difference: of order (steps)^-1 for a force with a continuous slope, of order (jump / step)
/// at a jump.
fn roughness(c: &Cycle) -> f64 {
    let mut worst: f64 = 0.0;
    for f in &c.forces {
        let d: Vec<f64> = f.windows(2).map(|w| w[1] - w[0]).collect();
        let mut m: Vec<f64> = d.iter().map(|v| v.abs()).collect();
        m.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let median = m[m.len() / 2];
        let s = d.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, common::nan_max);
        worst = worst.max(s / median);
    }
    worst
}

fn check_crossing(name: &str, lo: f64, hi: f64, analytic_at_lo: bool) {
    let mut analytic = style(false, false);
    let mut blended = style(true, false);
    let mut hard = style(true, true);
    let (a, b, h) = (cycle(&mut analytic, lo, hi), cycle(&mut blended, lo, hi), cycle(&mut hard, lo, hi));

    // the path crosses the band: all analytic at one end, all learned at the other, blended in
    // between
    let (first, mid) = (&b.stats[0], &b.stats[b.forces[0].len() - 1]);
    let (analytic_end, learned_end) = if analytic_at_lo { (first, mid) } else { (mid, first) };
    assert_eq!((analytic_end.fallback, analytic_end.blended), (1, 0), "{name}: the analytic end falls back");
    assert_eq!((learned_end.fallback, learned_end.blended), (0, 0), "{name}: the learned end takes the learned force alone");
    let in_band = b.stats.iter().filter(|s| s.blended == 1).count();
    assert!(in_band > 20, "{name}: {in_band} steps in the band");

    let (rb, rh, ra) = (roughness(&b), roughness(&h), roughness(&a));
    eprintln!("{name}: roughness blended {rb:.3e}, hard {rh:.3e}, analytic {ra:.3e}; steps in the band {in_band} of {}", b.stats.len());
    // a jump as large as one step's change of the force gives at least 1; the blend's own
    // curvature (the band spans hundreds of steps) gives a few per cent
    assert!(rb < 1.0, "{name}: the blended force jumps: second difference {rb} times the median step");
    assert!(rh > 10.0, "{name}: the hard switch should jump here (second difference {rh} times the median step)");

    // the closed cycle: the analytic law dissipates. The blend adds no work of its own: the
    // blended cycle's work beyond the analytic law's is at most that of the hard switch, whose
    // excess is the learned law's own (the network's damping against the analytic one: along a
    // path of overlaps alone, the elastic parts of every position-dependent force cancel over
    // the cycle, with or without a switch)
    let scale: f64 = a.forces[0].iter().map(|f| f.abs()).fold(0.0, common::nan_max) * (hi - lo);
    eprintln!(
        "{name}: cycle work analytic {:.4e} J, blended {:.4e} J, hard {:.4e} J; beyond the analytic: blended {:.3e}, hard {:.3e} (force x path {scale:.3e} J)",
        a.work,
        b.work,
        h.work,
        b.work - a.work,
        h.work - a.work
    );
    assert!(a.work < 0.0, "{name}: the analytic law dissipates");
    assert!((b.work - a.work).abs() <= (h.work - a.work).abs() + 1e-9 * scale, "{name}: the blended cycle's work beyond the analytic law's, {}, exceeds the hard switch's, {}", b.work - a.work, h.work - a.work);

    // the library's work relative to the analytic law is the one of these forces: dt F . v of
    // the difference, summed over the steps (the analytic forces of the two runs are the same,
    // the history being the same: no tangential motion)
    let reported: f64 = b.stats.iter().map(|s| s.blend_work + s.learned_work).sum();
    let speeds = std::iter::repeat_n(-SPEED, b.forces[0].len()).chain(std::iter::repeat_n(SPEED, b.forces[1].len()));
    let fb = b.forces.iter().flatten();
    let fa = a.forces.iter().flatten();
    let expected: f64 = fb.zip(fa).zip(speeds).map(|((fl, fa), v)| (fl - fa) * v * DT).sum();
    eprintln!("{name}: work relative to the analytic law: reported {reported:.6e} J, from the forces {expected:.6e} J");
    assert!((reported - expected).abs() <= 1e-9 * expected.abs().max(1e-3 * scale), "{name}: reported {reported}, expected {expected}");
}

#[test]
fn a_contact_crossing_the_accuracy_floor_and_back_has_a_continuous_force() {
    let floor = Model::load(&m0()).unwrap().meta.accuracy_floor.unwrap().delta_over_r_min;
    check_crossing("floor", 0.5 * floor * REFF, 2.0 * floor * REFF, true);
}

#[test]
fn a_contact_crossing_the_envelope_edge_and_back_has_a_continuous_force() {
    let model = Model::load(&m0()).unwrap();
    let (lo, hi) = (model.envelope.min[0], model.envelope.max[0]);
    // the widened edge (margin 0.2) at hi + 0.2 (hi - lo); from inside to beyond it
    let edge = hi + 0.2 * (hi - lo);
    check_crossing("envelope", 0.8 * edge * REFF, 1.1 * edge * REFF, false);
}

/// A model with a dissipative normal output (`normal_output = "dissipative"`, the shipped
/// m0_restitution_diss) driven in and out along the normal, inside its envelope and above its
/// floor (learned forces alone): at every overlap the force while loading exceeds the force
/// while unloading (the elastic part is the same, the damping opposes v_n), so the closed cycle
/// dissipates.
#[test]
fn a_dissipative_normal_output_loads_above_where_it_unloads_and_its_cycle_dissipates() {
    let path = shipped("m0_restitution_diss.gnn");
    let model = Model::load(&path).unwrap();
    assert!(model.meta.normal_output.is_dissipative());
    let floor = model.meta.accuracy_floor.unwrap().delta_over_r_min;
    let (lo, hi) = (2.0 * floor * REFF, 0.5 * model.envelope.max[0] * REFF);
    let mut learned = style_of(&path, true, false);
    let mut analytic = style_of(&path, false, false);
    let (c, a) = (cycle(&mut learned, lo, hi), cycle(&mut analytic, lo, hi));
    assert!(c.stats.iter().all(|s| s.fallback == 0 && s.blended == 0), "every step takes the learned force alone");
    let (up, down) = (&c.forces[0], &c.forces[1]);
    let n = up.len() - 1;
    for k in 0..=n {
        assert!(up[k] > down[n - k], "overlap {:.4e} m: loading force {} not above unloading force {}", lo + (hi - lo) * k as f64 / n as f64, up[k], down[n - k]);
    }
    eprintln!("dissipative: cycle work learned {:.4e} J, analytic {:.4e} J", c.work, a.work);
    assert!(c.work < 0.0 && a.work < 0.0, "the cycle dissipates: learned {}, analytic {}", c.work, a.work);
}
