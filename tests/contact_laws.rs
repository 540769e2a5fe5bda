//! Closed-form results and invariants of the analytic contact models.

use lammps_gnn::contact::parse::parse_pair_coeff;
use lammps_gnn::contact::vec3::*;
use lammps_gnn::contact::{contact_geometry, evaluate, separation, ContactModel, PairState};
use lammps_gnn::history::{ContactHistory, ListShape};
use lammps_gnn::pair::{compute_analytic, AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings, StepStats, TypePairTable};
use proptest::prelude::*;

fn model(args: &str) -> ContactModel {
    let a: Vec<&str> = args.split_whitespace().collect();
    ContactModel::from_spec(&parse_pair_coeff(&a).expect("valid pair_coeff")).expect("resolves")
}

fn pair(xi: Vec3, xj: Vec3, vi: Vec3, vj: Vec3, wi: Vec3, wj: Vec3, radi: f64, radj: f64, meff: f64) -> PairState {
    PairState { xi, xj, vi, vj, omegai: wi, omegaj: wj, radi, radj, meff }
}

/// Force on i for a static pair along x with overlap about `delta`, and the overlap the
/// geometry computed from the positions (round-off of r = R_i + R_j - delta).
fn static_force(m: &ContactModel, radi: f64, radj: f64, delta: f64) -> (Vec3, f64) {
    let s = pair([0.0; 3], [-(radi + radj - delta), 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], radi, radj, 1.0);
    let sep = separation(&s.xi, &s.xj, s.radi, s.radj);
    assert!(sep.touching());
    let g = contact_geometry(&s, &sep, m.geometry);
    let mut h = vec![0.0; m.history_len()];
    assert!((g.delta - delta).abs() <= 1e-15 * (radi + radj) * 4.0);
    (evaluate(m, &g, &mut h, true, 1e-6).force, g.delta)
}

#[test]
fn hertz_material_force_follows_hertz_law() {
    // F = (4/3) E* sqrt(R_eff) delta^(3/2), E* = 1/(2 (1 - nu^2)/E) for equal materials.
    let (e, nu): (f64, f64) = (7.0e10, 0.22);
    let m = model("hertz/material 7e10 0.0 0.22 damping velocity tangential linear_nohistory 0 0");
    let (ri, rj): (f64, f64) = (1.0e-3, 0.6e-3);
    let reff = ri * rj / (ri + rj);
    let estar = e / (2.0 * (1.0 - nu * nu));
    for delta in [1e-9f64, 1e-7, 1e-6, 1e-5, 1e-4] {
        let (f, delta) = static_force(&m, ri, rj, delta);
        let expect = 4.0 / 3.0 * estar * reff.sqrt() * delta.powf(1.5);
        assert!(((f[0] - expect) / expect).abs() < 1e-9, "delta {delta}: {} vs {expect}", f[0]);
        assert_eq!(f[1], 0.0);
        assert_eq!(f[2], 0.0);
    }
}

#[test]
fn hooke_and_hertz_forces_are_closed_form() {
    let hooke = model("hooke 1000 0 damping velocity tangential linear_nohistory 0 0");
    let hertz = model("hertz 2e6 0 damping velocity tangential linear_nohistory 0 0");
    for delta in [1e-6f64, 1e-4, 1e-3] {
        let (f, delta) = static_force(&hooke, 1e-2, 1e-2, delta);
        assert!((f[0] - 1000.0 * delta).abs() <= 1e-12 * 1000.0 * delta);
        let (f, delta) = static_force(&hertz, 1e-2, 1e-2, delta);
        let a = (0.5e-2 * delta).sqrt();
        assert!((f[0] - 2e6 * a * delta).abs() <= 1e-12 * 2e6 * a * delta);
    }
}

