//! `pair_style gnn ... implicit yes` in LAMMPS (src/pair/implicit.rs): a uniaxial compression far
//! above the explicit time-step limit follows pair granular at a fine step, with the analytic
//! law and with a learned model; a closed periodic box keeps its momentum and loses energy; what
//! the step cannot do is refused with an `ERROR:` line.

mod common;
use common::*;
use std::path::{Path, PathBuf};

fn decks() -> PathBuf {
    root().join("lammps-inputs/uniaxial")
}

const MATERIAL: [(&str, &str); 5] = [("model", "hertz_cr"), ("E", "1e7"), ("nu", "0.3"), ("e", "0.5"), ("mu", "0.5")];

/// A relaxed packing of `n` polydisperse spheres made by the project's deck, in `dir`.
fn packing(dir: &Path, n: &str) {
    let d = decks();
    let mut vars = vec![("decks", d.to_str().unwrap()), ("n", n), ("dim", "3"), ("out", "packing")];
    vars.extend_from_slice(&MATERIAL);
    let r = run_lammps(dir, &d.join("pack.in"), &vars);
    assert!(r.ok, "packing: {:?}\n{}", error_line(&r.output), r.output);
}

/// Compresses the packing of `dir` to `strain` at 1 /s with the time step `dtfrac` T_R.
fn compress(dir: &Path, tag: &str, dtfrac: &str, strain: &str, style: &str, model: &str, args: &str) -> LammpsRun {
    let d = decks();
    let mut vars = vec![
        ("decks", d.to_str().unwrap()),
        ("packing", "packing.data"),
        ("dim", "3"),
        ("rate", "1.0"),
        ("strain", strain),
        ("K", "1000000"),
        ("n0", "0"),
        ("wlen", "0"),
        ("dtfrac", dtfrac),
        ("pstyle", style),
        ("gnnmodel", model),
        ("gnnargs", args),
        ("gnnstats", "1"),
        ("out", tag),
    ];
    vars.extend_from_slice(&MATERIAL);
    run_lammps(dir, &d.join("compress.in"), &vars)
}

/// Largest relative deviation of the axial stress of `test` from `reference` over the
/// reference's states whose stress is above 10% of its final one (test interpolated at the
/// reference strains), as `scripts/timestep_report` measures it. Columns: step time strain
/// s_axial s_lateral coordination ke.
fn stress_deviation(reference: &[Vec<f64>], test: &[Vec<f64>]) -> f64 {
    let last = reference.last().unwrap()[3];
    let interp = |e: f64| {
        let k = test.partition_point(|r| r[2] < e).clamp(1, test.len() - 1);
        let (a, b) = (&test[k - 1], &test[k]);
        a[3] + (b[3] - a[3]) * (e - a[2]) / (b[2] - a[2])
    };
    reference.iter().filter(|r| r[3] > 0.1 * last && r[2] <= test.last().unwrap()[2]).map(|r| ((interp(r[2]) - r[3]) / r[3]).abs()).fold(0.0, f64::max)
}

