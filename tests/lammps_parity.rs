//! `pair_style gnn none` against LAMMPS `pair_style granular` with the same pair_coeff lines,
//! in the real LAMMPS of the pip wheel: a dense polydisperse packing of two particle types
//! (mixed coefficients) compressed in a periodic box (ghost atoms, re-neighbouring).
//!
//! Bar (issue 2): per-atom forces and torques agree to a relative 1e-10 on the first step,
//! positions to 1e-8 of a diameter after 2000 steps, and the pressure is the same. Issue 20 adds
//! the rolling (sds) and twisting (marshall, sds) models and the tangential variants
//! mindlin_rescale, mindlin/force and mindlin_rescale/force, with spinning spheres, and the
//! cohesive models dmt and jkr, which also run a pull-apart of isolated pairs
//! (lammps-inputs/parity/in.jkr_pullapart), in which JKR contacts last beyond touching.
//! Heat conduction (`heat area`, `heat radius`) runs its own compression
//! (lammps-inputs/parity/in.heat): temperatures, heat flows, forces and torques are the same to
//! the last digit of %.17g.

mod common;
use common::*;

const DECK: &str = "lammps-inputs/parity/in.dense_compression";

const HERTZ_CR: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5",
    "hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4",
);
const HERTZ_TSUJI: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping tsuji tangential mindlin NULL 1.0 0.5",
    "hertz/material 2e7 0.6 0.25 damping tsuji tangential mindlin NULL 1.0 0.4",
);
const HOOKE_MV: (&str, &str) = (
    "hooke 300 1e4 damping mass_velocity tangential linear_history 85 0.5 0.5",
    "hooke 400 1.2e4 damping mass_velocity tangential linear_history 110 0.5 0.4",
);

/// The spheres start spinning (angular velocities of about 20 rad/s, surface speeds like the
/// translational ones), so that the rolling and twisting models act from the first step.
const SPIN: (&str, &str) = ("spin", "20");

const ROLL_MARSHALL: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5 rolling sds 1e3 0.01 0.1 twisting marshall",
    "hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4 rolling sds 2e3 0.02 0.2 twisting marshall",
);
const RESCALE_TWIST_SDS: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping viscoelastic tangential mindlin_rescale NULL 1.0 0.5 twisting sds 1e-5 1e-10 1e-5",
    "hertz/material 2e7 0.6 0.25 damping viscoelastic tangential mindlin_rescale NULL 1.0 0.4 twisting sds 2e-5 2e-10 2e-5",
);
const HOOKE_MINDLIN_FORCE: (&str, &str) = (
    "hooke 300 1e4 damping mass_velocity tangential mindlin/force 2e6 0.5 0.5 rolling sds 1e3 0.01 0.1",
    "hooke 400 1.2e4 damping mass_velocity tangential mindlin/force 3e6 0.5 0.4 rolling sds 2e3 0.02 0.2",
);
const RESCALE_FORCE: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping tsuji tangential mindlin_rescale/force NULL 1.0 0.5 rolling sds 1e3 0.01 0.1 twisting sds 1e-5 1e-10 1e-5",
    "hertz/material 2e7 0.6 0.25 damping tsuji tangential mindlin_rescale/force NULL 1.0 0.4 rolling sds 2e3 0.02 0.2 twisting sds 2e-5 2e-10 2e-5",
);

/// The pair_coeff lines `c` with `synchronized_verlet` (the mixed pair 1 2 stays without it, as
/// pair granular mixes it).
fn synchronized(c: (&str, &str)) -> (String, String) {
    (format!("{} synchronized_verlet", c.0), format!("{} synchronized_verlet", c.1))
}

