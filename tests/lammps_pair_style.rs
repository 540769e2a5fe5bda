//! What pair gnn reports and how it fits into a deck, in the real LAMMPS with a model of random
//! weights (no training: its forces are arbitrary, so some contacts take them and others fall
//! back): `compute pair/local` reports the force each contact was given (learned or fallback),
//! `compute pair gnn` gives whole-run fractions on several MPI ranks and counts a contact once
//! with `newton off`, pair gnn is a sub-style of `pair_style hybrid`, and a model file whose
//! stored analytic law is invalid is named as such (issue 21).

mod common;
use common::*;
use std::collections::HashMap;
use std::path::Path;

const ANALYTIC: &str = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";

/// 216 overlapping spheres (diameter 1.02 times the lattice spacing, displaced at random) in a
/// periodic box, with random velocities: contacts across the periodic images included.
const SCENE: &str = "
units si
dimension 3
boundary p p p
atom_style sphere
atom_modify map array
comm_modify vel yes
newton ${newton}
lattice sc 1e-3
region box block 0 6 0 6 0 6
create_box 2 box
create_atoms 1 box
set group all diameter 1.02e-3 density 2500
displace_atoms all random 4e-5 4e-5 4e-5 7 units box
variable vx atom 0.02*(2*random(0,1,4)-1)
variable vy atom 0.02*(2*random(0,1,5)-1)
variable vz atom 0.02*(2*random(0,1,6)-1)
velocity all set v_vx v_vy v_vz
timestep 1e-6
neighbor 0.1e-3 bin
fix 1 all nve/sphere
";

fn model(dir: &Path) -> String {
    random_weight_model(&dir.join("random.gnn"), ANALYTIC).to_str().unwrap().to_string()
}

/// Per-atom force (by ID) summed from the pairs of a `compute pair/local` dump: the normal force
/// (fx fy fz) plus the tangential force on i (p1 p2 p3), on i and minus it on j.
fn pair_sums(frame: &Frame) -> HashMap<i64, [f64; 3]> {
    let (i, j) = (frame.col("c_pid[1]"), frame.col("c_pid[2]"));
    let f: Vec<Vec<f64>> = ["c_pl[1]", "c_pl[2]", "c_pl[3]", "c_pl[4]", "c_pl[5]", "c_pl[6]"].iter().map(|c| frame.col(c)).collect();
    let mut sum: HashMap<i64, [f64; 3]> = HashMap::new();
    for k in 0..i.len() {
        for d in 0..3 {
            let v = f[d][k] + f[d + 3][k];
            sum.entry(i[k] as i64).or_default()[d] += v;
            sum.entry(j[k] as i64).or_default()[d] -= v;
        }
    }
    sum
}

/// Reads a local dump written by `dump local` (the same layout as a custom dump).
fn local_frames(path: &Path) -> std::collections::BTreeMap<i64, Frame> {
    let text = std::fs::read_to_string(path).unwrap().replace("ITEM: NUMBER OF ENTRIES", "ITEM: NUMBER OF ATOMS").replace("ITEM: ENTRIES", "ITEM: ATOMS");
    let p = path.with_extension("as_atoms");
    std::fs::write(&p, text).unwrap();
    read_dump(&p)
}