#[test]
fn a_compression_far_above_the_explicit_limit_follows_pair_granular() {
    let dir = scratch("implicit_compression");
    packing(&dir, "300");
    let strain = "0.01";
    let reference = compress(&dir, "ref", "0.1", strain, "granular", "none", "");
    assert!(reference.ok, "{}", reference.output);
    let reference = read_rows(&dir.join("ref.series"));
    // pair granular is unstable at 5 T_R: it loses atoms
    let explicit = compress(&dir, "explicit", "5", strain, "granular", "none", "");
    assert!(!explicit.ok && error_line(&explicit.output).is_some_and(|l| l.contains("Lost atoms")), "{}", explicit.output);
    let m0 = root().join("lammps-inputs/models/m0.gnn");
    for (tag, model, dtfrac) in [("none5", "none", "5"), ("none10", "none", "10"), ("m0_5", m0.to_str().unwrap(), "5")] {
        let r = compress(&dir, tag, dtfrac, strain, "gnn", model, "implicit yes");
        assert!(r.ok, "{tag}: {:?}\n{}", error_line(&r.output), r.output);
        // no timestep warning: the implicit step has no explicit limit
        assert!(!r.output.contains("times the stable limit"), "{}", r.output);
        let s = read_rows(&dir.join(format!("{tag}.series")));
        let last = s.last().unwrap();
        let reached: f64 = r.output.split("final strain ").nth(1).and_then(|t| t.split(',').next()).and_then(|t| t.trim().parse().ok()).unwrap_or_else(|| panic!("{}", r.output));
        // the run is a whole number of steps: within half a step's strain of the target
        let steps: f64 = r.output.split("compress: ").nth(1).and_then(|t| t.split(' ').next()).and_then(|t| t.parse().ok()).unwrap();
        assert!((reached - 0.01).abs() <= 0.51 * reached / steps, "{tag}: final strain {reached} in {steps} steps");
        let dev = stress_deviation(&reference, &s);
        eprintln!("{tag}: stress deviation {:.3}%", 100.0 * dev);
        assert!(dev <= 0.05, "{tag}: stress {:.2}% from pair granular at 0.1 T_R", 100.0 * dev);
        let z = reference.last().unwrap()[5];
        assert!((last[5] - z).abs() < 0.3, "{tag}: coordination {} against {z}", last[5]);
        // compute pair gnn: the solve's iterations and residual (default implicit_tol 0.1)
        let g = read_rows(&dir.join(format!("{tag}.gnnstats")));
        assert!(g.iter().all(|r| r[6] >= 1.0 && r[7] <= 0.1 && r[1] > 0.0), "{tag}: {g:?}");
    }
}

/// The deck of a closed periodic box of the packing in `dir`, its particles given random
/// velocities, stepped `steps` times at `dtfrac` T_R with `style`; thermo every 50 steps: step,
/// momentum (3), sum m |v|, kinetic energy.
fn closed_box(dtfrac: f64, style: &str, steps: usize) -> String {
    // T_R of the smallest sphere (as compress.in)
    let g: f64 = 1e7 / (2.0 * 1.3);
    let tr = std::f64::consts::PI * 0.4e-3 * (2500.0 / g).sqrt() / (0.1631 * 0.3 + 0.8766);
    format!(
        "units si\ndimension 3\nboundary p p p\natom_style sphere\natom_modify map array\ncomm_modify vel yes\nnewton on\nread_data packing.data\n\
         pair_style {style}\npair_coeff * * hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5\n\
         timestep {:.17e}\nneighbor 0.4e-3 bin\nneigh_modify delay 0 every 1 check yes\n\
         velocity all create 1e15 4 loop geom\nfix nve all nve/sphere\n\
         variable mvx atom mass*vx\nvariable mvy atom mass*vy\nvariable mvz atom mass*vz\nvariable am atom mass*sqrt(vx*vx+vy*vy+vz*vz)\n\
         compute p all reduce sum v_mvx v_mvy v_mvz v_am\n\
         thermo_style custom step c_p[1] c_p[2] c_p[3] c_p[4] ke\nthermo_modify format float %.17g lost error\nthermo 50\nrun {steps}\n",
        dtfrac * tr
    )
}

#[test]
fn a_closed_box_far_above_the_limit_keeps_its_momentum_and_loses_energy() {
    let dir = scratch("implicit_closed_box");
    packing(&dir, "300");
    // at 10 T_R; and the filtered damping of implicit_filter at 3 T_R (at 10 T_R this box, its
    // particles crossing 7% of a diameter per step, gains energy with the filter: README)
    for (dtfrac, tol) in [(10.0, "0.1"), (10.0, "0.3"), (3.0, "0.1 implicit_filter 3")] {
        let r = run_deck_text(&dir, &closed_box(dtfrac, &format!("gnn none implicit yes implicit_tol {tol}"), 400), &[]);
        assert!(r.ok, "tol {tol}: {}", r.output);
        let (cols, rows) = thermo(&r.output);
        assert_eq!(cols[1], "c_p[1]", "{cols:?}");
        let (first, last) = (&rows[0], rows.last().unwrap());
        for k in 1..4 {
            let drift = (last[k] - first[k]).abs();
            assert!(drift <= 1e-12 * first[4], "tol {tol}: momentum component {k}: drift {drift:e} of sum m|v| = {:e}", first[4]);
        }
        // the kinetic energy never rises above its start, and most of it is gone
        assert!(rows.iter().all(|r| r[5] <= first[5]), "tol {tol}: {rows:?}");
        assert!(last[5] < 0.1 * first[5], "tol {tol}: kinetic energy {} of {}", last[5], first[5]);
    }
    // pair granular at that step loses atoms (what the run above would do without the step)
    let r = run_deck_text(&dir, &closed_box(10.0, "granular", 400), &[]);
    assert!(!r.ok && error_line(&r.output).is_some_and(|l| l.contains("Lost atoms")), "{}", r.output);
}

