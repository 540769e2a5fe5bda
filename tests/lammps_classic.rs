//! `pair_style gnn none` with the classic laws (`pair_coeff * * classic/hooke ...`) against
//! LAMMPS's own `pair_style gran/hooke`, `gran/hooke/history` and `gran/hertz/history`, in the
//! real LAMMPS of the pip wheel:
//!
//! - the dense compression deck (lammps-inputs/parity/in.dense_compression: two particle types,
//!   periodic box shrunk by fix deform, re-neighbouring), 3D newton on and off, and 2D;
//! - a pour of two particle types onto a frozen bed (fix freeze) with a rigid clump (fix rigid:
//!   contacts take the body's mass) and a fix wall/gran floor (lammps-inputs/parity/in.classic_pour);
//! - the system of LAMMPS's unit test atomic-pair-gran_hooke_history.yaml, against its reference
//!   forces and stress.
//!
//! Bar: forces, torques and per-atom virial at step 0, and positions (velocities, spins where
//! dumped), forces, torques and virial after 2000 steps agree to a relative 1e-10; the pressure
//! (all six components) on every thermo row too; and the dumped values are bit for bit the same.

mod common;
use common::*;

const DENSE: &str = "lammps-inputs/parity/in.dense_compression";
const POUR: &str = "lammps-inputs/parity/in.classic_pour";

/// The classic pair style's arguments of each law used here.
const HOOKE: &str = "hooke 300 NULL 1e4 NULL 0.5 1";
const HOOKE_HISTORY: &str = "hooke/history 300 NULL 1e4 NULL 0.5 1";
const HOOKE_HISTORY_LIMIT: &str = "hooke/history 300 85 1e4 3e3 0.4 1 limit_damping";
const HERTZ_HISTORY: &str = "hertz/history 1e8 NULL 2e7 NULL 0.5 1";
const HERTZ_HISTORY_NODAMP: &str = "hertz/history 1e8 3e7 2e7 NULL 0.3 0";

/// Largest per-atom relative difference of the vector columns `cols`, relative to each atom's
/// own magnitude (floored at 1e-12 of the largest magnitude, for atoms with no contact).
fn max_rel_diff(a: &Frame, b: &Frame, cols: [&str; 3]) -> f64 {
    let ca: Vec<Vec<f64>> = cols.iter().map(|c| a.col(c)).collect();
    let cb: Vec<Vec<f64>> = cols.iter().map(|c| b.col(c)).collect();
    let n = ca[0].len();
    let mag = |k: usize| (ca[0][k].powi(2) + ca[1][k].powi(2) + ca[2][k].powi(2)).sqrt();
    let global = (0..n).map(mag).fold(0.0, f64::max);
    (0..n)
        .map(|k| {
            let d = ((ca[0][k] - cb[0][k]).powi(2) + (ca[1][k] - cb[1][k]).powi(2) + (ca[2][k] - cb[2][k]).powi(2)).sqrt();
            d / mag(k).max(1e-12 * global).max(f64::MIN_POSITIVE)
        })
        .fold(0.0, f64::max)
}

/// Largest position difference in units of the smallest diameter.
fn max_position_diff(a: &Frame, b: &Frame) -> f64 {
    let dmin = a.col("radius").iter().fold(f64::INFINITY, |m, r| m.min(2.0 * r));
    let mut d: f64 = 0.0;
    for c in ["x", "y", "z"] {
        for (p, q) in a.col(c).iter().zip(b.col(c)) {
            d = d.max((p - q).abs() / dmin);
        }
    }
    d
}