/// `compute pair/local` under a learned model reports the force that the force call applied to
/// each pair (the network's where trusted, the analytic fallback elsewhere; p16 says which):
/// summed over an atom's pairs it is the atom's force at every step. `pair_style gnn none` does
/// what pair granular does (the pair computed again with the velocities of the moment, which
/// after the integrator's second half-step are no longer those of the force call): there the
/// sums hold at the setup step.
#[test]
fn pair_local_reports_the_applied_forces() {
    let dir = scratch("pair_style_single");
    let m = model(&dir);
    for style in ["none", m.as_str()] {
        let deck = format!(
            "{SCENE}pair_style gnn {style}\npair_coeff * * {ANALYTIC}\n\
             compute pl all pair/local fx fy fz p1 p2 p3 p16\ncompute pid all property/local patom1 patom2\n\
             dump l all local 5 pairs.dump c_pid[1] c_pid[2] c_pl[1] c_pl[2] c_pl[3] c_pl[4] c_pl[5] c_pl[6] c_pl[7]\n\
             dump_modify l format float %.17g\n\
             dump a all custom 5 atoms.dump id fx fy fz\ndump_modify a sort id format float %.17g\nrun 10\n"
        );
        let r = run_deck_text(&dir, &deck, &[("newton", "on")]);
        assert!(r.ok, "{style}: {:?}\n{}", error_line(&r.output), r.output);
        let (pairs, atoms) = (local_frames(&dir.join("pairs.dump")), read_dump(&dir.join("atoms.dump")));
        assert_eq!(pairs.keys().collect::<Vec<_>>(), vec![&0, &5, &10]);
        for (step, frame) in &pairs {
            if style == "none" && *step != 0 {
                continue;
            }
            let sums = pair_sums(frame);
            let a = &atoms[step];
            let (ids, fx, fy, fz) = (a.col("id"), a.col("fx"), a.col("fy"), a.col("fz"));
            let fmax = fx.iter().chain(&fy).chain(&fz).fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(fmax > 0.0);
            for k in 0..ids.len() {
                let s = sums.get(&(ids[k] as i64)).copied().unwrap_or_default();
                for (d, f) in [fx[k], fy[k], fz[k]].iter().enumerate() {
                    assert!((s[d] - f).abs() <= 1e-9 * fmax, "{style} step {step} atom {}: pair/local sums to {} but the atom's force is {f}", ids[k], s[d]);
                }
            }
            let flags = frame.col("c_pl[7]");
            if style == "none" {
                assert!(flags.iter().all(|&f| f == 0.0), "gnn none: every contact analytic");
            } else {
                let learned = flags.iter().filter(|&&f| f == 1.0).count();
                assert!(learned > 0 && learned < flags.len(), "step {step}: {learned} of {} contacts learned: want a mix", flags.len());
                assert!(flags.iter().all(|&f| f == 0.0 || f == 1.0));
            }
        }
    }
}

/// `compute pair gnn` on several MPI ranks gives the fractions of the whole run (compute pair
/// sums the pair style's vector over the ranks: the fractions are made from the summed counts),
/// and counts each contact once with `newton off` (a contact with a ghost is listed by both
/// owners, across a periodic image on one rank or across two ranks): the same counts on 1 and
/// 2 ranks, newton on and off.
#[test]
fn compute_pair_gnn_counts_each_contact_once_on_any_ranks() {
    let dir = scratch("pair_style_stats");
    // tangential history is refused on several ranks: a history-free law
    let nohist = ANALYTIC.replace("mindlin NULL 1.0 0.5", "linear_nohistory 1.0 0.5");
    let m = random_weight_model(&dir.join("nohist.gnn"), &nohist).to_str().unwrap().to_string();
    let deck = format!(
        "{SCENE}pair_style gnn {m}\ncompute pg all pair gnn\n\
         thermo_style custom step c_pg[1] c_pg[2] c_pg[3] c_pg[4]\nthermo_modify format float %.17g\nthermo 5\nrun 10\n"
    );
    std::fs::write(dir.join("in.stats"), &deck).unwrap();
    let mut first = vec![];
    for (ranks, newton) in [(1, "on"), (1, "off"), (2, "on"), (2, "off")] {
        let r = run_lammps_ranks(ranks, &dir, &dir.join("in.stats"), &[("newton", newton)]);
        assert!(r.ok, "{ranks} ranks, newton {newton}: {:?}\n{}", error_line(&r.output), r.output);
        let (_, rows) = thermo(&r.output);
        assert_eq!(rows.len(), 3, "{}", r.output);
        for row in &rows {
            let (c, fb, frac, total) = (row[1], row[2], row[3], row[4]);
            assert!(c > 0.0 && fb > 0.0 && fb < c, "{ranks} ranks, newton {newton}: {fb} of {c} contacts fell back: want a mix");
            assert_eq!(frac, fb / c, "{ranks} ranks, newton {newton}: the step's fraction is fallback / contacts");
            assert!((0.0..=1.0).contains(&total), "{ranks} ranks, newton {newton}: cumulative fraction {total}");
        }
        // at the first force call the whole run is that call
        assert_eq!(rows[0][4], rows[0][3], "{ranks} ranks, newton {newton}: the cumulative fraction of the first step is its own");
        first.push(((ranks, newton), rows[0][1], rows[0][2]));
    }
    // the same contacts; the fallback may differ by a contact or two at a trust bound, which a
    // contact listed as (j, i) instead of (i, j) can cross by a round-off of the network
    for w in &first[1..] {
        assert_eq!(w.1, first[0].1, "contacts at the start: {:?} against {:?}", w, first[0]);
        assert!((w.2 - first[0].2).abs() <= 0.01 * w.1, "fallback at the start: {:?} against {:?}", w, first[0]);
    }
}