/// Head-on impact of two equal spheres integrated with velocity Verlet (LAMMPS's integrator);
/// returns (restitution coefficient, contact duration).
fn binary_impact(m: &ContactModel, v0: f64, radius: f64, mass: f64, dt_per_tc: f64, tc_guess: f64) -> (f64, f64) {
    let dt = tc_guess * dt_per_tc;
    let mut xi = 0.0f64;
    let (mut vi, mut vj) = (v0 / 2.0, -v0 / 2.0);
    let force = |xi: f64, xj: f64, vi: f64, vj: f64| -> f64 {
        let s = pair([xj, 0.0, 0.0], [xi, 0.0, 0.0], [vj, 0.0, 0.0], [vi, 0.0, 0.0], [0.0; 3], [0.0; 3], radius, radius, mass / 2.0);
        let sep = separation(&s.xi, &s.xj, s.radi, s.radj);
        if !sep.touching() {
            return 0.0;
        }
        let g = contact_geometry(&s, &sep, m.geometry);
        let mut h = vec![0.0; m.history_len()];
        -evaluate(m, &g, &mut h, true, dt).force[0] // force on the left sphere i
    };
    // start just touching
    let mut xj = xi + 2.0 * radius;
    let mut f = force(xi, xj, vi, vj);
    let (mut t, mut t_in, mut in_contact, mut ever) = (0.0, 0.0, false, false);
    loop {
        vi += 0.5 * dt * f / mass;
        vj -= 0.5 * dt * f / mass;
        xi += dt * vi;
        xj += dt * vj;
        f = force(xi, xj, vi, vj);
        vi += 0.5 * dt * f / mass;
        vj -= 0.5 * dt * f / mass;
        t += dt;
        let touching = xj - xi < 2.0 * radius;
        if touching && !in_contact {
            t_in = t;
            ever = true;
        }
        if !touching && in_contact {
            return ((vj - vi) / v0, t - t_in);
        }
        in_contact = touching;
        assert!(t < 100.0 * tc_guess || !ever, "impact did not end");
        assert!(t < 1000.0 * tc_guess, "impact never started");
    }
}

#[test]
fn coeff_restitution_with_hooke_gives_the_requested_restitution() {
    // Linear spring-dashpot: e = exp(-pi zeta / sqrt(1 - zeta^2)) exactly in the dt -> 0 limit,
    // and coeff_restitution chooses zeta from e.
    let (k, mass, r): (f64, f64, f64) = (1.0e4, 1.0e-3, 1.0e-3);
    let tc = std::f64::consts::PI / (k / (mass / 2.0)).sqrt();
    for e in [0.5, 0.7, 0.9, 0.95] {
        let m = model(&format!("hooke {k} {e} damping coeff_restitution tangential linear_nohistory 0 0"));
        for v in [0.01, 0.1, 1.0] {
            let (e_sim, _) = binary_impact(&m, v, r, mass, 1e-4, tc);
            assert!((e_sim - e).abs() < 2e-3, "e {e} v {v}: simulated {e_sim}");
        }
    }
}

#[test]
fn mass_velocity_damping_matches_damped_oscillator() {
    let (k, mass, r, c2): (f64, f64, f64, f64) = (1.0e4, 1.0e-3, 1.0e-3, 500.0);
    let meff = mass / 2.0;
    let eta = c2 * meff;
    let w0 = (k / meff).sqrt();
    let zeta = eta / (2.0 * (k * meff).sqrt());
    let e_exact = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    let tc_exact = std::f64::consts::PI / (w0 * (1.0 - zeta * zeta).sqrt());
    let m = model(&format!("hooke {k} {c2} damping mass_velocity tangential linear_nohistory 0 0"));
    let (e_sim, tc_sim) = binary_impact(&m, 0.1, r, mass, 1e-4, tc_exact);
    assert!((e_sim - e_exact).abs() < 2e-3, "{e_sim} vs {e_exact}");
    assert!((tc_sim - tc_exact).abs() / tc_exact < 2e-3, "{tc_sim} vs {tc_exact}");
    // velocity damping with eta_n0 = eta gives the same oscillator
    let mv = model(&format!("hooke {k} {eta} damping velocity tangential linear_nohistory 0 0"));
    let (e_v, _) = binary_impact(&mv, 0.1, r, mass, 1e-4, tc_exact);
    assert!((e_v - e_exact).abs() < 2e-3, "{e_v} vs {e_exact}");
}

