//! `pair_style gnn MODEL` in the real LAMMPS with a model trained here (tch, feature `train`) on
//! the tiny data set: a compression runs with learned forces (no NaN, same start as pair
//! granular; how closely a model follows pair granular over a whole compression is measured by
//! scripts/gnndata/validate.py with the default models) and reports its fallback; momentum
//! is conserved to round-off; newton on and off agree; a scene far outside the envelope falls
//! back completely and then equals pair granular exactly; a 3D model refuses a 2D run and other
//! units; the model's analytic model is the default fallback; contacts below the model's accuracy
//! floor fall back; the fallback law's rolling and twisting torques are added to learned contacts,
//! and so is its heat flow (heat area, heat radius).
#![cfg(feature = "train")]

mod common;
use common::*;
use lammps_gnn::train::data::load;
use lammps_gnn::train::fit::train;
use lammps_gnn::train::Config;
use std::path::PathBuf;
use std::sync::OnceLock;

/// The small model trained on the tiny data set (common::tiny_model).
fn model() -> &'static PathBuf {
    static M: OnceLock<PathBuf> = OnceLock::new();
    M.get_or_init(|| tiny_model("learned_model"))
}

/// The model with its accuracy floor off (`load_floor no`): the small test model is not accurate
/// enough anywhere to pass its own floor, so the tests of what learned forces do (momentum,
/// newton on/off, fallback accounting) switch it off.
fn model_without_floor() -> String {
    format!("{} load_floor no", model().display())
}

fn decks() -> PathBuf {
    root().join("lammps-inputs/uniaxial")
}

/// A 250-sphere packing of an unseen seed, made once per test that needs it.
fn packing(dir: &std::path::Path) {
    let d = decks();
    let r = run_lammps(dir, &d.join("pack.in"), &[("decks", d.to_str().unwrap()), ("n", "250"), ("seed", "31"), ("out", "packing")]);
    assert!(r.ok, "{}", r.output);
}

#[test]
fn learned_compression_runs_and_reports_its_fallback() {
    let dir = scratch("learned_compress");
    packing(&dir);
    let d = decks();
    let m = model_without_floor();
    let mut series = vec![];
    for style in ["granular", "gnn"] {
        let r = run_lammps(
            &dir,
            &d.join("compress.in"),
            &[("decks", d.to_str().unwrap()), ("packing", "packing.data"), ("strain", "0.004"), ("K", "100000"), ("n0", "0"), ("wlen", "0"),
              ("pstyle", style), ("gnnmodel", &m), ("gnnstats", if style == "gnn" { "1" } else { "0" }), ("out", style)],
        );
        assert!(r.ok, "{style}: {:?}\n{}", error_line(&r.output), r.output);
        if style == "gnn" {
            assert!(r.output.contains("pair gnn: model") && r.output.contains("fallback from the model file"), "{}", r.output);
        }
        let rows: Vec<Vec<f64>> = std::fs::read_to_string(dir.join(format!("{style}.series"))).unwrap().lines()
            .filter(|l| !l.starts_with('#')).map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect();
        series.push(rows);
    }
    let (g, n) = (&series[0], &series[1]);
    assert!(n.iter().flatten().all(|v| v.is_finite()), "no NaN in the learned run");
    assert_eq!(n.len(), g.len(), "the learned run completes");
    assert!(n[0][3] > 0.0 && (n[0][3] - g[0][3]).abs() < 0.1 * g[0][3], "axial stress at the start {} vs granular {}", n[0][3], g[0][3]);
    let stats = std::fs::read_to_string(dir.join("gnn.gnnstats")).unwrap();
    let rows: Vec<Vec<f64>> = stats.lines().filter(|l| !l.starts_with('#')).map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect();
    assert!(rows.len() > 10);
    // pair gnn's contacts are LAMMPS's (compute contact/atom: coordination = 2 contacts / N on
    // the series row of the same step; exact at the start, within 1% later, as contact/atom counts
    // after fix deform has remapped the positions of the step), and its fractions are its counts
    let learned_series = &series[1];
    let natoms = 250.0;
    assert_eq!(rows[0][1], learned_series[0][5] * natoms / 2.0, "contacts at the start");
    for (r, s) in rows.iter().zip(learned_series) {
        assert_eq!(r[0], s[0], "the same steps");
        assert!((r[1] - s[5] * natoms / 2.0).abs() <= 0.01 * r[1], "step {}: pair gnn counts {} contacts, compute contact/atom {}", r[0], r[1], s[5] * natoms / 2.0);
        assert!(r[2] <= r[1] && r[2].fract() == 0.0, "fallback {} of {} contacts", r[2], r[1]);
        assert!((r[3] - r[2] / r[1]).abs() <= 1e-12, "step fallback fraction {} is {} / {}", r[3], r[2], r[1]);
    }
    assert!(rows.iter().all(|r| (0.0..=1.0).contains(&r[4])), "cumulative fallback fractions");
    assert_eq!(rows[0][0], 0.0, "the first row is the first force call");
    assert_eq!(rows[0][4], rows[0][3], "the cumulative fraction of the first force call is its own");
    // the comparison with pair granular above is of a learned run: most contacts took the
    // network's forces (a run that fell back everywhere would be pair granular's)
    assert!(rows.iter().all(|r| r[2] < 0.5 * r[1]), "most contacts learned at every step: {:?}", rows.iter().map(|r| (r[2], r[1])).collect::<Vec<_>>());
}