/// The work sums of `compute pair gnn` (values 14 and 15: the blended and the learned forces'
/// work relative to the analytic law) are summed in a run with a `compute pair`, and left out of
/// a run without one (the plugin tells the library at init): the forces are the same either way.
#[test]
fn the_work_sums_are_computed_for_a_compute_pair_and_change_no_force() {
    let dir = scratch("pair_style_work");
    let m = random_weight_model(&dir.join("work.gnn"), ANALYTIC).to_str().unwrap().to_string();
    let tail = "thermo_modify format float %.17g\nthermo 5\nrun 10\nwrite_dump all custom ${out}.dump id fx fy fz tqx tqy tqz modify sort id format float %.17g\n";
    let with = format!("{SCENE}pair_style gnn {m}\ncompute pg all pair gnn\nthermo_style custom step c_pg[1] c_pg[2] c_pg[14] c_pg[15]\n{tail}");
    let without = format!("{SCENE}pair_style gnn {m}\nthermo_style custom step pe\n{tail}");
    let mut dumps = vec![];
    for (name, deck) in [("with", &with), ("without", &without)] {
        let r = run_deck_text(&dir, deck, &[("newton", "on"), ("out", name)]);
        assert!(r.ok, "{name}: {:?}\n{}", error_line(&r.output), r.output);
        if name == "with" {
            let (_, rows) = thermo(&r.output);
            let last = rows.last().expect("thermo rows");
            assert!(last[1] > last[2], "some contacts take learned forces: {last:?}");
            assert!(last[4].is_finite() && last[4] != 0.0, "the learned forces' work is summed with a compute pair: {last:?}");
        }
        dumps.push(read_dump(&dir.join(format!("{name}.dump"))));
    }
    let rows = |d: &std::collections::BTreeMap<i64, common::Frame>| d.values().map(|f| f.rows.clone()).collect::<Vec<_>>();
    assert_eq!(rows(&dumps[0]), rows(&dumps[1]), "the same forces and torques with and without the work sums");
}

/// `pair_style hybrid granular gnn none` with pair gnn on type pair 2 2 runs (pair gnn's table
/// leaves the pairs of the other sub-style without a model instead of refusing them as
/// unmixable), and gives the forces of pair granular on every pair.
#[test]
fn pair_gnn_is_a_sub_style_of_hybrid() {
    let dir = scratch("pair_style_hybrid");
    let two = SCENE.replace("fix 1 all nve/sphere", "set type 1 type/fraction 2 0.5 9\nfix 1 all nve/sphere");
    let tail = "run 10\nwrite_dump all custom ${out}.dump id fx fy fz modify sort id format float %.17g\n";
    let granular = format!("{two}pair_style granular\npair_coeff * * {ANALYTIC}\n{tail}");
    let hybrid = format!(
        "{two}pair_style hybrid granular gnn none\npair_coeff 1 1 granular {ANALYTIC}\npair_coeff 1 2 granular {ANALYTIC}\n\
         pair_coeff 2 2 gnn {ANALYTIC}\n{tail}"
    );
    let mut f = vec![];
    for (name, deck) in [("granular", &granular), ("hybrid", &hybrid)] {
        let r = run_deck_text(&dir, deck, &[("newton", "on"), ("out", name)]);
        assert!(r.ok, "{name}: {:?}\n{}", error_line(&r.output), r.output);
        f.push(read_dump(&dir.join(format!("{name}.dump"))).into_values().next().unwrap());
    }
    let fmax = ["fx", "fy", "fz"].iter().flat_map(|c| f[0].col(c)).fold(0.0f64, |m, v| m.max(v.abs()));
    for c in ["fx", "fy", "fz"] {
        for (a, b) in f[0].col(c).iter().zip(f[1].col(c)) {
            assert!((a - b).abs() <= 1e-12 * fmax, "{c}: pair granular {a}, hybrid granular + gnn none {b}");
        }
    }
}