#[test]
fn hertzian_restitution_of_each_damping_model() {
    // Glass-like beads, 1 mm radius.
    let (r, rho): (f64, f64) = (1.0e-3, 2500.0);
    let mass = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let e_req = 0.8;
    let hertz_tc = |v: f64| {
        let estar = 7e10 / (2.0 * (1.0 - 0.22 * 0.22));
        2.87 * ((mass / 2.0).powi(2) / ((r / 2.0) * estar * estar * v)).powf(0.2)
    };
    let e_of = |damping: &str, v: f64| {
        let m = model(&format!("hertz/material 7e10 {e_req} 0.22 damping {damping} tangential linear_nohistory 0 0"));
        binary_impact(&m, v, r, mass, 2e-4, hertz_tc(v)).0
    };
    // coeff_restitution and tsuji: damping ~ sqrt(m k(delta)) makes e independent of speed.
    let cr: Vec<f64> = [0.01, 0.1, 1.0].iter().map(|&v| e_of("coeff_restitution", v)).collect();
    for e in &cr {
        assert!((e - e_req).abs() < 1e-5, "coeff_restitution gives {e}, requested {e_req}");
    }
    let ts: Vec<f64> = [0.01, 0.1, 1.0].iter().map(|&v| e_of("tsuji", v)).collect();
    eprintln!("coeff_restitution e(v) = {cr:?}, tsuji e(v) = {ts:?} (requested {e_req})");
    assert!((ts[0] - ts[2]).abs() < 2e-3, "tsuji restitution depends on speed: {ts:?}");
    assert!((ts[1] - e_req).abs() > 0.01, "tsuji is known to miss the requested restitution: {ts:?}");
    // viscoelastic: e falls as impact speed grows (Brilliantov et al. 1996).
    let m = model("hertz/material 7e10 1e10 0.22 damping viscoelastic tangential linear_nohistory 0 0");
    let ve: Vec<f64> = [0.01, 0.1, 1.0].iter().map(|&v| binary_impact(&m, v, r, mass, 2e-4, hertz_tc(v)).0).collect();
    assert!(ve[0] > ve[1] && ve[1] > ve[2] && ve[2] > 0.0 && ve[0] < 1.0, "viscoelastic {ve:?}");
}

fn arb_vec(scale: f64) -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-scale..scale)
}

fn history_models() -> Vec<ContactModel> {
    vec![
        model("hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5"),
        model("hertz/material 1e7 0.5 0.3 damping tsuji tangential mindlin 2e6 0.5 0.3"),
        model("hooke 300 1e4 damping mass_velocity tangential linear_history 85 0.5 0.5"),
        model("hertz 1e6 1e3 damping viscoelastic tangential linear_history 85 0.0 0.7"),
        model("hooke 300 20 damping velocity tangential linear_nohistory 0.5 0.4 limit_damping"),
        model(LIGGGHTS_LAW),
    ]
}

/// LIGGGHTS 3.8's friction law on glass-like beads (the last of [`history_models`]).
const LIGGGHTS_LAW: &str = "hertz/material 7e10 0.7 0.3 damping coeff_restitution tangential mindlin/liggghts NULL 0.9075 0.5";
/// The same with LAMMPS's mindlin.
const LAMMPS_LAW: &str = "hertz/material 7e10 0.7 0.3 damping coeff_restitution tangential mindlin NULL 0.9075 0.5";

/// A pair of 0.5 mm spheres along x with overlap `delta`, i moving with `vi` and spinning with
/// `wi`, `wj`; its geometry for model `m`.
fn glass_pair(m: &ContactModel, delta: f64, vi: Vec3, wi: Vec3, wj: Vec3) -> lammps_gnn::contact::ContactGeometry {
    let r = 0.5e-3;
    let s = pair([0.0; 3], [-(2.0 * r - delta), 0.0, 0.0], vi, [0.0; 3], wi, wj, r, r, 1.3e-6 / 2.0);
    let sep = separation(&s.xi, &s.xj, r, r);
    contact_geometry(&s, &sep, m.geometry)
}