const CLOSED_BOX: &str = "
units si
dimension 3
boundary p p p
atom_style sphere
atom_modify map array
comm_modify vel yes
newton ${newton}
read_data packing.data
pair_style gnn ${model}
variable vx atom 0.01*(2*random(0,1,4)-1)
variable vy atom 0.01*(2*random(0,1,5)-1)
variable vz atom 0.01*(2*random(0,1,6)-1)
velocity all set v_vx v_vy v_vz
velocity all zero linear
timestep 3e-6
neighbor 0.4e-3 bin
fix 1 all nve/sphere
compute pg all pair gnn
variable px equal mass(all)*vcm(all,x)
variable py equal mass(all)*vcm(all,y)
variable pz equal mass(all)*vcm(all,z)
variable pabs atom mass*sqrt(vx*vx+vy*vy+vz*vz)
compute pabs all reduce sum v_pabs
thermo_style custom step v_px v_py v_pz c_pabs c_pg[1] c_pg[2]
thermo_modify format float %.17g
thermo 10
run 0
write_dump all custom start.dump id fx fy fz modify sort id format float %.17g
run 40
write_dump all custom final.dump id x y z modify sort id format float %.17g
";

#[test]
fn momentum_is_conserved_and_newton_on_and_off_agree() {
    let dir = scratch("learned_momentum");
    packing(&dir);
    let m = model_without_floor();
    let mut finals = vec![];
    for newton in ["on", "off"] {
        let r = run_deck_text(&dir, CLOSED_BOX, &[("newton", newton), ("model", &m)]);
        assert!(r.ok, "newton {newton}: {}", r.output);
        let (_, rows) = thermo(&r.output);
        assert!(rows.len() >= 6);
        for row in &rows {
            let p = (row[1] * row[1] + row[2] * row[2] + row[3] * row[3]).sqrt();
            assert!(p <= 1e-13 * row[4], "newton {newton}: total momentum {p:e} of sum |p| {:e}", row[4]);
            assert!(row[5] > 0.0 && row[6] < 0.5 * row[5], "newton {newton}: most of the {} contacts learned ({} fell back)", row[5], row[6]);
        }
        finals.push((read_dump(&dir.join("start.dump")).into_values().next().unwrap(), read_dump(&dir.join("final.dump")).into_values().next().unwrap()));
    }
    // the same forces up to the f32 round-off of the network (summation order differs) ...
    let ((fa, xa), (fb, xb)) = (&finals[0], &finals[1]);
    let fmax = ["fx", "fy", "fz"].iter().flat_map(|c| fa.col(c)).fold(0.0f64, |m, v| m.max(v.abs()));
    for c in ["fx", "fy", "fz"] {
        for (u, v) in fa.col(c).iter().zip(fb.col(c)) {
            assert!((u - v).abs() <= 1e-5 * fmax, "forces, newton on vs off: {u} {v} (max {fmax})");
        }
    }
    // ... and the same trajectory over 40 steps (to 1e-6 diameters)
    for c in ["x", "y", "z"] {
        for (u, v) in xa.col(c).iter().zip(xb.col(c)) {
            assert!((u - v).abs() < 1e-6 * 1e-3, "positions after 40 steps, newton on vs off: {u} {v}");
        }
    }
}