/// A model file whose stored analytic law (the default fallback) is invalid is named as the
/// culprit: the deck has no pair_coeff, so the error is not a pair_coeff error (the law is
/// checked when the model is loaded, `PairStyle::load_model`, before the plugin hands it to
/// pair_coeff).
#[test]
fn an_invalid_stored_law_is_the_model_files() {
    let dir = scratch("pair_style_bad_law");
    let bad = ANALYTIC.replace("1e7 0.5 0.3", "1e7 0.5 0.7");
    let m = random_weight_model(&dir.join("bad_law.gnn"), &bad).to_str().unwrap().to_string();
    let r = run_deck_text(&dir, &format!("{SCENE}pair_style gnn {m}\nrun 0\n"), &[("newton", "on")]);
    assert!(!r.ok);
    let e = error_line(&r.output).unwrap();
    assert!(!e.contains("pair_coeff"), "{e}");
    assert!(e.starts_with(&format!("ERROR: Pair gnn model: {m}: the model's analytic model '{bad}' is not valid")), "{e}");
    assert!(e.contains("Poisson's ratio nu = 0.7"), "{e}");
}

/// pair granular's optional global cutoff, `pair_style granular 1.5e-3`, is taken by pair gnn in
/// the same place (`pair_style gnn none 1.5e-3`): the same neighbour cutoff, the same forces
/// (issue 19).
#[test]
fn a_global_cutoff_after_the_model_is_pair_granulars() {
    let dir = scratch("pair_style_cutoff");
    let tail = "run 10\nwrite_dump all custom ${out}.dump id fx fy fz modify sort id format float %.17g\n";
    let mut f = vec![];
    let mut cut = vec![];
    for (name, style) in [("granular", "granular 1.5e-3"), ("gnn", "gnn none 1.5e-3")] {
        let deck = format!("{SCENE}pair_style {style}\npair_coeff * * {ANALYTIC}\n{tail}");
        let r = run_deck_text(&dir, &deck, &[("newton", "on"), ("out", name)]);
        assert!(r.ok, "{name}: {:?}\n{}", error_line(&r.output), r.output);
        let line = r.output.lines().find(|l| l.contains("master list distance cutoff")).unwrap_or_else(|| panic!("{}", r.output)).to_string();
        cut.push(line);
        f.push(read_dump(&dir.join(format!("{name}.dump"))).into_values().next().unwrap());
    }
    assert_eq!(cut[0], cut[1]);
    assert!(cut[0].contains("0.0016"), "cutoff 1.5e-3 plus the skin 0.1e-3: {}", cut[0]);
    for c in ["fx", "fy", "fz"] {
        assert_eq!(f[0].col(c), f[1].col(c), "{c}: bit for bit");
    }
    // a bad number in that place is still a keyword error naming it
    let r = run_deck_text(&dir, &format!("{SCENE}pair_style gnn none -1\npair_coeff * * {ANALYTIC}\nrun 0\n"), &[("newton", "on"), ("out", "bad")]);
    assert!(!r.ok);
    let e = error_line(&r.output).unwrap();
    assert!(e.contains("cutoff") && e.contains("-1"), "{e}");
}

/// A random-weight per-contact model (f64, H 8) with ANALYTIC as its law, trained ranges E 1e7,
/// nu 0.3, e 0.5 and mu 0.5, written to `dir`/ranged.gnn.
fn ranged_model(dir: &std::path::Path) -> std::path::PathBuf {
    use lammps_gnn::model::network::Architecture;
    let arch = Architecture { latent: 8, depth: 2, message_passing: 0, edge_in: 6, node_in: 2, out: 3 };
    let mut parts = random_weight_parts(arch, "f64", ANALYTIC);
    parts.meta.trained_ranges = [("E", [1e7, 1e7]), ("nu", [0.3, 0.3]), ("e", [0.5, 0.5]), ("mu", [0.5, 0.5])].iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let m = dir.join("ranged.gnn");
    lammps_gnn::model::file::save_model(&m, &parts).unwrap();
    m
}