#[test]
fn liggghts_friction_law_takes_the_contact_point_velocity() {
    // LIGGGHTS: v_tr = v_t - ((R_i - delta/2) w_i + (R_j - delta/2) w_j) x n; LAMMPS: full radii.
    let (lig, lmp) = (model(LIGGGHTS_LAW), model(LAMMPS_LAW));
    assert!(lig.geometry.contact_point_lever && !lmp.geometry.contact_point_lever);
    let (delta, wi, wj) = (2e-6, [10.0, -300.0, 700.0], [-50.0, 40.0, 200.0]);
    let (gl, gm) = (glass_pair(&lig, delta, [0.01, 0.2, -0.1], wi, wj), glass_pair(&lmp, delta, [0.01, 0.2, -0.1], wi, wj));
    let shift = cross3(&scale3(0.5 * gm.delta, &add3(&wi, &wj)), &gm.nx);
    for k in 0..3 {
        assert!((gl.vtr[k] - (gm.vtr[k] + shift[k])).abs() <= 1e-12 * len3(&gm.vtr), "{:?} vs {:?} + {shift:?}", gl.vtr, gm.vtr);
    }
    // without spin both codes' kinematics, and from zero history while sticking their forces, agree
    let (gl, gm) = (glass_pair(&lig, delta, [0.0, 1e-3, 0.0], [0.0; 3], [0.0; 3]), glass_pair(&lmp, delta, [0.0, 1e-3, 0.0], [0.0; 3], [0.0; 3]));
    let (mut hl, mut hm) = (vec![0.0; 3], vec![0.0; 3]);
    let (cl, cm) = (evaluate(&lig, &gl, &mut hl, true, 1e-8), evaluate(&lmp, &gm, &mut hm, true, 1e-8));
    assert!(len3(&cm.ft) < 0.5 * cm.fn_total, "the case sticks: {:?} vs Fn {}", cm.ft, cm.fn_total);
    for k in 0..3 {
        assert!((cl.ft[k] - cm.ft[k]).abs() <= 1e-12 * len3(&cm.ft), "{:?} vs {:?}", cl.ft, cm.ft);
        assert!((hl[k] - hm[k]).abs() <= 1e-12 * len3(&hm.as_slice().try_into().unwrap()));
    }
}