#[test]
fn implicit_yes_refuses_what_it_cannot_step() {
    let dir = scratch("implicit_errors");
    packing(&dir, "100");
    let check = |r: &LammpsRun, expected: &str| {
        assert!(!r.ok, "the run should fail:\n{}", r.output);
        let line = error_line(&r.output).unwrap_or_else(|| panic!("no ERROR line in:\n{}", r.output));
        assert!(line.contains(expected), "expected `{expected}` in `{line}`");
        assert!(!r.output.contains("panicked") && !r.output.contains("Segmentation fault"), "{}", r.output);
    };
    // a model it cannot linearise, named with its type pair
    let deck = closed_box(1.0, "gnn none implicit yes", 10).replace(
        "tangential mindlin NULL 1.0 0.5\n",
        "tangential mindlin NULL 1.0 0.5 rolling sds 1e3 1e3 0.1\n",
    );
    check(&run_deck_text(&dir, &deck, &[]), "implicit yes: types 1 1 have a rolling model");
    // a bad tolerance, where it is parsed
    check(&run_deck_text(&dir, &closed_box(1.0, "gnn none implicit yes implicit_tol 0", 10), &[]), "keyword implicit_tol = 0 must be finite and > 0");
    check(&run_deck_text(&dir, &closed_box(1.0, "gnn none implicit yes implicit_filter -1", 10), &[]), "keyword implicit_filter = -1 must be finite and >= 0");
}