/// A deck whose coefficients lie outside the ranges the model was trained on (the network does
/// not take e, mu or nu as inputs) is told so at init, naming the type pairs, coefficients and
/// ranges, and those pairs never take a learned force: with every pair outside, the forces are
/// pair granular's bit for bit; inside, some contacts take learned forces (issue 18).
#[test]
fn coefficients_outside_the_trained_ranges_are_named_and_fall_back() {
    let dir = scratch("pair_style_ranges");
    let m = ranged_model(&dir);
    let tail = "compute pg all pair gnn\nthermo_style custom step c_pg[1] c_pg[2]\nthermo_modify format float %.17g\nthermo 5\nrun 10\n\
                write_dump all custom ${out}.dump id fx fy fz modify sort id format float %.17g\n";
    let e09 = ANALYTIC.replace("1e7 0.5 0.3", "1e7 0.9 0.3");
    let run = |name: &str, style: &str, coeff: &str| {
        let deck = format!("{SCENE}pair_style {style}\npair_coeff * * {coeff}\n{}", if style == "granular" { tail.replace("compute pg all pair gnn\n", "").replace("c_pg[1] c_pg[2]", "pe") } else { tail.to_string() });
        let r = run_deck_text(&dir, &deck, &[("newton", "on"), ("out", name)]);
        assert!(r.ok, "{name}: {:?}\n{}", error_line(&r.output), r.output);
        r
    };
    let inside = run("inside", &format!("gnn {}", m.display()), ANALYTIC);
    assert!(!inside.output.contains("outside the ranges"), "{}", inside.output);
    let (_, rows) = thermo(&inside.output);
    assert!(rows.iter().any(|r| r[2] < r[1]), "inside the ranges some contacts take learned forces: {rows:?}");
    let outside = run("outside", &format!("gnn {}", m.display()), &e09);
    let w = outside.output.lines().find(|l| l.contains("outside the ranges")).unwrap_or_else(|| panic!("no warning:\n{}", outside.output)).to_string();
    assert!(w.starts_with("WARNING: Pair gnn:") && w.contains("1-1: e = 0.9 (trained 0.5 to 0.5)") && w.contains("fall back"), "{w}");
    let (_, rows) = thermo(&outside.output);
    assert!(!rows.is_empty() && rows.iter().all(|r| r[2] == r[1] && r[1] > 0.0), "every contact falls back: {rows:?}");
    run("granular", "granular", &e09);
    let (a, b) = (read_dump(&dir.join("outside.dump")).into_values().next().unwrap(), read_dump(&dir.join("granular.dump")).into_values().next().unwrap());
    for c in ["fx", "fy", "fz"] {
        assert_eq!(a.col(c), b.col(c), "{c}: pair gnn with every pair outside the ranges is pair granular");
    }
}

/// A deck's coefficients survive a change of pair style to a model (`pair_style gnn none`, its
/// pair_coeff, a run, then `pair_style gnn MODEL` without pair_coeff: as LAMMPS keeps the
/// coefficients of a re-specified pair style), so that the model's range check sees the deck's e,
/// names it and falls back; only the type pairs no pair_coeff gave take the model file's law, and
/// a model given again after a model without pair_coeff takes its own file's law.
#[test]
fn a_decks_coefficients_stay_when_a_model_follows_pair_gnn_none() {
    let dir = scratch("pair_style_coefficients_stay");
    let m = ranged_model(&dir);
    let e09 = ANALYTIC.replace("1e7 0.5 0.3", "1e7 0.9 0.3");
    let tail = "compute pg all pair gnn\nthermo_style custom step c_pg[1] c_pg[2]\nthermo 5\nrun 10\n";
    let deck = format!("{SCENE}pair_style gnn none\npair_coeff * * {e09}\nrun 0\npair_style gnn {}\n{tail}", m.display());
    let r = run_deck_text(&dir, &deck, &[("newton", "on"), ("out", "kept")]);
    assert!(r.ok, "{:?}\n{}", error_line(&r.output), r.output);
    assert!(r.output.contains("pair gnn: 3 of 3 type pairs keep the coefficients of their pair_coeff; the other types"), "{}", r.output);
    let w = r.output.lines().find(|l| l.contains("outside the ranges")).unwrap_or_else(|| panic!("the deck's e = 0.9 was replaced:\n{}", r.output)).to_string();
    assert!(w.contains("1-1: e = 0.9 (trained 0.5 to 0.5)"), "{w}");
    // the rows of the learned run (step, contacts, fallback; the run 0 before has other columns)
    let (_, rows) = thermo(&r.output);
    let rows: Vec<_> = rows.into_iter().filter(|r| r.len() == 3).collect();
    assert!(rows.len() == 3 && rows.iter().all(|r| r[2] == r[1] && r[1] > 0.0), "every contact falls back: {rows:?}");
    // per-type coefficients with the cross pair left to mixing: after the model, and after a
    // restart of that run, the cross pair is mixed as pair gnn none mixes it (geometric e 0.6),
    // not the model file's law
    let e04 = ANALYTIC.replace("1e7 0.5 0.3", "1e7 0.4 0.3");
    let coeffs = format!("pair_coeff 1 1 {e09}\npair_coeff 2 2 {e04}\n");
    let cross = |out: &str| out.lines().filter(|l| l.starts_with("pair gnn: types 1 2:")).last().unwrap_or_else(|| panic!("{out}")).to_string();
    let none = run_deck_text(&dir, &format!("{SCENE}pair_style gnn none\n{coeffs}run 0\n"), &[("newton", "on"), ("out", "none")]);
    assert!(none.ok, "{}", none.output);
    let mixed = cross(&none.output);
    assert!(mixed.contains(" 0.6 ") || mixed.contains(" 0.6000"), "{mixed}");
    let deck = format!("{SCENE}pair_style gnn none\n{coeffs}run 0\npair_style gnn {}\nrun 0\nwrite_restart mixed.restart\n", m.display());
    let r = run_deck_text(&dir, &deck, &[("newton", "on"), ("out", "mixed")]);
    assert!(r.ok, "{:?}\n{}", error_line(&r.output), r.output);
    assert_eq!(cross(&r.output), mixed, "the cross pair after the model");
    let again = "read_restart mixed.restart\ncomm_modify vel yes\nneighbor 0.1e-3 bin\ntimestep 1e-6\nfix 1 all nve/sphere\nrun 0\n";
    let r = run_deck_text(&dir, again, &[("newton", "on"), ("out", "restarted")]);
    assert!(r.ok, "{:?}\n{}", error_line(&r.output), r.output);
    assert_eq!(cross(&r.output), mixed, "the cross pair after the restart");
    // a model after a model, no pair_coeff in between: the second model's file law, no warning
    let deck = format!("{SCENE}pair_style gnn {m}\nrun 0\npair_style gnn {m}\n{tail}", m = m.display());
    let r = run_deck_text(&dir, &deck, &[("newton", "on"), ("out", "again")]);
    assert!(r.ok, "{:?}\n{}", error_line(&r.output), r.output);
    assert_eq!(r.output.matches("fallback from the model file").count(), 2, "{}", r.output);
    assert!(!r.output.contains("keep the coefficients") && !r.output.contains("outside the ranges"), "{}", r.output);
}