/// A per-contact model on several threads (its loop on spans of the list, the forces added in
/// list order) gives the forces and the trajectory of one thread bit for bit: the shipped m0 on
/// an 800-sphere packing (about 4800 listed pairs, enough for 2 threads), newton on. (The
/// threads keyword takes at most the machine's cores; the unit test
/// `the_lane_walk_gives_the_learned_forces_of_the_contact_by_contact_walk` runs 3 threads too.)
#[test]
fn a_per_contact_model_on_threads_gives_the_numbers_of_one_thread() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores < 2 {
        eprintln!("skipped: one core, and the threads keyword takes at most the machine's cores");
        return;
    }
    let dir = scratch("learned_threads");
    let d = decks();
    let r = run_lammps(&dir, &d.join("pack.in"), &[("decks", d.to_str().unwrap()), ("n", "800"), ("seed", "31"), ("out", "packing")]);
    assert!(r.ok, "{}", r.output);
    let m0 = root().join("lammps-inputs/models/m0.gnn");
    let mut dumps = vec![];
    for threads in [1, 2] {
        let model = format!("{} load_floor no threads {threads}", m0.display());
        let r = run_deck_text(&dir, CLOSED_BOX, &[("newton", "on"), ("model", &model)]);
        assert!(r.ok, "threads {threads}: {}", r.output);
        let (_, rows) = thermo(&r.output);
        let last = rows.last().unwrap();
        assert!(last[6] > 0.0 && last[6] < last[5], "threads {threads}: some contacts learned, some fallback: {} of {}", last[6], last[5]);
        dumps.push((std::fs::read_to_string(dir.join("start.dump")).unwrap(), std::fs::read_to_string(dir.join("final.dump")).unwrap()));
    }
    assert!(dumps[1].0 == dumps[0].0, "forces of the first call on 2 threads differ from one thread's");
    assert!(dumps[1].1 == dumps[0].1, "positions after 40 steps on 2 threads differ from one thread's");
}

#[test]
fn far_outside_the_envelope_the_fallback_takes_over_and_equals_pair_granular() {
    let dir = scratch("learned_extreme");
    let deck = root().join("lammps-inputs/validate/extreme.in");
    let m = model().to_str().unwrap().to_string();
    let mut p = vec![];
    for style in ["granular", "gnn"] {
        let r = run_lammps(&dir, &deck, &[("pstyle", style), ("model", &m), ("overlap", "0.5"), ("vel", "0.5"), ("out", style)]);
        assert!(r.ok, "{style}: {}", r.output);
        if style == "gnn" {
            assert!(r.output.contains("WARNING: Pair gnn: 100.0% of"), "warned once: {}", r.output);
            assert_eq!(r.output.matches("WARNING: Pair gnn").count(), 1, "warned once");
        }
        p.push(std::fs::read_to_string(dir.join(format!("{style}.series"))).unwrap());
    }
    assert_eq!(p[0], p[1], "all contacts fell back: the pressure series equals pair granular's");
    let stats = std::fs::read_to_string(dir.join("gnn.gnnstats")).unwrap();
    let last: Vec<f64> = stats.lines().last().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
    assert_eq!(last[4], 1.0, "cumulative fallback fraction");
}