#[test]
fn liggghts_friction_law_slides_without_damping() {
    // A stored displacement far beyond the cap: the force is mu |F_n| along -xi, with no damping
    // (the same with x_gamma_t = 0), and xi is cut back to the capped spring; LAMMPS's mindlin caps
    // spring plus damping instead, so its force points along neither alone.
    let lig = model(LIGGGHTS_LAW);
    let undamped = model(&LIGGGHTS_LAW.replace("NULL 0.9075", "NULL 0"));
    let g = glass_pair(&lig, 2e-6, [0.0, 0.0, 0.3], [0.0; 3], [0.0; 3]);
    let hist = [0.0, -2e-6, 0.0]; // spring about 2.4 mu |F_n|, sliding across it at 0.3 m/s
    let (mut h1, mut h2) = (hist.to_vec(), hist.to_vec());
    let c = evaluate(&lig, &g, &mut h1, true, 1e-8);
    let c0 = evaluate(&undamped, &g, &mut h2, true, 1e-8);
    let mu_fn = 0.5 * c.fn_total.abs();
    assert!((len3(&c.ft) - mu_fn).abs() <= 1e-12 * mu_fn, "|Ft| = {} vs mu |Fn| = {mu_fn}", len3(&c.ft));
    assert_eq!(c.ft, c0.ft, "no damping while sliding");
    assert_eq!(h1, h2);
    let ka = len3(&c.ft) / len3(&h1.as_slice().try_into().unwrap());
    for k in 0..3 {
        assert!((c.ft[k] + ka * h1[k]).abs() <= 1e-12 * mu_fn, "Ft = -k a xi");
    }
    let lmp = model(LAMMPS_LAW);
    let gm = glass_pair(&lmp, 2e-6, [0.0, 0.0, 0.3], [0.0; 3], [0.0; 3]);
    let mut h3 = hist.to_vec();
    let cm = evaluate(&lmp, &gm, &mut h3, true, 1e-8);
    assert!((len3(&cm.ft) - mu_fn).abs() <= 1e-9 * mu_fn, "mindlin also slides at mu |Fn|");
    assert!(len3(&sub3(&cm.ft, &c.ft)) > 1e-2 * mu_fn, "but in another direction: {:?} vs {:?}", cm.ft, c.ft);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn newton_third_law_and_angular_momentum(
        which in 0usize..6, dir in arb_vec(1.0), overlap in 1e-6f64..0.2,
        vi in arb_vec(0.5), vj in arb_vec(0.5), wi in arb_vec(100.0), wj in arb_vec(100.0),
        hist in arb_vec(1e-4), radi in 0.3e-3f64..1e-3, radj in 0.3e-3f64..1e-3,
    ) {
        let m = &history_models()[which];
        let nrm = len3(&dir);
        prop_assume!(nrm > 1e-3);
        let n = scale3(1.0 / nrm, &dir);
        let r = (radi + radj) * (1.0 - overlap * 0.5);
        let xj = scale3(-r, &n);
        let s_ij = pair([0.0; 3], xj, vi, vj, wi, wj, radi, radj, 1e-6);
        let s_ji = pair(xj, [0.0; 3], vj, vi, wj, wi, radj, radi, 1e-6);
        let sep_ij = separation(&s_ij.xi, &s_ij.xj, radi, radj);
        let sep_ji = separation(&s_ji.xi, &s_ji.xj, radj, radi);
        prop_assume!(sep_ij.touching());
        let g_ij = contact_geometry(&s_ij, &sep_ij, m.geometry);
        let g_ji = contact_geometry(&s_ji, &sep_ji, m.geometry);
        let hl = m.history_len();
        let mut h_ij: Vec<f64> = hist[..hl].to_vec();
        let mut h_ji: Vec<f64> = hist[..hl].iter().map(|x| -x).collect();
        let c_ij = evaluate(m, &g_ij, &mut h_ij, true, 1e-6);
        let c_ji = evaluate(m, &g_ji, &mut h_ji, true, 1e-6);
        let fmag = len3(&c_ij.force).max(1e-300);
        for k in 0..3 {
            prop_assert!((c_ij.force[k] + c_ji.force[k]).abs() <= 1e-12 * fmag, "Newton 3: {:?} {:?}", c_ij.force, c_ji.force);
            prop_assert!((h_ij.get(k).copied().unwrap_or(0.0) + h_ji.get(k).copied().unwrap_or(0.0)).abs()
                <= 1e-12 * (len3(&hist) + 1e-300), "history antisymmetric");
        }
        // angular momentum: (x_i - x_j) x F_i + tau_i + tau_j = 0
        let lever = cross3(&g_ij.dx, &c_ij.force);
        let tmag = len3(&c_ij.torque_i) + len3(&lever) + 1e-300;
        for k in 0..3 {
            prop_assert!((lever[k] + c_ij.torque_i[k] + c_ij.torque_j[k]).abs() <= 1e-12 * tmag);
        }
    }

    #[test]
    fn coulomb_bound_holds(
        which in 0usize..5, overlap in 1e-6f64..0.1, vi in arb_vec(2.0), wi in arb_vec(1000.0),
        hist in arb_vec(1e-3),
    ) {
        // LAMMPS's models (LIGGGHTS's law has its own bound below)
        let m = &history_models()[which];
        let (radi, radj) = (0.5e-3, 0.7e-3);
        let xj = [-(radi + radj) * (1.0 - overlap * 0.5), 0.0, 0.0];
        let s = pair([0.0; 3], xj, vi, [0.0; 3], wi, [0.0; 3], radi, radj, 1e-6);
        let sep = separation(&s.xi, &s.xj, radi, radj);
        let g = contact_geometry(&s, &sep, m.geometry);
        let mut h: Vec<f64> = hist[..m.history_len()].to_vec();
        let c = evaluate(m, &g, &mut h, true, 1e-6);
        let mu = m.tangential.mu();
        prop_assert!(len3(&c.ft) <= mu * c.fn_total.abs() * (1.0 + 1e-12) + 1e-300,
            "|Ft| = {} > mu |Fn| = {}", len3(&c.ft), mu * c.fn_total.abs());
        // tangential force lies in the tangent plane
        prop_assert!(dot3(&c.ft, &g.nx).abs() <= 1e-9 * (len3(&c.ft) + 1e-300) + 1e-300);
    }

    #[test]
    fn liggghts_law_caps_the_spring_and_damps_only_while_sticking(
        overlap in 1e-6f64..0.05, vi in arb_vec(2.0), wi in arb_vec(1000.0), hist in arb_vec(1e-4),
    ) {
        // the spring force k_t a |xi| never exceeds mu |F_n|; while it sticks (below the cap) the
        // rest of F_t is the damping, -eta_t v_tr; F_t lies in the tangent plane
        let m = model(LIGGGHTS_LAW);
        let (radi, radj) = (0.5e-3, 0.7e-3);
        let xj = [-(radi + radj) * (1.0 - overlap * 0.5), 0.0, 0.0];
        let s = pair([0.0; 3], xj, vi, [0.0; 3], wi, [0.0; 3], radi, radj, 1e-6);
        let sep = separation(&s.xi, &s.xj, radi, radj);
        let g = contact_geometry(&s, &sep, m.geometry);
        let mut h: Vec<f64> = hist.to_vec();
        let c = evaluate(&m, &g, &mut h, true, 1e-6);
        let ka = 8.0 * lammps_gnn::contact::normal::effective_shear_modulus(7e10, 7e10, 0.3, 0.3) * g.contact_radius;
        let xi: Vec3 = [h[0], h[1], h[2]];
        let spring = scale3(-ka, &xi);
        let mu_fn = 0.5 * c.fn_total.abs();
        prop_assert!(len3(&spring) <= mu_fn * (1.0 + 1e-12), "spring {} > mu |Fn| {mu_fn}", len3(&spring));
        prop_assert!(dot3(&xi, &g.nx).abs() <= 1e-12 * (len3(&xi) + 1e-300), "xi in the tangent plane");
        prop_assert!(dot3(&c.ft, &g.nx).abs() <= 1e-9 * (len3(&c.ft) + 1e-300) + 1e-300);
        let damp = sub3(&c.ft, &spring);
        if len3(&spring) < mu_fn * (1.0 - 1e-9) {
            // parallel to -v_tr
            prop_assert!(len3(&cross3(&damp, &g.vtr)) <= 1e-9 * len3(&damp) * len3(&g.vtr) + 1e-300);
            prop_assert!(dot3(&damp, &g.vtr) <= 0.0);
        } else {
            prop_assert!(len3(&damp) <= 1e-12 * mu_fn + 1e-300, "no damping while sliding: {damp:?}");
        }
    }

    #[test]
    fn rotation_keeps_history_magnitude_and_projects_it(v in arb_vec(1.0), dir in arb_vec(1.0)) {
        let nrm = len3(&dir);
        prop_assume!(nrm > 1e-3);
        let n = scale3(1.0 / nrm, &dir);
        let r = rotate_rescale(&v, &n);
        let perp = len3(&sub3(&v, &scale3(dot3(&v, &n), &n)));
        if perp > 1e-9 * len3(&v) {
            prop_assert!((len3(&r) - len3(&v)).abs() <= 1e-12 * len3(&v));
            prop_assert!(dot3(&r, &n).abs() <= 1e-12 * len3(&v));
        }
    }

    #[test]
    fn no_force_without_overlap(
        log_gap in -12.0f64..-3.0, dir in arb_vec(1.0), vi in arb_vec(0.5), wi in arb_vec(100.0), hist in arb_vec(1e-4),
    ) {
        // the real force loop on two atoms a gap apart (1e-12 to 1e-3 m, log-uniform so that gaps
        // near round-off are drawn as often as wide ones), moving and spinning, with stored
        // tangential history: no force, no torque, no virial, no contact, and the history reset
        let nrm = len3(&dir);
        prop_assume!(nrm > 1e-3 && len3(&hist) > 0.0);
        let n = scale3(1.0 / nrm, &dir);
        let gap = 10f64.powf(log_gap);
        let r = force_loop_on_pair(scale3(-(0.5e-3 + 0.7e-3 + gap), &n), vi, wi, hist);
        prop_assert_eq!(r.stats, StepStats { pairs: 1, contacts: 0 });
        prop_assert_eq!(r.f, [[0.0; 3]; 2]);
        prop_assert_eq!(r.torque, [[0.0; 3]; 2]);
        prop_assert_eq!(r.virial, [0.0; 6]);
        prop_assert_eq!(r.history, vec![0.0; 3], "history of an open contact is reset");
    }
}