/// A model that takes the restitution coefficient as an input (`select.material_inputs`) gives a
/// deck's e to the network: two restitution coefficients inside its trained range give different
/// learned forces, with no warning, and a damping law without e (mass_velocity) is named at init
/// and falls back: pair granular's forces bit for bit (issue 18).
#[test]
fn a_model_with_e_as_an_input_takes_the_decks_e_and_refuses_a_law_without_one() {
    use lammps_gnn::model::features::{MaterialInput, EDGE_FEATURES_FRICTION};
    use lammps_gnn::model::network::Architecture;
    let dir = scratch("pair_style_material_inputs");
    let arch = Architecture { latent: 8, depth: 2, message_passing: 0, edge_in: 7, node_in: 2, out: 3 };
    let mut parts = random_weight_parts(arch, "f64", ANALYTIC);
    parts.meta.material_inputs = vec![MaterialInput::Restitution];
    parts.meta.edge_features = EDGE_FEATURES_FRICTION.iter().chain(&["restitution_damping_ratio"]).map(|s| s.to_string()).collect();
    parts.meta.trained_ranges = [("nu", [0.3, 0.3]), ("e", [0.2, 0.95]), ("mu", [0.5, 0.5])].iter().map(|(k, v)| (k.to_string(), *v)).collect();
    // the seventh column, the damping ratio of e (0.016 to 0.46 for e in [0.2, 0.95])
    parts.edge_norm.mean = ndarray::Array1::from_iter((0..7).map(|k| if k == 6 { 0.2 } else { 0.0 }));
    parts.edge_norm.std = ndarray::Array1::from_iter((0..7).map(|k| if k == 6 { 0.1 } else { 0.01 }));
    parts.envelope.min = ndarray::Array1::from_iter((0..7).map(|k| if k == 6 { 0.0 } else { -1.0 }));
    parts.envelope.max = ndarray::Array1::from_elem(7, 1.0);
    let m = dir.join("restitution.gnn");
    lammps_gnn::model::file::save_model(&m, &parts).unwrap();
    let tail = "compute pg all pair gnn\nthermo_style custom step c_pg[1] c_pg[2]\nthermo_modify format float %.17g\nthermo 5\nrun ${steps}\n\
                write_dump all custom ${out}.dump id fx fy fz modify sort id format float %.17g\n";
    let run_with = |name: &str, style: &str, coeff: &str, pre: &str, steps: &str, newton: &str| {
        let deck = format!("{SCENE}{pre}pair_style {style}\npair_coeff * * {coeff}\n{}", if style == "granular" { tail.replace("compute pg all pair gnn\n", "").replace("c_pg[1] c_pg[2]", "pe") } else { tail.to_string() });
        let r = run_deck_text(&dir, &deck, &[("newton", newton), ("out", name), ("steps", steps)]);
        assert!(r.ok, "{name}: {:?}\n{}", error_line(&r.output), r.output);
        r
    };
    let run = |name: &str, style: &str, coeff: &str| run_with(name, style, coeff, "", "10", "on");
    let style = format!("gnn {}", m.display());
    // at rest (no relative velocity, no history yet) the analytic forces do not depend on e:
    // the learned ones differ only through the input. Both walks of the learned loop: the
    // lane walk (newton on) and the contact-by-contact one (newton off on one rank, where the
    // second listing of a contact across the boundary takes the first's force)
    let rest = "velocity all set 0 0 0 units box\n";
    for (walk, newton) in [("lanes", "on"), ("contacts", "off")] {
        let (e3, e7) = (ANALYTIC.replace("1e7 0.5 0.3", "1e7 0.3 0.3"), ANALYTIC.replace("1e7 0.5 0.3", "1e7 0.7 0.3"));
        let dumps: Vec<_> = [("e03", &e3), ("e07", &e7)]
            .iter()
            .map(|(e, coeff)| {
                let name = format!("{e}_{walk}");
                let r = run_with(&name, &style, coeff, rest, "0", newton);
                assert!(!r.output.contains("outside the ranges") && !r.output.contains("as an input"), "{name}: {}", r.output);
                let (_, rows) = thermo(&r.output);
                assert!(rows.iter().any(|r| r[2] < r[1]), "{name}: some contacts take learned forces: {rows:?}");
                run_with(&format!("{name}_granular"), "granular", coeff, rest, "0", newton);
                let d = |n: &str| read_dump(&dir.join(format!("{n}.dump"))).into_values().next().unwrap();
                (d(&name), d(&format!("{name}_granular")))
            })
            .collect();
        assert_ne!(dumps[0].0.col("fx"), dumps[1].0.col("fx"), "{walk}: the network takes the deck's e: e = 0.3 and 0.7 give other learned forces");
        assert_eq!(dumps[0].1.col("fx"), dumps[1].1.col("fx"), "{walk}: at rest pair granular's forces do not depend on e");
    }
    let mv = ANALYTIC.replace("damping coeff_restitution", "damping mass_velocity");
    assert_ne!(mv, ANALYTIC);
    let r = run("mass_velocity", &style, &mv);
    let w = r.output.lines().find(|l| l.contains("as an input")).unwrap_or_else(|| panic!("no warning:\n{}", r.output)).to_string();
    assert!(w.starts_with("WARNING: Pair gnn:") && w.contains("1-1: the model takes e as an input, and damping mass_velocity has no restitution coefficient") && w.contains("fall back"), "{w}");
    run("granular_mv", "granular", &mv);
    let (a, b) = (read_dump(&dir.join("mass_velocity.dump")).into_values().next().unwrap(), read_dump(&dir.join("granular_mv.dump")).into_values().next().unwrap());
    for c in ["fx", "fy", "fz"] {
        assert_eq!(a.col(c), b.col(c), "{c}: a pair without e under a model that takes it is pair granular");
    }
}