#[test]
fn the_model_is_checked_against_the_deck() {
    let dir = scratch("learned_checks");
    let m = model().to_str().unwrap().to_string();
    let deck2d = "
units si
dimension 2
boundary p p p
atom_style sphere
comm_modify vel yes
region box block 0 0.01 0 0.01 -0.001 0.001
create_box 1 box
create_atoms 1 single 0.005 0.005 0
set group all diameter 1e-3 density 2500
pair_style gnn ${model}
fix 1 all nve/sphere
fix 2 all enforce2d
run 1
";
    let r = run_deck_text(&dir, deck2d, &[("model", &m)]);
    assert!(!r.ok);
    let e = error_line(&r.output).unwrap();
    assert!(e.starts_with("ERROR: Pair gnn model: the model was trained in 3D; this run has dimension 2"), "{e}");

    let cgs = deck2d.replace("units si", "units cgs").replace("dimension 2", "dimension 3").replace("-0.001 0.001", "0 0.01").replace("0.005 0.005 0", "0.005 0.005 0.005").replace("fix 2 all enforce2d\n", "");
    let r = run_deck_text(&dir, &cgs, &[("model", &m)]);
    let e = error_line(&r.output).unwrap();
    assert!(e.starts_with("ERROR: Pair gnn model: the model was trained in units si; this run uses units cgs (no conversion is applied)"), "{e}");

    let bad_kw = deck2d.replace("pair_style gnn ${model}", "pair_style gnn ${model} margin -1");
    let r = run_deck_text(&dir, &bad_kw, &[("model", &m)]);
    let e = error_line(&r.output).unwrap();
    assert!(e.starts_with("ERROR: Pair gnn pair_style: keyword margin = -1 must be finite and >= 0"), "{e}");
    // a thread count above the cores is refused at once (a pool of 100000 threads took minutes
    // to start)
    let many = deck2d.replace("pair_style gnn ${model}", "pair_style gnn ${model} threads 100000");
    let r = run_deck_text(&dir, &many, &[("model", &m)]);
    let e = error_line(&r.output).unwrap();
    assert!(e.starts_with("ERROR: Pair gnn pair_style: keyword threads = 100000 must be a whole number from 1 to"), "{e}");

    // a fallback with other sub-models than the training data's runs, with one warning that
    // names the type pair and the slot; the model's own fallback gives none
    let deck3d = cgs.replace("units cgs", "units si");
    let warning = "WARNING: Pair gnn: the fallback differs from the model the learned forces were trained on";
    let r = run_deck_text(&dir, &deck3d, &[("model", &m)]);
    assert!(r.ok, "{}", r.output);
    assert!(!r.output.contains(warning), "{}", r.output);
    let other = deck3d.replace("pair_style gnn ${model}\n", "pair_style gnn ${model}\n\
        pair_coeff * * hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin/liggghts NULL 1.0 0.5\nrun 1\n");
    let r = run_deck_text(&dir, &other, &[("model", &m)]);
    assert!(r.ok, "{}", r.output);
    assert_eq!(r.output.matches(warning).count(), 1, "one warning over two runs: {}", r.output);
    assert!(r.output.contains("types 1 1: tangential mindlin/liggghts (trained on mindlin)"), "{}", r.output);
}