/// What [`force_loop_on_pair`] returns: the outputs of one `compute_analytic` call.
struct ForceLoopResult {
    f: [Vec3; 2],
    torque: [Vec3; 2],
    virial: [f64; 6],
    stats: StepStats,
    /// The pair's history slot after the call.
    history: Vec<f64>,
}

/// One call of the force loop of pair gnn none, `compute_analytic`, on atom 0 (0.5 mm radius, at
/// the origin, velocity `vi`, spin `wi`) and atom 1 (0.7 mm, at rest at `xj`), listed as one
/// half-list pair, with a history model (hertz/material + mindlin NULL) whose history slot holds
/// `hist` before the call.
fn force_loop_on_pair(xj: Vec3, vi: Vec3, wi: Vec3, hist: Vec3) -> ForceLoopResult {
    let spec = parse_pair_coeff(&HISTORY_LAW.split_whitespace().collect::<Vec<_>>()).unwrap();
    let mut table = TypePairTable::new(1);
    table.set(1, 1, 1, 1, &spec).unwrap();
    table.init(false).unwrap();
    assert_eq!(table.history_len(), 3);
    let (x, v, omega) = ([[0.0; 3], xj], [vi, [0.0; 3]], [wi, [0.0; 3]]);
    let (radius, rmass, type_, tag, mask) = ([0.5e-3, 0.7e-3], [1.3e-6, 3.6e-6], [1, 1], [1, 2], [0, 0]);
    let atoms = AtomArrays {
        nlocal: 2, x: &x, v: &v, omega: &omega, radius: &radius, rmass: &rmass, type_: &type_, tag: &tag, mask: &mask,
        freeze_groupbit: 0, mass_rigid: None, temperature: None,
    };
    let (ilist, numneigh, neigh_of_0, neigh_of_1) = ([0], [1, 0], [1], Vec::<i32>::new());
    let firstneigh = [neigh_of_0.as_ptr(), neigh_of_1.as_ptr()];
    let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
    let mut history = ContactHistory::new(table.history_len());
    let shape = ListShape { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh };
    // Same build number as the force call's: the loop's own sync keeps the slot as filled here.
    unsafe { history.sync(1, &shape, &tag) };
    history.row_mut(0).copy_from_slice(&hist);
    let step = StepSettings { dt: 1e-7, history_update: true, newton_pair: true, special_lj: [1.0; 4], vflag_global: true, vflag_atom: false };
    let (mut f, mut torque, mut virial) = ([[0.0; 3]; 2], [[0.0; 3]; 2], [0.0; 6]);
    let mut out = StepOutputs { f: &mut f, torque: &mut torque, virial: &mut virial, vatom: None, heatflow: None };
    // SAFETY: firstneigh points to numneigh valid indices below the two atoms.
    let call = ForceCall { atoms, list, step };
    let stats = unsafe { compute_analytic(&table, &mut history, &call, &mut out) };
    ForceLoopResult { f, torque, virial, stats, history: history.row(0).to_vec() }
}