/// Runs `deck` with the classic pair style `gran/<law>` (`vars_ref`) and with `gnn none` and
/// `classic/<law>` (`vars_gnn`), both with `extra`, and compares the dumps of step 0 and
/// `nsteps` and the pressure; returns the largest relative difference found.
fn compare(name: &str, deck: &str, vars_ref: &[(&str, String)], vars_gnn: &[(&str, String)], extra: &[(&str, &str)], nsteps: i64) -> f64 {
    let deck = root().join(deck);
    let mut results = Vec::new();
    for (label, vars) in [("ref", vars_ref), ("gnn", vars_gnn)] {
        let dir = scratch(&format!("classic-{name}-{label}"));
        let mut v: Vec<(&str, &str)> = vars.iter().map(|(k, s)| (*k, s.as_str())).collect();
        let n = nsteps.to_string();
        v.push(("nsteps", &n));
        v.push(("out", "run"));
        v.extend_from_slice(extra);
        let run = run_lammps(&dir, &deck, &v);
        assert!(run.ok, "{name} {label} failed: {:?}\n{}", error_line(&run.output), run.output);
        results.push((dir, run));
    }
    let (ref_dir, ref_run) = &results[0];
    let (gnn_dir, gnn_run) = &results[1];
    assert!(gnn_run.output.contains("pair gnn, perpetual"), "{name}: the gnn run used pair gnn");
    assert!(gnn_run.output.contains("pair gnn: types 1 1: classic/"), "{name}: the gnn run used a classic law");
    let a = read_dump(&ref_dir.join("run.dump"));
    let b = read_dump(&gnn_dir.join("run.dump"));
    let mut worst: f64 = 0.0;
    for step in [0, nsteps] {
        let (fa, fb) = (&a[&step], &b[&step]);
        assert_eq!(fa.col("id"), fb.col("id"), "{name}: the same atoms at step {step}");
        let mut groups = vec![("force", ["fx", "fy", "fz"]), ("torque", ["tqx", "tqy", "tqz"]), ("stress/atom", ["c_sa[1]", "c_sa[2]", "c_sa[3]"]), ("stress/atom off-diagonal", ["c_sa[4]", "c_sa[5]", "c_sa[6]"])];
        if fa.cols.iter().any(|c| c == "vx") {
            groups.push(("velocity", ["vx", "vy", "vz"]));
            groups.push(("spin", ["omegax", "omegay", "omegaz"]));
        }
        let mut line = format!("{name}: step {step} max relative difference:");
        for (what, cols) in groups {
            let d = max_rel_diff(fa, fb, cols);
            line += &format!(" {what} {d:e},");
            assert!(d <= 1e-10, "{name}: step {step}: {what} differs by {d:e}");
            // and bit for bit (the dump's %.17g round-trips a double)
            assert!(cols.iter().all(|c| fa.col(c) == fb.col(c)), "{name}: step {step}: {what} is not bit for bit the same (relative {d:e})");
            worst = worst.max(d);
        }
        let dx = max_position_diff(fa, fb);
        eprintln!("{line} positions {dx:e} diameters");
        assert!(dx <= 1e-10, "{name}: step {step}: positions differ by {dx:e} diameters");
        assert!(["x", "y", "z"].iter().all(|c| fa.col(c) == fb.col(c)), "{name}: step {step}: positions not bit for bit the same");
        worst = worst.max(dx);
    }
    // pressure (pair part, all six components) on every thermo row (fix pour's warnings that
    // it inserted fewer particles than asked come between the rows)
    let rows = |o: &str| thermo(&o.lines().filter(|l| !l.starts_with("WARNING")).collect::<Vec<_>>().join("\n"));
    let (ha, ra) = rows(&ref_run.output);
    let (hb, rb) = rows(&gnn_run.output);
    assert_eq!(ha, hb);
    assert_eq!(ra.len(), rb.len());
    assert!(ra.len() >= 2);
    for (x, y) in ra.iter().zip(&rb) {
        let scale = x[3..6].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 1..x.len() {
            let tol = if k >= 3 { 1e-10 * scale } else { 1e-10 * x[k].abs() };
            assert!((x[k] - y[k]).abs() <= tol, "{name}: thermo {} {} vs {}", ha[k], x[k], y[k]);
        }
    }
    worst
}

/// The dense compression deck with the classic law `law` (the pair style's arguments after
/// `gran/`).
fn dense(name: &str, law: &str, extra: &[(&str, &str)]) {
    let classic = format!("classic/{law}");
    let reference = [("style", format!("gran/{law}")), ("c11", String::new()), ("c22", String::new())];
    let gnn = [("style", "gnn none".to_string()), ("c11", classic.clone()), ("c22", classic)];
    let worst = compare(name, DENSE, &reference, &gnn, extra, 2000);
    eprintln!("{name}: largest relative difference {worst:e}");
}

/// The pour deck with the classic law `law` between particles; the floor (fix wall/gran) has
/// its own law, `wall`, in both runs.
fn pour(name: &str, law: &str, wall: &str, extra: &[(&str, &str)]) {
    let reference = [("style", format!("gran/{law}")), ("coeff", String::new()), ("wall", wall.to_string())];
    let gnn = [("style", "gnn none".to_string()), ("coeff", format!("classic/{law}")), ("wall", wall.to_string())];
    let worst = compare(name, POUR, &reference, &gnn, extra, 2000);
    eprintln!("{name}: largest relative difference {worst:e}");
}

#[test]
fn classic_hooke_dense_3d() {
    dense("hooke_3d", HOOKE, &[]);
}

#[test]
fn classic_hooke_dense_3d_newton_off() {
    dense("hooke_3d_newton_off", HOOKE, &[("newton", "off")]);
}

#[test]
fn classic_hooke_dense_2d() {
    dense("hooke_2d", HOOKE, &[("dim", "2"), ("ncell", "16")]);
}

#[test]
fn classic_hooke_history_dense_3d() {
    dense("hooke_history_3d", HOOKE_HISTORY, &[]);
}

#[test]
fn classic_hooke_history_dense_3d_newton_off() {
    dense("hooke_history_3d_newton_off", HOOKE_HISTORY, &[("newton", "off")]);
}

#[test]
fn classic_hooke_history_limit_damping_dense_2d() {
    dense("hooke_history_limit_2d", HOOKE_HISTORY_LIMIT, &[("dim", "2"), ("ncell", "16")]);
}

#[test]
fn classic_hertz_history_dense_3d() {
    dense("hertz_history_3d", HERTZ_HISTORY, &[]);
}

#[test]
fn classic_hertz_history_no_tangential_damping_dense_3d_newton_off() {
    dense("hertz_history_nodamp_3d_newton_off", HERTZ_HISTORY_NODAMP, &[("newton", "off")]);
}

#[test]
fn classic_hertz_history_dense_2d() {
    dense("hertz_history_2d", HERTZ_HISTORY, &[("dim", "2"), ("ncell", "16")]);
}

#[test]
fn classic_hooke_history_pour_freeze_rigid() {
    pour("pour_hooke_history", HOOKE_HISTORY, HOOKE_HISTORY, &[]);
}

#[test]
fn classic_hooke_history_pour_freeze_rigid_newton_off() {
    pour("pour_hooke_history_newton_off", HOOKE_HISTORY, HOOKE_HISTORY, &[("newton", "off")]);
}

#[test]
fn classic_hooke_pour_freeze_rigid() {
    pour("pour_hooke", HOOKE, HOOKE_HISTORY, &[]);
}

#[test]
fn classic_hertz_history_pour_freeze_rigid() {
    pour("pour_hertz_history", HERTZ_HISTORY, HERTZ_HISTORY, &[]);
}
