//! `pair_style gnn none` with the classic laws (`pair_coeff * * classic/hooke ...`) against
//! LAMMPS's own `pair_style gran/hooke`, `gran/hooke/history` and `gran/hertz/history`, in the
//! real LAMMPS of the pip wheel:
//!
//! - the dense compression deck (lammps-inputs/parity/in.dense_compression: two particle types,
//!   periodic box shrunk by fix deform, re-neighbouring), 3D newton on and off, and 2D;
//! - a pour of two particle types onto a frozen bed (fix freeze) with a rigid clump (fix rigid:
//!   contacts take the body's mass) and a fix wall/gran floor (lammps-inputs/parity/in.classic_pour);
//! - the systems of LAMMPS's unit tests atomic-pair-gran_hooke, gran_hooke_history and
//!   gran_hertz_history (tests/data/lammps-unittest), against their reference forces and stress;
//! - three spheres with a bond and special-bond weights 0 and 0.3.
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
            assert!(x[k] == y[k], "{name}: thermo {} {} vs {}: not bit for bit the same", ha[k], x[k], y[k]);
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

/// The top-level entries of one of LAMMPS's force-style test files (tests/data/lammps-unittest):
/// `key: value`, or `key: |` and the indented lines after it.
fn unittest_yaml(name: &str) -> std::collections::HashMap<String, String> {
    let path = root().join("tests/data/lammps-unittest").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = std::collections::HashMap::new();
    let mut key: Option<String> = None;
    for line in text.lines() {
        if line.starts_with(' ') {
            let k = key.as_ref().expect("an indented line belongs to a key");
            let v: &mut String = out.get_mut(k).unwrap();
            v.push_str(line.trim());
            v.push('\n');
        } else if let Some((k, v)) = line.split_once(':') {
            let v = v.trim();
            let block = v.starts_with('|');
            out.insert(k.to_string(), if block || v == "\"\"" { String::new() } else { v.to_string() });
            key = Some(k.to_string());
        }
    }
    out
}

/// Rows "id fx fy fz" of a yaml force block, by id.
fn yaml_forces(block: &str) -> std::collections::BTreeMap<i64, [f64; 3]> {
    block
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0] as i64, [v[1], v[2], v[3]])
        })
        .collect()
}

/// Largest relative difference of `got` from `want`, value by value (as the test harness's
/// EXPECT_FP_LE_WITH_EPS).
fn rel_err(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter().zip(want).map(|(a, b)| if *b == 0.0 { a.abs() } else { (a - b).abs() / b.abs() }).fold(0.0, common::nan_max)
}

/// Runs the system of LAMMPS's unit test `file` as its harness does (test_pair_style.cpp: the
/// pre_commands, in.empty, the pair style, post_commands, `run 0 post no`; then `fix 1 all nve`
/// and `run 4 post no`) with the classic pair style and with pair gnn none and the classic law;
/// compares both with the file's forces and stress (pair virial) at its epsilon (run forces at
/// 5 epsilon, as the harness) and with each other bit for bit.
fn unittest(file: &str) {
    let y = unittest_yaml(file);
    let eps: f64 = y["epsilon"].parse().unwrap();
    let style = &y["pair_style"];
    let (law, args) = style.split_once(' ').unwrap();
    let law = law.strip_prefix("gran/").expect("a classic granular pair style");
    assert_eq!(y["pair_coeff"].trim(), "* *");
    let mut results = Vec::new();
    for (label, style_line, coeff) in [("ref", style.clone(), String::new()), ("gnn", "gnn none".to_string(), format!("classic/{law} {args}"))] {
        // the virial of the pair style as the pressure of `compute pressure NULL virial` times
        // the volume (units lj: nktv2p = 1; no fix contributes a virial)
        let deck = format!(
            "variable newton_pair index on\n{pre}\
             variable newton_pair index on\nvariable newton_bond index on\nneigh_modify delay 2 every 2 check no\n\
             timestep 0.0001\nnewton ${{newton_pair}} ${{newton_bond}}\n\
             pair_style {style_line}\npair_coeff * * {coeff}\npair_modify table 0\npair_modify table/disp 0\n{post}\
             compute pv all pressure NULL virial\n\
             variable w1 equal c_pv[1]*vol\nvariable w2 equal c_pv[2]*vol\nvariable w3 equal c_pv[3]*vol\n\
             variable w4 equal c_pv[4]*vol\nvariable w5 equal c_pv[5]*vol\nvariable w6 equal c_pv[6]*vol\n\
             thermo_style custom step v_w1 v_w2 v_w3 v_w4 v_w5 v_w6\nthermo_modify format float %.17g\n\
             dump d all custom 1 init.dump id fx fy fz\ndump_modify d sort id format float %.17g\n\
             run 0 post no\nundump d\n\
             fix 1 all nve\ndump d2 all custom 4 run.dump id fx fy fz\ndump_modify d2 sort id format float %.17g\n\
             run 4 post no\n",
            pre = y["pre_commands"],
            post = y["post_commands"],
        );
        let dir = scratch(&format!("classic-unittest-{}-{label}", law.replace('/', "_")));
        let run = run_deck_text(&dir, &deck, &[]);
        assert!(run.ok, "{file} {label}: {:?}\n{}", error_line(&run.output), run.output);
        let (_, rows) = thermo(&run.output);
        assert_eq!(rows.len(), 3, "{file} {label}: thermo of run 0 and of run 4 (steps 0 and 4)");
        let init = read_dump(&dir.join("init.dump")).remove(&0).unwrap();
        let last = read_dump(&dir.join("run.dump")).remove(&4).unwrap();
        results.push((label, init, last, rows[0][1..].to_vec(), rows[2][1..].to_vec()));
    }
    for (label, init, last, init_stress, run_stress) in &results {
        let flat = |f: &Frame| ["fx", "fy", "fz"].iter().map(|c| f.col(c)).collect::<Vec<_>>();
        let by_atom = |cols: Vec<Vec<f64>>| (0..cols[0].len()).flat_map(|k| [cols[0][k], cols[1][k], cols[2][k]]).collect::<Vec<f64>>();
        let want = |key: &str| yaml_forces(&y[key]).values().flatten().copied().collect::<Vec<f64>>();
        let stress = |key: &str| y[key].split_whitespace().map(|x| x.parse().unwrap()).collect::<Vec<f64>>();
        assert_eq!(init.col("id"), (1..=init.rows.len()).map(|i| i as f64).collect::<Vec<_>>());
        let fi = rel_err(&by_atom(flat(init)), &want("init_forces"));
        let si = rel_err(init_stress, &stress("init_stress"));
        let fr = rel_err(&by_atom(flat(last)), &want("run_forces"));
        let sr = rel_err(run_stress, &stress("run_stress"));
        eprintln!("{file} {label}: largest relative error: init_forces {fi:e}, init_stress {si:e}, run_forces {fr:e}, run_stress {sr:e} (epsilon {eps:e})");
        assert!(fi <= eps && si <= eps && fr <= 5.0 * eps && sr <= eps, "{file} {label}: beyond the file's epsilon {eps:e}");
    }
    let (r, g) = (&results[0], &results[1]);
    for c in ["fx", "fy", "fz"] {
        assert!(r.1.col(c) == g.1.col(c) && r.2.col(c) == g.2.col(c), "{file}: pair gnn none and {style}: {c} not bit for bit the same");
    }
    assert!(r.3 == g.3 && r.4 == g.4, "{file}: the virial is not bit for bit the same");
}