/// The history model of [`force_loop_on_pair`].
const HISTORY_LAW: &str = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";

#[test]
fn force_loop_harness_sees_an_overlapping_pair() {
    // the control of no_force_without_overlap: the same call with a 1 um overlap has a contact,
    // a repulsive force on atom 0 (along -x_j), torques and updated history
    let r = force_loop_on_pair([-(1.2e-3 - 1e-6), 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 50.0], [0.0, 1e-7, 0.0]);
    assert_eq!(r.stats, StepStats { pairs: 1, contacts: 1 });
    assert!(r.f[0][0] > 0.0 && r.f[1][0] == -r.f[0][0], "{:?}", r.f);
    assert!(r.torque[0] != [0.0; 3] && r.torque[1] != [0.0; 3], "{:?}", r.torque);
    assert!(r.virial != [0.0; 6]);
    assert!(r.history != vec![0.0, 1e-7, 0.0] && r.history != vec![0.0; 3], "{:?}", r.history);
}

#[test]
fn liggghts_law_is_parsed_and_validated_as_mindlin() {
    let m = model("hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin/liggghts 2e6 0.5 0.3");
    assert_eq!(m.tangential.name(), "mindlin/liggghts");
    assert_eq!(m.history_len(), 3);
    assert!(m.geometry.contact_radius && m.geometry.contact_point_lever);
    let err = |args: &str| parse_pair_coeff(&args.split_whitespace().collect::<Vec<_>>()).unwrap_err().to_string();
    let e = err("hooke 1000 0.5 tangential mindlin/liggghts NULL 1.0 0.5");
    assert!(e.contains("mindlin/liggghts tangential model with k_t = NULL needs") && e.contains("hooke"), "{e}");
    let e = err("hertz/material 1e7 0.5 0.3 tangential mindlin/liggghts NULL 1.0");
    assert!(e.contains("mindlin/liggghts tangential model needs 3 coefficients (k_t, x_gamma_t, mu), got 2"), "{e}");
    let e = err("hertz/material 1e7 0.5 0.3 tangential mindlin/liggghts NULL -1 0.5");
    assert!(e.contains("mindlin/liggghts tangential model: x_gamma_t = -1 must be >= 0"), "{e}");
}