/// A learned model trained without cohesion never gives a JKR pair a learned force: in the
/// cohesive pull-apart (contacts stretched beyond touching, tensile, broken) every contact falls
/// back to the analytic law, init says why, and the forces are pair granular's to the last bit.
#[test]
fn jkr_pairs_under_a_model_trained_without_cohesion_fall_back_to_pair_granular() {
    let deck = root().join("lammps-inputs/parity/in.jkr_pullapart");
    let mut dumps = vec![];
    for name in ["granular", "gnn"] {
        let dir = scratch(&format!("pair_style_jkr_{name}"));
        let style = if name == "gnn" { format!("gnn {}", model(&dir)) } else { "granular".into() };
        // the cross pair set explicitly: the model file's fallback sets every pair, so a mixed
        // one would stay hertz/material
        let c12 = "jkr 1.5e7 0.55 0.28 1.5 tangential mindlin NULL 1.0 0.45";
        let r = run_lammps(&dir, &deck, &[("style", &style), ("out", "run"), ("set12", "1"), ("c12", c12)]);
        assert!(r.ok, "{name}: {}", r.output);
        if name == "gnn" {
            assert!(r.output.contains("1-2: jkr cohesion gamma = 1.5 (trained without cohesion)"), "init names the cohesive pairs: {}", r.output);
            assert!(r.output.contains("WARNING: Pair gnn: 100.0% of"), "every contact fell back: {}", r.output);
        }
        dumps.push(read_dump(&dir.join("run.dump")));
    }
    assert_eq!(dumps[0].len(), dumps[1].len());
    for (step, a) in &dumps[0] {
        let b = &dumps[1][step];
        for c in ["fx", "fy", "fz", "tqx", "tqy", "tqz", "x"] {
            assert_eq!(a.col(c), b.col(c), "step {step}: {c}");
        }
    }
}