#[test]
fn several_ranks_and_newton_off_give_the_one_rank_run() {
    // the solve spans the contact network across ranks (LAMMPS's forward and reverse
    // communication of the unknowns, sums over the ranks): 1 and 2 ranks, newton on and off,
    // give the same run, with the solve tight enough that its round-off stays below
    // the comparison
    let dir = scratch("implicit_ranks");
    packing(&dir, "300");
    // the packing as made (at rest, not quite in equilibrium), compressed along z at 1 /s: the
    // steps relax and load it without collisions, whose chaos would amplify the runs' round-off
    // compute pair gnn reports the step's iterations once for the whole run (c_pg[16])
    // with and without implicit_filter (its own solve spans the ranks too)
    let mut ends = Vec::new();
    for filter in ["0", "3"] {
        let deck = closed_box(10.0, &format!("gnn none implicit yes implicit_tol 1e-10 implicit_filter {filter}"), 20)
            .replace("velocity all create 1e15 4 loop geom\n", "fix c all deform 1 z erate -1.0 remap x\ncompute pg all pair gnn\n")
            .replace(" ke\nthermo_modify", " ke c_pg[16]\nthermo_modify")
            .replace(
                "run 20\n",
                "dump d all custom 20 ${out}.dump id xu yu zu fx fy fz tqx tqy tqz\ndump_modify d sort id format float %.17g\nrun 20\n",
            );
        let (mut frames, mut iterations) = (Vec::new(), Vec::new());
        for (ranks, newton, tag) in [(1, "on", "r1"), (1, "off", "r1off"), (2, "on", "r2"), (2, "off", "r2off")] {
            let tag = format!("{tag}_f{filter}");
            let text = deck.replace("newton on\n", &format!("newton {newton}\n"));
            std::fs::write(dir.join(format!("in.{tag}")), &text).unwrap();
            let r = run_lammps_ranks(ranks, &dir, &dir.join(format!("in.{tag}")), &[("out", &tag)]);
            assert!(r.ok, "{tag}: {:?}\n{}", error_line(&r.output), r.output);
            let dump = read_dump(&dir.join(format!("{tag}.dump")));
            let (cols, rows) = thermo(&r.output);
            assert_eq!(cols.last().map(String::as_str), Some("c_pg[16]"), "{cols:?}");
            iterations.push((tag.clone(), rows.last().unwrap()[cols.len() - 1]));
            frames.push((tag, dump.into_iter().last().unwrap().1));
        }
        // the same solve on every rank count: its iterations within one of the one-rank run's
        // (two with the filter: one per solve)
        let base_iterations = iterations[0].1;
        let slack = if filter == "0" { 1.0 } else { 2.0 };
        assert!(base_iterations >= 10.0, "{iterations:?}");
        assert!(iterations.iter().all(|(_, k)| (k - base_iterations).abs() <= slack), "iterations {iterations:?}");
        let (_, base) = &frames[0];
        let x0 = base.col("xu");
        for (tag, f) in &frames[1..] {
            // positions after 20 steps within 1e-12 m (radii 0.4-0.6 mm); forces and torques
            // within 1e-8 of the largest (an atom near equilibrium has a net force near 0)
            let x = f.col("xu");
            let dx = x0.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(dx < 1e-12, "{tag}: positions differ by {dx:e} m");
            let largest = |fr: &Frame, c: [&str; 3]| {
                let cols: Vec<Vec<f64>> = c.iter().map(|n| fr.col(n)).collect();
                (0..cols[0].len()).map(|k| cols.iter().map(|v| v[k] * v[k]).sum::<f64>().sqrt()).fold(0.0, f64::max)
            };
            let diff = |c: [&str; 3]| {
                let (a, b): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (c.iter().map(|n| base.col(n)).collect(), c.iter().map(|n| f.col(n)).collect());
                (0..a[0].len()).map(|k| (0..3).map(|d| (a[d][k] - b[d][k]).powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max) / largest(base, c)
            };
            let (df, dt) = (diff(["fx", "fy", "fz"]), diff(["tqx", "tqy", "tqz"]));
            assert!(df < 1e-8 && dt < 1e-8, "{tag}: forces differ by {df:e}, torques by {dt:e} of the largest");
        }
        ends.push(x0);
    }
    // the filter changed the run (more than the rank counts differ)
    let moved = ends[0].iter().zip(&ends[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved > 1e-10, "the filtered run moved the atoms by {moved:e} m from the plain one");
}

#[test]
fn the_timestep_report_runs_the_implicit_step_beside_pair_granular() {
    // a small end-to-end run: pair granular at 0.1 and 0.3 T_R (and on to its first unstable
    // step), gnn none and m0 with implicit yes at 5 T_R
    let dir = scratch("implicit_timestep_report");
    let m0 = root().join("lammps-inputs/models/m0.gnn");
    let out = dir.join("report");
    let r = output_of(
        std::process::Command::new(root().join("scripts/timestep_report"))
            .args(["--n", "150", "--strain", "0.003", "--repeats", "1", "--ladder", "0.1,0.3", "--implicit", "5", "--implicit-filter", "0,3", "--implicit-models"])
            .arg(&m0)
            .arg("--out")
            .arg(&out)
            .env("LAMMPS_PLUGIN_PATH", plugin_dir()),
    );
    assert!(r.ok, "{}", r.output);
    let rep: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for name in ["gnn none implicit 5 T_R", "gnn m0 implicit 5 T_R", "gnn none implicit 5 T_R filter 3", "gnn m0 implicit 5 T_R filter 3"] {
        let s = &rep["styles"][name];
        assert_eq!(s["stable"].as_bool(), Some(true), "{name}: {s}");
        let dev = s["stress_max_rel"].as_f64().unwrap();
        assert!(dev.is_finite() && s["wall_s"].as_f64().unwrap() > 0.0, "{name}: {s}");
        assert!(s["implicit_iterations_mean"].as_f64().unwrap() >= 1.0, "{name}: {s}");
    }
    assert!(rep["styles"]["gnn m0 implicit 5 T_R"]["fallback_fraction_end"].is_number());
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("| gnn none implicit 5 T_R | 5 | yes |"));
}