/// A model trained with the rollout loss records the timesteps of its training windows; a run
/// at another timestep is refused with a clear error, a run at that timestep goes.
#[test]
fn rollout_trained_model_refuses_another_timestep() {
    let text = tiny_config(0, "epochs = 2\nbatch_graphs = 2\nseed = 3\nthreads = 1\nrollout_steps = 2\nrollout_weight = 0.01");
    let data = tiny_training_data();
    let cfg = Config::parse(&text).unwrap();
    let set = load(&data, &cfg.select).unwrap();
    let dir = scratch("learned_rollout_dt");
    let out = dir.join("rollout.gnn");
    train(&set, &cfg, &text, &out, "test", None, &mut |_| {}).unwrap();
    let model = lammps_gnn::model::Model::load(&out).unwrap();
    let r = model.meta.rollout.expect("the file says the model was trained on rollouts");
    assert_eq!(r.steps, 2);
    assert_eq!(r.dt_min, r.dt_max, "the tiny training run has one timestep");
    assert_eq!(r.dt_min, set.runs.iter().find_map(|run| run.window.as_ref()).unwrap().0.dt, "the windows' timestep");
    packing(&dir);
    let d = decks();
    let m = out.to_str().unwrap().to_string();
    // compress.in sets the timestep from rmin: 0.4e-3 is that of the training runs, 0.3e-3 not
    for (rmin, ok) in [("0.4e-3", true), ("0.3e-3", false)] {
        let r = run_lammps(
            &dir,
            &d.join("compress.in"),
            &[("decks", d.to_str().unwrap()), ("packing", "packing.data"), ("strain", "0.0005"), ("K", "100000"), ("n0", "0"), ("wlen", "0"),
              ("rmin", rmin), ("pstyle", "gnn"), ("gnnmodel", &m), ("out", "run")],
        );
        if ok {
            assert!(r.ok, "rmin {rmin}: {:?}", error_line(&r.output));
        } else {
            let e = error_line(&r.output).unwrap_or_default();
            assert!(!r.ok && e.contains("trained with rollouts at timestep") && e.contains("this run uses"), "rmin {rmin}: {e}\n{}", r.output);
        }
    }
}

#[test]
fn contacts_below_the_accuracy_floor_fall_back() {
    // the floor is measured at the end of training and stored in the model file; the small test
    // model is not accurate enough in any bin, so its floor trusts nothing
    let floor = lammps_gnn::model::Model::load(model()).unwrap().meta.accuracy_floor.expect("measured at the end of training");
    assert_eq!(floor.delta_over_r_min, lammps_gnn::eval::accuracy::NOTHING_TRUSTED, "the small model's floor");
    assert_eq!(floor.val_below_fraction, 1.0, "every validation contact is below a floor that trusts nothing");
    // the compression of the first test: with the floor every contact falls back, without it the
    // model takes most of them
    let dir = scratch("learned_floor");
    packing(&dir);
    let d = decks();
    let mut last = vec![];
    for (tag, m) in [("floor", model().to_str().unwrap().to_string()), ("nofloor", model_without_floor())] {
        let r = run_lammps(
            &dir,
            &d.join("compress.in"),
            &[("decks", d.to_str().unwrap()), ("packing", "packing.data"), ("strain", "0.001"), ("K", "100000"), ("n0", "0"), ("wlen", "0"),
              ("pstyle", "gnn"), ("gnnmodel", &m), ("gnnstats", "1"), ("out", tag)],
        );
        assert!(r.ok, "{tag}: {}", r.output);
        let stats = std::fs::read_to_string(dir.join(format!("{tag}.gnnstats"))).unwrap();
        let row: Vec<f64> = stats.lines().last().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert!(row[1] > 0.0, "{tag}: contacts");
        last.push(row[4]);
    }
    assert_eq!(last[0], 1.0, "below the floor everything falls back");
    assert!(last[1] < 0.5, "without the floor the model takes most contacts: cumulative fallback {}", last[1]);
}