/// The shipped `m0_coverage` takes the deck's e and nu (issue 18): at two Poisson ratios inside
/// its trained range (0.2 to 0.45) it gives learned forces, with no range warning, within 1%
/// (RMS) of pair granular's at each on this dense, agitated scene (its torques are 3-6% off
/// here; `tests/material_inputs.rs` shows on a sheared contact that the network's tangential
/// force follows the deck's nu); at nu = 0.1, outside the range, init names the type pair, the
/// coefficient and the range, and the forces and torques are pair granular's bit for bit.
#[test]
fn the_shipped_coverage_model_takes_the_decks_nu_and_falls_back_outside_its_range() {
    let dir = scratch("pair_style_coverage_nu");
    let model = root().join("lammps-inputs/models/m0_coverage.gnn");
    // five steps from the scene's random velocities: the contacts' tangential histories grow
    let tail = "compute pg all pair gnn\nthermo_style custom step c_pg[1] c_pg[2]\nthermo 1\nrun 5\n\
                write_dump all custom ${out}.dump id fx fy fz tqx tqy tqz modify sort id format float %.17g\n";
    let run = |name: &str, style: &str, nu: &str| {
        let coeff = ANALYTIC.replace("1e7 0.5 0.3", &format!("1e7 0.5 {nu}"));
        let t = if style == "granular" { tail.replace("compute pg all pair gnn\n", "").replace("c_pg[1] c_pg[2]", "pe") } else { tail.to_string() };
        let deck = format!("{SCENE}pair_style {style}\npair_coeff * * {coeff}\n{t}");
        let r = run_deck_text(&dir, &deck, &[("newton", "on"), ("out", name)]);
        assert!(r.ok, "{name}: {:?}\n{}", error_line(&r.output), r.output);
        let f = read_dump(&dir.join(format!("{name}.dump"))).into_values().next().unwrap();
        let col = |cs: [&str; 3]| -> Vec<f64> { cs.iter().flat_map(|c| f.col(c)).collect() };
        (r, col(["fx", "fy", "fz"]), col(["tqx", "tqy", "tqz"]))
    };
    let style = format!("gnn {}", model.display());
    let rms = |a: &[f64]| (a.iter().map(|x| x * x).sum::<f64>() / a.len() as f64).sqrt();
    let rel = |a: &[f64], b: &[f64]| rms(&a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<_>>()) / rms(b);
    for nu in ["0.25", "0.4"] {
        let (_, gf, gt) = run(&format!("granular_{nu}"), "granular", nu);
        let (r, nf, nt) = run(&format!("gnn_{nu}"), &style, nu);
        assert!(!r.output.contains("outside the ranges") && !r.output.contains("as an input"), "nu {nu}: {}", r.output);
        let (_, rows) = thermo(&r.output);
        assert!(!rows.is_empty() && rows.iter().all(|r| r[2] < 0.5 * r[1]), "nu {nu}: most contacts take learned forces: {rows:?}");
        assert!(nf != gf, "nu {nu}: learned forces, not the fallback's");
        let ef = rel(&nf, &gf);
        assert!(ef < 0.01, "nu {nu}: learned forces {ef:.3e} (RMS) off pair granular's");
        assert!(nt != gt, "nu {nu}: learned torques");
    }
    let (r, nf, nt) = run("gnn_0.1", &style, "0.1");
    let w = r.output.lines().find(|l| l.contains("outside the ranges")).unwrap_or_else(|| panic!("no warning:\n{}", r.output)).to_string();
    assert!(w.starts_with("WARNING: Pair gnn:") && w.contains("1-1: nu = 0.1 (trained 0.2 to 0.45)") && w.contains("fall back"), "{w}");
    let (_, gf, gt) = run("granular_0.1", "granular", "0.1");
    assert!(nf == gf && nt == gt, "a pair outside the trained nu is pair granular bit for bit");
}