const JKR_MINDLIN: (&str, &str) = (
    "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5",
    "jkr 2e7 0.6 0.25 1.0 tangential mindlin NULL 1.0 0.4",
);
/// The combination of the issue: jkr + mindlin + rolling sds + twisting marshall (the rolling and
/// twisting models bounded by JKR's F_n,crit).
const JKR_ROLL_MARSHALL: (&str, &str) = (
    "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5 rolling sds 1e3 0.01 0.1 twisting marshall",
    "jkr 2e7 0.6 0.25 1.0 tangential mindlin NULL 1.0 0.4 rolling sds 2e3 0.02 0.2 twisting marshall",
);
/// dmt + mindlin_rescale/force + twisting sds.
const DMT_RESCALE_FORCE: (&str, &str) = (
    "dmt 1e7 0.5 0.3 2.0 damping mass_velocity tangential mindlin_rescale/force NULL 1.0 0.5 twisting sds 1e-5 1e-10 1e-5",
    "dmt 2e7 0.6 0.25 1.0 damping mass_velocity tangential mindlin_rescale/force NULL 1.0 0.4 twisting sds 2e-5 2e-10 2e-5",
);
const DMT_MINDLIN: (&str, &str) = (
    "dmt 1e7 0.5 0.3 2.0 damping mass_velocity tangential mindlin NULL 1.0 0.5",
    "dmt 2e7 0.6 0.25 1.0 damping mass_velocity tangential mindlin NULL 1.0 0.4",
);
const DMT_LINEAR: (&str, &str) = (
    "dmt 1e7 0.005 0.3 2.0 damping velocity tangential linear_history 300 0.5 0.5",
    "dmt 2e7 0.006 0.25 1.0 damping velocity tangential linear_history 400 0.5 0.4",
);

fn compare(name: &str, coeffs: (&str, &str), extra: &[(&str, &str)], natoms: usize) {
    let deck = root().join(DECK);
    let mut results = Vec::new();
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("{name}-{}", style.replace(' ', "_")));
        let mut vars = vec![("style", style), ("c11", coeffs.0), ("c22", coeffs.1), ("nsteps", "2000"), ("out", "run")];
        vars.extend_from_slice(extra);
        let run = run_lammps(&dir, &deck, &vars);
        assert!(run.ok, "{name} {style} failed: {:?}\n{}", error_line(&run.output), run.output);
        results.push((dir, run));
    }
    let (ref_dir, ref_run) = &results[0];
    let (gnn_dir, gnn_run) = &results[1];
    assert!(gnn_run.output.contains("pair gnn, perpetual"), "the gnn run used pair gnn");
    let builds: u64 = gnn_run
        .output
        .lines()
        .find_map(|l| l.strip_prefix("Neighbor list builds = "))
        .and_then(|s| s.trim().parse().ok())
        .expect("neighbour build count");
    assert!(builds > 0, "the run must re-neighbour so that history transfer is exercised");

    let a = read_dump(&ref_dir.join("run.dump"));
    let b = read_dump(&gnn_dir.join("run.dump"));
    assert_eq!(a[&0].rows.len(), natoms);
    assert_eq!(a[&0].col("id"), b[&0].col("id"));

    // first step: forces, torques, per-atom virial
    let f0 = max_rel_diff(&a[&0], &b[&0], ["fx", "fy", "fz"]);
    let t0 = max_rel_diff(&a[&0], &b[&0], ["tqx", "tqy", "tqz"]);
    let s0 = max_rel_diff(&a[&0], &b[&0], ["c_sa[1]", "c_sa[2]", "c_sa[3]"]);
    let s0o = max_rel_diff(&a[&0], &b[&0], ["c_sa[4]", "c_sa[5]", "c_sa[6]"]);
    eprintln!("{name}: step 0 max relative difference: force {f0:e}, torque {t0:e}, stress/atom {s0:e} {s0o:e}");
    assert!(f0 <= 1e-10 && t0 <= 1e-10, "{name}: first-step forces {f0:e}, torques {t0:e}");
    assert!(s0 <= 1e-10 && s0o <= 1e-10, "{name}: per-atom virial {s0:e} {s0o:e}");

    // after 2000 steps: positions in units of the smallest diameter
    let (fa, fb) = (&a[&2000], &b[&2000]);
    let dmin = fa.col("radius").iter().fold(f64::INFINITY, |m, r| m.min(2.0 * r));
    let mut dx_max: f64 = 0.0;
    for c in ["x", "y", "z"] {
        for (p, q) in fa.col(c).iter().zip(fb.col(c)) {
            dx_max = dx_max.max((p - q).abs() / dmin);
        }
    }
    eprintln!("{name}: positions after 2000 steps differ by at most {dx_max:e} diameters");
    assert!(dx_max <= 1e-8, "{name}: positions differ by {dx_max:e} diameters");

    // pressure (pair part, all six components) on every thermo row
    let (ha, ra) = thermo(&ref_run.output);
    let (hb, rb) = thermo(&gnn_run.output);
    assert_eq!(ha, hb);
    assert_eq!(ra.len(), rb.len());
    assert!(ra.len() >= 2);
    for (x, y) in ra.iter().zip(&rb) {
        for k in 3..x.len() {
            let scale = x[3..6].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!((x[k] - y[k]).abs() <= 1e-10 * scale, "{name}: pressure {} {} vs {}", ha[k], x[k], y[k]);
        }
    }
}