/// A `pair_style gnn none` given after a learned model runs the analytic models alone: its
/// forces are those of a deck that never loaded the model, bit for bit, and `compute pair gnn`
/// counts its contacts with no fallback statistics left over from the model.
#[test]
fn pair_style_gnn_none_after_a_model_runs_the_analytic_models() {
    let dir = scratch("learned_then_none");
    packing(&dir);
    let coeff = lammps_gnn::model::Model::load(model()).unwrap().meta.analytic;
    let head = "units si\ndimension 3\nboundary p p p\natom_style sphere\natom_modify map array\ncomm_modify vel yes\nread_data packing.data\n";
    let tail = format!(
        "pair_style gnn none\npair_coeff * * {coeff}\nrun 0\nwrite_dump all custom ${{out}}.dump id fx fy fz modify sort id format float %.17g\n"
    );
    let learned_first = format!(
        "{head}pair_style gnn ${{model}}\ncompute pg all pair gnn\nthermo_style custom step c_pg[1] c_pg[2] c_pg[3]\nthermo_modify format float %.17g\nrun 0\nwrite_dump all custom learned.dump id fx fy fz modify sort id format float %.17g\n{tail}"
    );
    let m = model_without_floor();
    let r = run_deck_text(&dir, &learned_first, &[("model", &m), ("out", "switched")]);
    assert!(r.ok, "{}", r.output);
    let only = format!("{head}{tail}");
    let r2 = run_deck_text(&dir, &only, &[("out", "none")]);
    assert!(r2.ok, "{}", r2.output);
    let (_, rows) = thermo(&r.output);
    assert_eq!(rows.len(), 2, "two run 0: {}", r.output);
    assert!(rows[0][1] > 0.0 && rows[0][2] < rows[0][1], "the model takes some contacts: {:?}", rows[0]);
    assert_eq!(rows[1][1], rows[0][1], "the same contacts counted");
    assert_eq!((rows[1][2], rows[1][3]), (0.0, 0.0), "no fallback statistics after pair_style gnn none: {:?}", rows[1]);
    let read = |n: &str| read_dump(&dir.join(n)).into_values().next().unwrap();
    let (learned, switched, none) = (read("learned.dump"), read("switched.dump"), read("none.dump"));
    assert_ne!(learned.col("fx"), none.col("fx"), "the learned forces differ from the analytic ones");
    for c in ["fx", "fy", "fz"] {
        assert_eq!(switched.col(c), none.col(c), "{c}: pair gnn none after a model is pair gnn none");
    }
}

/// The packing with spinning spheres, one force call (`run 0`) of `pair_style ${pstyle}` with
/// `pair_coeff * * ${coeff}`, the torques dumped to `${out}.dump`; with pair gnn, compute pair
/// gnn's contacts and fallback on the thermo line.
const SPINNING: &str = "
units si
dimension 3
boundary p p p
atom_style sphere
atom_modify map array
comm_modify vel yes
read_data packing.data
pair_style ${pstyle}
pair_coeff * * ${coeff}
variable wx atom 50*(2*random(0,1,7)-1)
variable wy atom 50*(2*random(0,1,8)-1)
variable wz atom 50*(2*random(0,1,9)-1)
set group all omega v_wx v_wy v_wz
timestep 3e-6
neighbor 0.4e-3 bin
fix 1 all nve/sphere
if \"${gnn} == 1\" then \"compute pg all pair gnn\" \"thermo_style custom step c_pg[1] c_pg[2]\"
run 0
write_dump all custom ${out}.dump id tqx tqy tqz modify sort id format float %.17g
";

#[test]
fn learned_contacts_take_the_rolling_and_twisting_torques_of_the_fallback_law() {
    // the torque that rolling sds and twisting sds add is the analytic law's on every contact:
    // pair gnn's torque with them minus without them equals pair granular's difference, learned
    // contacts included (a learned contact without them would miss its share)
    let dir = scratch("learned_rolling");
    packing(&dir);
    let m = model_without_floor();
    let law = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
    let resist = format!("{law} rolling sds 1e3 0.01 0.1 twisting sds 1e-5 1e-10 1e-5");
    let mut torques = vec![];
    for (style, gnn) in [("granular", "0"), (&format!("gnn {m}")[..], "1")] {
        for (tag, coeff) in [("plain", law), ("resist", &resist[..])] {
            let out = format!("{}_{tag}", if gnn == "1" { "gnn" } else { "granular" });
            let r = run_deck_text(&dir, SPINNING, &[("pstyle", style), ("coeff", coeff), ("gnn", gnn), ("out", &out)]);
            assert!(r.ok, "{style} {tag}: {:?}\n{}", error_line(&r.output), r.output);
            if gnn == "1" {
                let (_, rows) = thermo(&r.output);
                let (contacts, fallback) = (rows[0][1], rows[0][2]);
                assert!(contacts > 100.0 && fallback < 0.5 * contacts, "{tag}: {fallback} of {contacts} contacts fell back: the test needs learned ones");
            }
            torques.push(read_dump(&dir.join(format!("{out}.dump"))).into_values().next().unwrap());
        }
    }
    let cols = ["tqx", "tqy", "tqz"];
    let diff = |a: &Frame, b: &Frame| -> Vec<Vec<f64>> { cols.iter().map(|c| a.col(c).iter().zip(b.col(c)).map(|(x, y)| x - y).collect()).collect() };
    let (analytic, learned) = (diff(&torques[1], &torques[0]), diff(&torques[3], &torques[2]));
    let scale = analytic.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "rolling and twisting add torque");
    let worst = analytic.iter().flatten().zip(learned.iter().flatten()).map(|(a, l)| (a - l).abs()).fold(0.0, common::nan_max);
    eprintln!("rolling + twisting torque of the learned run against pair granular's: max difference {:e} of {scale:e}", worst);
    assert!(worst <= 1e-9 * scale, "the learned run's rolling and twisting torques differ from the fallback law's by {worst:e} (of {scale:e})");
}