/// The normal force on i of a static pair along x at separation r - (R_i + R_j) = `-delta`
/// (negative delta: stretched beyond touching), evaluated when the pair is in contact for a
/// contact that was in contact at the previous call (its flag set); None when it is not.
fn cohesive_normal_force(m: &ContactModel, radi: f64, radj: f64, delta: f64) -> Option<f64> {
    let s = pair([0.0; 3], [-(radi + radj - delta), 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], radi, radj, 1.0);
    let sep = separation(&s.xi, &s.xj, s.radi, s.radj);
    let mut h = vec![0.0; m.history_len()];
    m.mark_in_contact(&mut h);
    if !m.in_contact(&sep, &h) {
        return None;
    }
    let g = m.contact_geometry(&s, &sep);
    Some(evaluate(m, &g, &mut h, true, 1e-6).fn_total)
}

/// The minimum of `f` on [lo, hi] by golden-section search (f unimodal there), and its argument.
fn golden_min(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if f1 < f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 < f2 { (f1, x1) } else { (f2, x2) }
}

#[test]
fn jkr_and_dmt_pull_off_forces_are_the_closed_forms() {
    // The largest tensile force over all separations, found numerically, against
    // JKR: (3/2) pi w R*, DMT: 2 pi w R*, with the work of adhesion w = 2 gamma (LAMMPS's
    // cohesion coefficient gamma); R* = R_i R_j/(R_i + R_j).
    use lammps_gnn::contact::normal::jkr_pulloff_distance;
    use std::f64::consts::PI;
    for (e, nu, gamma, ri, rj) in [(1e7, 0.3, 2.0, 0.5e-3, 0.45e-3), (7e10, 0.22, 0.05, 1e-3, 1e-3), (5e8, 0.45, 20.0, 2e-4, 3e-3)] {
        let reff: f64 = ri * rj / (ri + rj);
        let w = 2.0 * gamma;
        let estar = e / (2.0 * (1.0 - nu * nu));
        let dpull = jkr_pulloff_distance(reff, gamma, estar);
        let jkr = model(&format!("jkr {e} 0.5 {nu} {gamma} tangential linear_nohistory 0 0"));
        // tensile force over the stretched and the compressed range, from the pull-off distance
        // to an overlap of 20 pull-off distances. LAMMPS's pull-off distance, cbrt(3 pi^2/16)
        // cbrt(R* gamma^2/E*^2) = a_p^2/(3 R*), a_p the contact radius where dF/da = 0, is the
        // stretch at which the JKR force is most tensile (the pull-off under load control): the
        // contact breaks there, and
        // the search finds the minimum at that end of the range
        let f = |d: f64| cohesive_normal_force(&jkr, ri, rj, d).expect("in contact within the pull-off distance");
        let (fmin, at) = golden_min(f, -(1.0 - 1e-7) * dpull, 20.0 * dpull);
        let want = 1.5 * PI * w * reff;
        let err = (-fmin - want).abs() / want;
        eprintln!("jkr E {e} gamma {gamma}: max tensile force {:.12e} at delta {at:.4e} (pull-off distance {dpull:.4e}), closed form {want:.12e}, relative error {err:.2e}", -fmin);
        assert!(err <= 1e-6, "jkr pull-off force {} vs {want}: {err:e}", -fmin);
        // beyond the pull-off distance the contact is over, within it a contact holds on
        assert!(cohesive_normal_force(&jkr, ri, rj, -1.0001 * dpull).is_none());
        assert!(cohesive_normal_force(&jkr, ri, rj, -0.9999 * dpull).is_some_and(|f| f < 0.0));

        let dmt = model(&format!("dmt {e} 0.5 {nu} {gamma} tangential linear_nohistory 0 0"));
        // in contact only while overlapping: the tensile force is largest at first touch
        assert!(cohesive_normal_force(&dmt, ri, rj, -1e-3 * reff).is_none(), "dmt has no contact beyond touching");
        let f = |d: f64| cohesive_normal_force(&dmt, ri, rj, d).expect("overlapping");
        let (fmin, _) = golden_min(f, 1e-300, 1e-2 * reff);
        let want = 2.0 * PI * w * reff;
        let err = (-fmin - want).abs() / want;
        eprintln!("dmt E {e} gamma {gamma}: max tensile force {:.12e}, closed form {want:.12e}, relative error {err:.2e}", -fmin);
        assert!(err <= 1e-6, "dmt pull-off force {} vs {want}: {err:e}", -fmin);
    }
}