#[test]
fn hertz_material_coeff_restitution_mindlin_3d() {
    compare("hertz_cr_3d", HERTZ_CR, &[], 4000);
}

#[test]
fn hertz_material_tsuji_mindlin_3d() {
    compare("hertz_tsuji_3d", HERTZ_TSUJI, &[], 4000);
}

#[test]
fn hooke_mass_velocity_linear_history_3d() {
    compare("hooke_mv_3d", HOOKE_MV, &[], 4000);
}

#[test]
fn hertz_material_coeff_restitution_mindlin_3d_newton_off() {
    compare("hertz_cr_3d_newton_off", HERTZ_CR, &[("newton", "off")], 4000);
}

#[test]
fn hertz_material_coeff_restitution_mindlin_2d() {
    compare("hertz_cr_2d", HERTZ_CR, &[("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn hertz_material_tsuji_mindlin_2d() {
    compare("hertz_tsuji_2d", HERTZ_TSUJI, &[("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn hooke_mass_velocity_linear_history_2d() {
    compare("hooke_mv_2d", HOOKE_MV, &[("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn rolling_sds_twisting_marshall_3d() {
    compare("roll_marshall_3d", ROLL_MARSHALL, &[SPIN], 4000);
}

#[test]
fn rolling_sds_twisting_marshall_3d_newton_off() {
    compare("roll_marshall_3d_newton_off", ROLL_MARSHALL, &[SPIN, ("newton", "off")], 4000);
}

#[test]
fn rolling_sds_twisting_marshall_2d() {
    compare("roll_marshall_2d", ROLL_MARSHALL, &[SPIN, ("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn mindlin_rescale_twisting_sds_3d() {
    compare("rescale_twist_sds_3d", RESCALE_TWIST_SDS, &[SPIN], 4000);
}

#[test]
fn mindlin_rescale_twisting_sds_3d_newton_off() {
    compare("rescale_twist_sds_3d_newton_off", RESCALE_TWIST_SDS, &[SPIN, ("newton", "off")], 4000);
}

#[test]
fn hooke_mindlin_force_rolling_sds_3d() {
    compare("hooke_mindlin_force_3d", HOOKE_MINDLIN_FORCE, &[SPIN], 4000);
}

#[test]
fn hooke_mindlin_force_rolling_sds_2d() {
    compare("hooke_mindlin_force_2d", HOOKE_MINDLIN_FORCE, &[SPIN, ("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn mindlin_rescale_force_rolling_twisting_sds_3d() {
    compare("rescale_force_3d", RESCALE_FORCE, &[SPIN], 4000);
}

#[test]
fn mindlin_rescale_force_rolling_twisting_sds_3d_newton_off() {
    compare("rescale_force_3d_newton_off", RESCALE_FORCE, &[SPIN, ("newton", "off")], 4000);
}

#[test]
fn synchronized_verlet_rolling_marshall_3d() {
    let c = synchronized(ROLL_MARSHALL);
    compare("sync_roll_marshall_3d", (&c.0, &c.1), &[SPIN], 4000);
}

#[test]
fn synchronized_verlet_rolling_marshall_3d_newton_off() {
    let c = synchronized(ROLL_MARSHALL);
    compare("sync_roll_marshall_3d_newton_off", (&c.0, &c.1), &[SPIN, ("newton", "off")], 4000);
}

#[test]
fn synchronized_verlet_rolling_marshall_2d() {
    let c = synchronized(ROLL_MARSHALL);
    compare("sync_roll_marshall_2d", (&c.0, &c.1), &[SPIN, ("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn synchronized_verlet_hooke_linear_history_3d() {
    let c = synchronized(HOOKE_MV);
    compare("sync_hooke_mv_3d", (&c.0, &c.1), &[SPIN], 4000);
}

#[test]
fn synchronized_verlet_mindlin_rescale_force_3d() {
    let c = synchronized(RESCALE_FORCE);
    compare("sync_rescale_force_3d", (&c.0, &c.1), &[SPIN], 4000);
}

/// A small spinning packing (as the dense deck, 4 ncell^3 spheres) run for `${nsteps}` steps,
/// then compute pair/local's pair granular values (force, p1-p12) dumped.
const PAIR_LOCAL: &str = "
units si
atom_style sphere
atom_modify map array
boundary p p p
lattice fcc 1.41421356237e-3
region box block 0 4 0 4 0 4
create_box 2 box
create_atoms 1 box
set type 1 type/fraction 2 0.4 7
variable d atom 1.0e-3*(0.9+0.2*random(0,1,7))
set group all diameter v_d
set group all density 2500
displace_atoms all random 2e-5 2e-5 2e-5 7
variable vx atom 0.01*normal(0,1,8)
variable vy atom 0.01*normal(0,1,9)
variable vz atom 0.01*normal(0,1,10)
velocity all set v_vx v_vy v_vz
variable wx atom 20*normal(0,1,11)
variable wy atom 20*normal(0,1,12)
variable wz atom 20*normal(0,1,13)
set group all omega v_wx v_wy v_wz
pair_style ${style}
pair_coeff 1 1 ${c11}
pair_coeff 2 2 ${c22}
comm_modify vel yes
neighbor 1e-4 bin
timestep 2e-6
fix 1 all nve/sphere
run ${nsteps}
compute pl all pair/local force p1 p2 p3 p4 p5 p6 p7 p8 p9 p10 p11 p12
compute pid all property/local patom1 patom2
dump d all local 1 pairs.dump c_pid[1] c_pid[2] c_pl[*]
dump_modify d format float %.17g
run 0
";

#[test]
fn pair_local_reports_the_rolling_force_and_twisting_torque_of_pair_granular() {
    // p5-p8: rolling pseudo-force and its norm, p9: twisting torque, after 200 steps (so that
    // the rolling and twisting histories are loaded)
    let c = RESCALE_FORCE;
    let mut dumps = vec![];
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("pair_local_rolling_{}", style.replace(' ', "_")));
        let r = run_deck_text(&dir, PAIR_LOCAL, &[("style", style), ("c11", c.0), ("c22", c.1), ("nsteps", "200")]);
        assert!(r.ok, "{style}: {:?}\n{}", error_line(&r.output), r.output);
        dumps.push(std::fs::read_to_string(dir.join("pairs.dump")).unwrap());
    }
    let rows = |s: &str| -> Vec<Vec<f64>> {
        let mut v: Vec<Vec<f64>> = s.lines().skip(9).map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    };
    let (g, n) = (rows(&dumps[0]), rows(&dumps[1]));
    assert!(g.len() > 50, "{} contacts", g.len());
    assert!(g.iter().any(|r| r[2 + 8] != 0.0) && g.iter().any(|r| r[2 + 9] != 0.0), "rolling force and twisting torque reported");
    assert_eq!(g, n, "compute pair/local rows identical to pair granular's");
}

#[test]
fn jkr_mindlin_3d() {
    compare("jkr_mindlin_3d", JKR_MINDLIN, &[], 4000);
}

#[test]
fn jkr_mindlin_3d_newton_off() {
    compare("jkr_mindlin_3d_newton_off", JKR_MINDLIN, &[("newton", "off")], 4000);
}

#[test]
fn jkr_mindlin_2d() {
    compare("jkr_mindlin_2d", JKR_MINDLIN, &[("dim", "2"), ("ncell", "16")], 2048);
}

#[test]
fn jkr_mindlin_rolling_sds_twisting_marshall_3d() {
    compare("jkr_roll_marshall_3d", JKR_ROLL_MARSHALL, &[SPIN], 4000);
}

#[test]
fn jkr_mindlin_rolling_sds_twisting_marshall_2d_newton_off() {
    compare("jkr_roll_marshall_2d_newton_off", JKR_ROLL_MARSHALL, &[SPIN, ("dim", "2"), ("ncell", "16"), ("newton", "off")], 2048);
}

#[test]
fn dmt_mindlin_rescale_force_twisting_sds_3d() {
    compare("dmt_rescale_force_3d", DMT_RESCALE_FORCE, &[SPIN], 4000);
}

#[test]
fn dmt_mindlin_3d() {
    compare("dmt_mindlin_3d", DMT_MINDLIN, &[], 4000);
}

#[test]
fn dmt_linear_history_3d_newton_off() {
    compare("dmt_linear_history_3d_newton_off", DMT_LINEAR, &[("newton", "off")], 4000);
}

#[test]
fn dmt_linear_history_2d() {
    compare("dmt_linear_history_2d", DMT_LINEAR, &[("dim", "2"), ("ncell", "16")], 2048);
}

/// Per frame of a pull-apart dump (pairs k and k + n, isolated; periodic box): the frames in which
/// pair k is stretched beyond touching (centre distance above R_i + R_j) and still carries a
/// force, and the pairs that end apart without force.
fn stretched_contacts(frames: &std::collections::BTreeMap<i64, Frame>, box_len: f64) -> (usize, usize) {
    let mut stretched = 0;
    let mut apart = 0;
    for (step, f) in frames {
        let n = f.rows.len() / 2;
        let (x, y, z, r) = (f.col("x"), f.col("y"), f.col("z"), f.col("radius"));
        let (fx, fy, fz) = (f.col("fx"), f.col("fy"), f.col("fz"));
        for k in 0..n {
            let d: Vec<f64> = [&x, &y, &z].iter().map(|c| c[k + n] - c[k]).map(|d| d - box_len * (d / box_len).round()).collect();
            let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let force = (fx[k] * fx[k] + fy[k] * fy[k] + fz[k] * fz[k]).sqrt();
            if dist > r[k] + r[k + n] && force > 0.0 {
                stretched += 1;
            }
            if *step == *frames.keys().last().unwrap() && dist > r[k] + r[k + n] && force == 0.0 {
                apart += 1;
            }
        }
    }
    (stretched, apart)
}

/// Pairs of JKR spheres pulled apart: contacts stretched beyond touching keep their tensile force
/// until the pull-off distance (the flag of having been in contact, kept across steps and
/// re-neighbouring), the fast pairs break, the slow ones stay bound; every frame's forces and
/// torques agree with pair granular's to 1e-10 (they are the same to the last bit).
fn pullapart(name: &str, extra: &[(&str, &str)]) {
    let deck = root().join("lammps-inputs/parity/in.jkr_pullapart");
    let mut dumps = Vec::new();
    let mut cutoffs = Vec::new();
    let mut locals = Vec::new();
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("{name}-{}", style.replace(' ', "_")));
        let mut vars = vec![("style", style), ("out", "run"), ("local", "1")];
        vars.extend_from_slice(extra);
        let run = run_lammps(&dir, &deck, &vars);
        assert!(run.ok, "{name} {style} failed: {:?}\n{}", error_line(&run.output), run.output);
        let builds: u64 = run.output.lines().find_map(|l| l.strip_prefix("Neighbor list builds = ")).and_then(|s| s.trim().parse().ok()).expect("build count");
        assert!(builds > 0, "{name}: the run must re-neighbour (the flags move with the history)");
        cutoffs.push(run.output.lines().find_map(|l| l.trim().strip_prefix("master list distance cutoff = ").map(String::from)).expect("neighbour cutoff"));
        dumps.push(read_dump(&dir.join("run.dump")));
        locals.push(read_dump(&dir.join("run.local.dump")));
    }
    // the neighbour cutoff includes the pull-off distance as pair granular's init_one does
    assert_eq!(cutoffs[0], cutoffs[1], "{name}: neighbour cutoff");
    // compute pair/local (single(), with the stored flags) lists the same pairs with the same
    // values: the list is by type-pair cutoff, not by R_i + R_j + skin, as pair granular's with
    // a model in contact beyond touching
    assert_eq!(locals[0].keys().collect::<Vec<_>>(), locals[1].keys().collect::<Vec<_>>());
    let mut local_tensile = 0;
    for (step, la) in &locals[0] {
        let lb = &locals[1][step];
        assert_eq!(la.rows, lb.rows, "{name} step {step}: compute pair/local");
        local_tensile += la.rows.iter().filter(|r| r[3] < 0.0).count();
    }
    assert!(local_tensile > 0, "{name}: compute pair/local saw no tensile contact");
    let (a, b) = (&dumps[0], &dumps[1]);
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    let mut worst: f64 = 0.0;
    for (step, fa) in a {
        let fb = &b[step];
        let f = max_rel_diff(fa, fb, ["fx", "fy", "fz"]);
        let t = max_rel_diff(fa, fb, ["tqx", "tqy", "tqz"]);
        assert!(f <= 1e-10 && t <= 1e-10, "{name} step {step}: forces {f:e}, torques {t:e}");
        worst = worst.max(f).max(t);
    }
    let box_len = 4.0 * 5e-3;
    let (sa, pa) = stretched_contacts(a, box_len);
    let (sb, pb) = stretched_contacts(b, box_len);
    eprintln!("{name}: {sa} stretched contact frames, {pa} of 64 pairs apart at the end; max relative difference {worst:e}");
    assert_eq!((sa, pa), (sb, pb), "{name}: granular vs gnn none");
    assert!(sa >= 50, "{name}: only {sa} frames with a contact stretched beyond touching");
    assert!(pa > 0 && pa < 64, "{name}: {pa} of 64 pairs apart at the end: both outcomes are wanted");
}

#[test]
fn jkr_pullapart_beyond_contact() {
    pullapart("jkr_pullapart", &[]);
}

#[test]
fn jkr_pullapart_beyond_contact_newton_off() {
    pullapart("jkr_pullapart_newton_off", &[("newton", "off")]);
}

/// The heat deck: hertz/material + mindlin with `heat area` (heat transfer coefficients 1e4 and
/// 2e4 W/(m^2 K): the mixed pair 1 2 takes sqrt(2) 1e4).
const HEAT_AREA: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5 heat area 1e4",
    "hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4 heat area 2e4",
);
/// `heat radius` (conductivities 1 and 2 W/(m K)).
const HEAT_RADIUS: (&str, &str) = (
    "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5 heat radius 1.0",
    "hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4 heat radius 2.0",
);
/// hooke, whose force does not read the contact radius: the heat model alone asks for it.
const HEAT_RADIUS_HOOKE: (&str, &str) = (
    "hooke 300 1e4 damping mass_velocity tangential linear_history 85 0.5 0.5 heat radius 1.0",
    "hooke 400 1.2e4 damping mass_velocity tangential linear_history 110 0.5 0.4 heat radius 2.0",
);
/// jkr, whose contact radius is its own (not sqrt(delta R_eff)) and whose contacts last beyond
/// touching.
const HEAT_AREA_JKR: (&str, &str) = (
    "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5 heat area 1e4",
    "jkr 2e7 0.6 0.25 1.0 tangential mindlin NULL 1.0 0.4 heat area 2e4",
);

/// Runs lammps-inputs/parity/in.heat with pair granular and pair gnn none and requires every
/// dumped value (positions, forces, torques, temperature, heatflow: 5 frames over 1000 steps) and
/// every thermo value (pressure, the sum of the temperatures) to be the same, printed at %.17g;
/// the temperatures must have changed (heat flowed) and both types (and so the mixed pair) be
/// present.
fn compare_heat(name: &str, coeffs: (&str, &str), extra: &[(&str, &str)]) {
    let deck = root().join("lammps-inputs/parity/in.heat");
    let mut runs = Vec::new();
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("{name}-{}", style.replace(' ', "_")));
        let mut vars = vec![("style", style), ("c11", coeffs.0), ("c22", coeffs.1), ("out", "run")];
        vars.extend_from_slice(extra);
        let run = run_lammps(&dir, &deck, &vars);
        assert!(run.ok, "{name} {style} failed: {:?}\n{}", error_line(&run.output), run.output);
        runs.push((read_dump(&dir.join("run.dump")), run));
    }
    let ((a, ra), (b, rb)) = (&runs[0], &runs[1]);
    assert!(rb.output.contains("pair gnn, perpetual"), "the gnn run used pair gnn");
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    assert_eq!(a.len(), 5, "frames");
    let (first, last) = (&a[&0], &a[a.keys().last().unwrap()]);
    assert_eq!(first.cols, b[&0].cols);
    let types = first.col("type");
    assert!(types.contains(&1.0) && types.contains(&2.0), "both types");
    let (t0, t1) = (first.col("c_heat[1]"), last.col("c_heat[1]"));
    let dt_max = t0.iter().zip(&t1).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
    let flowing = last.col("c_heat[2]").iter().filter(|q| **q != 0.0).count();
    assert!(dt_max > 1.0 && flowing > t0.len() / 2, "{name}: the temperatures changed by at most {dt_max} K, {flowing} atoms with a heat flow");
    for (step, fa) in a {
        let fb = &b[step];
        for (k, col) in fa.cols.iter().enumerate() {
            let diff = fa.rows.iter().zip(&fb.rows).map(|(p, q)| (p[k] - q[k]).abs()).fold(0.0, common::nan_max);
            let differing = fa.rows.iter().zip(&fb.rows).filter(|(p, q)| p[k].to_bits() != q[k].to_bits()).count();
            assert!(differing == 0, "{name} step {step}: {col} differs for {differing} atoms (by up to {diff:e})");
        }
    }
    let (ha, ta) = thermo(&ra.output);
    let (hb, tb) = thermo(&rb.output);
    assert_eq!((ha, ta.len()), (hb, tb.len()));
    assert_eq!(ta, tb, "{name}: thermo (sum of temperatures, pressure)");
    eprintln!("{name}: temperatures, heat flows, forces and torques identical (0 difference) over {} frames; temperatures changed by up to {dt_max:.3} K", a.len());
}

#[test]
fn heat_area_3d() {
    compare_heat("heat_area_3d", HEAT_AREA, &[]);
}

#[test]
fn heat_area_3d_newton_off() {
    compare_heat("heat_area_3d_newton_off", HEAT_AREA, &[("newton", "off")]);
}

#[test]
fn heat_radius_3d() {
    compare_heat("heat_radius_3d", HEAT_RADIUS, &[]);
}

#[test]
fn heat_radius_3d_newton_off() {
    compare_heat("heat_radius_3d_newton_off", HEAT_RADIUS, &[("newton", "off")]);
}

#[test]
fn heat_radius_hooke_3d() {
    compare_heat("heat_radius_hooke_3d", HEAT_RADIUS_HOOKE, &[]);
}

#[test]
fn heat_area_jkr_3d_newton_off() {
    compare_heat("heat_area_jkr_3d_newton_off", HEAT_AREA_JKR, &[("newton", "off")]);
}

/// Two materials poured from 3-23 mm into a box onto a `fix wall/gran` floor
/// (lammps-inputs/parity/in.pour_two_materials, 200 spheres, 20000 steps): pair gnn none equals
/// pair granular in every dumped value and thermo row for the cohesive sub-models with rolling and
/// twisting resistance, and for a cohesive mixture with an explicit cross pair.
#[test]
fn pour_into_a_box_new_sub_models() {
    let deck = root().join("lammps-inputs/parity/in.pour_two_materials");
    let cases: [(&str, &str, &str, &str); 3] = [
        (
            "jkr_roll_marshall",
            "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5 rolling sds 1e3 50 0.3 twisting marshall",
            "jkr 2e7 0.6 0.25 1.0 tangential mindlin NULL 1.0 0.4 rolling sds 2e3 50 0.3 twisting marshall",
            "",
        ),
        (
            "dmt_rescale_force_twist_sds",
            "dmt 1e7 0.5 0.3 2.0 tangential mindlin_rescale/force NULL 1.0 0.5 twisting sds 1e-5 1e-10 1e-5",
            "dmt 2e7 0.6 0.25 1.0 tangential mindlin_rescale/force NULL 1.0 0.4 twisting sds 1e-5 1e-10 1e-5",
            "",
        ),
        (
            "jkr_dmt_mixture",
            "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5",
            "dmt 2e7 0.6 0.25 1.0 tangential mindlin NULL 1.0 0.4",
            "dmt 1.5e7 0.55 0.28 1.4 tangential mindlin NULL 1.0 0.45",
        ),
    ];
    for (name, c11, c22, c12) in cases {
        let mut runs = Vec::new();
        for style in ["granular", "gnn none"] {
            let dir = scratch(&format!("pour_box_{name}_{}", style.replace(' ', "_")));
            let mix = if c12.is_empty() { "0" } else { "1" };
            let r = run_lammps(&dir, &deck, &[("style", style), ("c11", c11), ("c22", c22), ("mix12", mix), ("c12", c12), ("out", "run")]);
            assert!(r.ok, "{name} {style}: {:?}\n{}", error_line(&r.output), r.output);
            runs.push((read_dump(&dir.join("run.dump")), thermo(&r.output).1));
        }
        let (a, b) = (&runs[0].0[&20000], &runs[1].0[&20000]);
        assert_eq!(a.rows.len(), 200, "{name}: all spheres poured");
        assert_frames_equal(name, a, b);
        assert_eq!(runs[0].1, runs[1].1, "{name}: thermo rows");
    }
}

/// The combination of the issue on the pour: type 1 1 jkr + mindlin + rolling sds + twisting
/// marshall, types 2 2 and 1 2 dmt + mindlin_rescale/force + twisting sds. pair granular lays the
/// history out in slots as long as each slot's longest over the type pairs, so the 2-2 and 1-2
/// contacts have an unused rolling slot before their twisting value; its
/// `PairGranular::transfer_history` then walks such a model's own (packed) `size_history` and
/// factors, and leaves the aligned twisting value of the partner's copy unwritten. pair granular's
/// run therefore changes when those pairs get an inert `rolling sds 0 0 0` (zero torque, the same
/// physics), which makes the two layouts coincide. pair gnn none must give that layout-independent
/// run: with the inert rolling, the same as pair granular bit for bit, and without it, the same as
/// with it.
#[test]
fn pour_mixed_history_layouts() {
    let deck = root().join("lammps-inputs/parity/in.pour_two_materials");
    let c11 = "jkr 1e7 0.5 0.3 2.0 tangential mindlin NULL 1.0 0.5 rolling sds 1e3 50 0.3 twisting marshall";
    let c22 = "dmt 2e7 0.6 0.25 1.0 tangential mindlin_rescale/force NULL 1.0 0.4 twisting sds 1e-5 1e-10 1e-5";
    let c22_inert = "dmt 2e7 0.6 0.25 1.0 tangential mindlin_rescale/force NULL 1.0 0.4 rolling sds 0 0 0 twisting sds 1e-5 1e-10 1e-5";
    let run = |style: &str, c22: &str, tag: &str| {
        let dir = scratch(&format!("pour_layouts_{tag}"));
        let r = run_lammps(&dir, &deck, &[("style", style), ("c11", c11), ("c22", c22), ("mix12", "1"), ("c12", c22), ("out", "run")]);
        assert!(r.ok, "{tag}: {:?}\n{}", error_line(&r.output), r.output);
        (read_dump(&dir.join("run.dump")), thermo(&r.output).1)
    };
    let granular_inert = run("granular", c22_inert, "granular_inert");
    let gnn_inert = run("gnn none", c22_inert, "gnn_inert");
    let gnn = run("gnn none", c22, "gnn");
    let (a, b, c) = (&granular_inert.0[&20000], &gnn_inert.0[&20000], &gnn.0[&20000]);
    assert_eq!(a.rows.len(), 200, "all spheres poured");
    assert_frames_equal("inert rolling: pair granular against pair gnn none", a, b);
    assert_eq!(granular_inert.1, gnn_inert.1, "inert rolling: thermo rows");
    assert_frames_equal("pair gnn none with and without the inert rolling", b, c);
    assert_eq!(gnn_inert.1, gnn.1, "pair gnn none with and without the inert rolling: thermo rows");
    // for the record (not asserted: it is LAMMPS's behaviour, which a later LAMMPS may fix)
    let granular = run("granular", c22, "granular");
    let f = &granular.0[&20000];
    eprintln!("pair granular with and without the inert rolling: largest relative force difference {:.3e}", max_rel_diff(f, a, ["fx", "fy", "fz"]));
}