#[test]
fn classic_laws_meet_lammps_unit_test_references() {
    for file in ["atomic-pair-gran_hooke.yaml", "atomic-pair-gran_hooke_history.yaml", "atomic-pair-gran_hertz_history.yaml"] {
        unittest(file);
    }
}

/// Three touching spheres, 1 and 2 bonded (bond_style zero), special-bond weight `w` on the
/// bonded pair; 1 spins.
const SPECIAL: &str = "
units si
atom_style hybrid sphere bond
atom_modify map array
boundary f f f
region box block -5e-3 5e-3 -5e-3 5e-3 -5e-3 5e-3 units box
create_box 1 box bond/types 1 extra/bond/per/atom 2 extra/special/per/atom 4
create_atoms 1 single 0 0 0 units box
create_atoms 1 single 0.95e-3 0.1e-3 0 units box
create_atoms 1 single -0.9e-3 0.2e-3 0.1e-3 units box
set group all diameter 1e-3 density 2500
velocity all set 0 0 0
set atom 1 omega 10 0 5
bond_style zero
bond_coeff 1
create_bonds single/bond 1 1 2
special_bonds lj ${w} 1 1
pair_style ${style}
pair_coeff * * ${coeff}
comm_modify vel yes
fix 1 all nve/sphere
timestep 1e-6
dump d all custom 5 run.dump id fx fy fz tqx tqy tqz
dump_modify d sort id format float %.17g
run 10
";

#[test]
fn classic_laws_weight_special_bonds_as_the_classic_styles() {
    for law in [HOOKE, HOOKE_HISTORY, HERTZ_HISTORY] {
        for w in ["0.0", "0.3"] {
            let mut dumps = Vec::new();
            for (label, style, coeff) in [("ref", format!("gran/{law}"), String::new()), ("gnn", "gnn none".to_string(), format!("classic/{law}"))] {
                let dir = scratch(&format!("classic-special-{}-{w}-{label}", law.split(' ').next().unwrap().replace('/', "_")));
                let r = run_deck_text(&dir, SPECIAL, &[("w", w), ("style", &style), ("coeff", &coeff)]);
                assert!(r.ok, "{law} w {w} {label}: {:?}\n{}", error_line(&r.output), r.output);
                dumps.push(read_dump(&dir.join("run.dump")));
            }
            for (step, a) in &dumps[0] {
                let b = &dumps[1][step];
                for c in ["fx", "fy", "fz", "tqx", "tqy", "tqz"] {
                    assert!(a.col(c) == b.col(c), "{law}, special weight {w}, step {step}: {c} {:?} vs {:?}", a.col(c), b.col(c));
                }
            }
            // the bonded pair is excluded (w = 0) or weighted: atom 2 touches only atom 1
            let f2 = dumps[0][&0].col("fx")[1];
            assert!((w == "0.0") == (f2 == 0.0), "{law}, w {w}: force on atom 2 {f2}");
        }
    }
}