/// The packing with a temperature per atom (300-400 K) and fix heat/flow, one force call
/// (`run 0`); the temperature and heatflow dumped.
const HEATED: &str = "
units si
dimension 3
boundary p p p
atom_style sphere
atom_modify map array
comm_modify vel yes
read_data packing.data
fix props all property/atom temperature heatflow
variable T atom 300+100*random(0,1,7)
set group all temperature v_T
pair_style ${pstyle}
pair_coeff * * ${coeff}
timestep 3e-6
neighbor 0.4e-3 bin
fix 1 all nve/sphere
fix 2 all heat/flow constant 1.0
if \"${gnn} == 1\" then \"compute pg all pair gnn\" \"thermo_style custom step c_pg[1] c_pg[2]\"
compute heat all property/atom temperature heatflow
run 0
write_dump all custom ${out}.dump id c_heat[1] c_heat[2] fx modify sort id format float %.17g
";

#[test]
fn learned_contacts_take_the_heat_flow_of_the_fallback_law() {
    // the network predicts no heat flow: every contact, learned or not, takes the analytic law's,
    // which depends on the geometry and the temperatures alone, so that the heat flows of the
    // first force call are pair granular's to the last bit while the forces are the network's
    let dir = scratch("learned_heat");
    packing(&dir);
    let m = model_without_floor();
    let law = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
    for heat in ["heat area 1e4", "heat radius 2.0"] {
        let coeff = format!("{law} {heat}");
        let mut frames = vec![];
        for (style, gnn) in [("granular", "0"), (&format!("gnn {m}")[..], "1")] {
            let out = if gnn == "1" { "gnn" } else { "granular" };
            let r = run_deck_text(&dir, HEATED, &[("pstyle", style), ("coeff", &coeff), ("gnn", gnn), ("out", out)]);
            assert!(r.ok, "{style} {heat}: {:?}\n{}", error_line(&r.output), r.output);
            if gnn == "1" {
                let (_, rows) = thermo(&r.output);
                let (contacts, fallback) = (rows[0][1], rows[0][2]);
                assert!(contacts > 100.0 && fallback < 0.5 * contacts, "{heat}: {fallback} of {contacts} contacts fell back: the test needs learned ones");
                // a heat model the training did not have is no mismatch of the learned forces
                assert!(!r.output.contains("the fallback differs from the model"), "{heat}: no fallback-mismatch warning for heat\n{}", r.output);
            }
            frames.push(read_dump(&dir.join(format!("{out}.dump"))).into_values().next().unwrap());
        }
        let (g, l) = (&frames[0], &frames[1]);
        let (qg, ql) = (g.col("c_heat[2]"), l.col("c_heat[2]"));
        assert!(qg.iter().filter(|q| **q != 0.0).count() > qg.len() / 2, "{heat}: heat flows");
        assert_eq!(qg, ql, "{heat}: the learned run's heat flows are the fallback law's");
        assert_ne!(g.col("fx"), l.col("fx"), "{heat}: the forces are the network's");
        eprintln!("{heat}: heat flows of the learned run identical to pair granular's over {} atoms", qg.len());
    }
}
