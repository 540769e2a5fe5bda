//! `pair_style gnn ... implicit yes` in LAMMPS (src/pair/implicit.rs): a uniaxial compression far
//! above the explicit time-step limit follows pair granular at a fine step, with the analytic
//! law and with a learned model; a closed periodic box keeps its momentum and loses energy; what
//! the step cannot do is refused with an `ERROR:` line; 1 and 2 ranks give the same run; and a
//! Rust rollout of a learned model with the step (the library's pair style under the velocity
//! Verlet of fix nve/sphere) is the LAMMPS run of it to round-off.

mod common;
use common::*;
use lammps_gnn::pair::timestep::rayleigh_time;
use std::path::{Path, PathBuf};

fn decks() -> PathBuf {
    root().join("lammps-inputs/uniaxial")
}

/// The decks' contact law (compress.in's hertz_cr with its material).
const HERTZ_MINDLIN: &str = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";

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
    reference.iter().filter(|r| r[3] > 0.1 * last && r[2] <= test.last().unwrap()[2]).map(|r| ((interp(r[2]) - r[3]) / r[3]).abs()).fold(0.0, common::nan_max)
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
    // and gnn none with the filtered damping of implicit_filter
    for (tag, model, dtfrac, args) in [
        ("none5", "none", "5", "implicit yes"),
        ("none10", "none", "10", "implicit yes"),
        ("m0_5", m0.to_str().unwrap(), "5", "implicit yes"),
        ("none5_filter10", "none", "5", "implicit yes implicit_filter 10"),
        ("none10_filter20", "none", "10", "implicit yes implicit_filter 20"),
    ] {
        let r = compress(&dir, tag, dtfrac, strain, "gnn", model, args);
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
        assert!(!g.is_empty() && g.iter().all(|r| r[6] >= 1.0 && r[7] <= 0.1 && r[1] > 0.0), "{tag}: {g:?}");
    }
}

/// The deck of a closed periodic box of the packing in `dir`, its particles given random
/// velocities, stepped `steps` times at `dtfrac` T_R with `style`; thermo every 50 steps: step,
/// momentum (3), sum m |v|, kinetic energy.
fn closed_box(dtfrac: f64, style: &str, steps: usize) -> String {
    // T_R of the smallest sphere (as compress.in)
    let tr = rayleigh_time(0.4e-3, 2500.0, 1e7, 0.3);
    format!(
        "units si\ndimension 3\nboundary p p p\natom_style sphere\natom_modify map array\ncomm_modify vel yes\nnewton on\nread_data packing.data\n\
         pair_style {style}\npair_coeff * * {HERTZ_MINDLIN}\n\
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
    // at 10 T_R at the default tolerance and a tighter one; and the filtered damping of
    // implicit_filter at 3 T_R (at 10 T_R this box, its particles crossing 7% of a diameter per
    // step, gains energy with the filter, and with tolerances of 0.2 and above: README)
    for (dtfrac, tol) in [(10.0, "0.1"), (10.0, "0.05"), (3.0, "0.1 implicit_filter 3"), (10.0, "0.1 implicit_filter 3")] {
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
    check(&run_deck_text(&dir, &closed_box(1.0, "gnn none implicit yes implicit_iter 2.5", 10), &[]), "keyword implicit_iter = 2.5 must be a whole number >= 1");
    check(&run_deck_text(&dir, &closed_box(1.0, "gnn none implicit yes implicit_friction -0.1", 10), &[]), "keyword implicit_friction = -0.1 must be finite and >= 0");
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
            let dx = x0.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, common::nan_max);
            assert!(dx < 1e-12, "{tag}: positions differ by {dx:e} m");
            let largest = |fr: &Frame, c: [&str; 3]| {
                let cols: Vec<Vec<f64>> = c.iter().map(|n| fr.col(n)).collect();
                (0..cols[0].len()).map(|k| cols.iter().map(|v| v[k] * v[k]).sum::<f64>().sqrt()).fold(0.0, common::nan_max)
            };
            let diff = |c: [&str; 3]| {
                let (a, b): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (c.iter().map(|n| base.col(n)).collect(), c.iter().map(|n| f.col(n)).collect());
                (0..a[0].len()).map(|k| (0..3).map(|d| (a[d][k] - b[d][k]).powi(2)).sum::<f64>().sqrt()).fold(0.0, common::nan_max) / largest(base, c)
            };
            let (df, dt) = (diff(["fx", "fy", "fz"]), diff(["tqx", "tqy", "tqz"]));
            assert!(df < 1e-8 && dt < 1e-8, "{tag}: forces differ by {df:e}, torques by {dt:e} of the largest");
        }
        ends.push(x0);
    }
    // the filter changed the run (more than the rank counts differ)
    let moved = ends[0].iter().zip(&ends[1]).map(|(a, b)| (a - b).abs()).fold(0.0, common::nan_max);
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
    // each style records the pair_style keywords it ran with
    let args = |name: &str| rep["styles"][name]["pair_style_args"].as_str().unwrap_or_default().to_string();
    assert!(args("gnn none implicit 5 T_R filter 3").contains("implicit_filter 3.0"), "{}", args("gnn none implicit 5 T_R filter 3"));
    assert!(args("gnn none implicit 5 T_R").contains("implicit_filter 0.0"), "{}", args("gnn none implicit 5 T_R"));
    assert!(args("gnn none implicit 5 T_R").contains("implicit_friction 0.03"), "{}", args("gnn none implicit 5 T_R"));
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("| gnn none implicit 5 T_R | 5 | yes |"));
    // every gnn style is judged against issue 17's bars from its own figures
    let mut meeting = Vec::new();
    for (name, s) in rep["styles"].as_object().unwrap().iter().filter(|(n, _)| n.starts_with("gnn")) {
        let (b, fig) = (&s["bars"], |k: &str| s[k].as_f64().unwrap());
        assert_eq!(b["stress"].as_bool(), Some(fig("stress_max_rel") <= 0.05), "{name}: {s}");
        assert_eq!(b["positions"].as_bool(), Some(fig("position_mean_diam") < 0.1), "{name}: {s}");
        assert_eq!(b["speedup_0.1"].as_bool(), Some(fig("speedup_vs_granular_0.1") >= 10.0), "{name}: {s}");
        assert_eq!(b["speedup_largest"].as_bool(), Some(fig("speedup_vs_largest_granular_within_5pct") >= 3.0), "{name}: {s}");
        let all = ["stable", "stress", "positions", "speedup_0.1", "speedup_largest"].iter().all(|k| b[*k].as_bool() == Some(true));
        assert_eq!(b["all"].as_bool(), Some(all), "{name}: {s}");
        if all {
            meeting.push(name.clone());
        }
    }
    let listed: Vec<String> = rep["meeting_every_bar"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    assert_eq!(listed, meeting);
    assert!(rep["styles"]["granular 0.3 T_R"].get("bars").is_none(), "pair granular is not judged");
}

/// Steps a cluster with the library's own pair style (`PairStyle::compute`, the code the plugin
/// calls) under velocity Verlet as fix nve/sphere applies it, from the step-0 frame of `dump`
/// (radius, mass, x, v, omega), for `steps` steps; the neighbour list holds every pair within
/// the sum of the radii plus `skin`, each touching pair oriented as in LAMMPS's list (`pairs`:
/// its i and j IDs). Returns the positions and forces after each step.
fn rust_rollout(style: &mut lammps_gnn::pair::style::PairStyle, start: &Frame, pairs: &[(usize, usize)], dt: f64, skin: f64, steps: usize) -> Vec<(Vec<[f64; 3]>, Vec<[f64; 3]>)> {
    use lammps_gnn::pair::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings};
    let vec3 = |names: [&str; 3]| -> Vec<[f64; 3]> {
        let c: Vec<Vec<f64>> = names.iter().map(|n| start.col(n)).collect();
        (0..c[0].len()).map(|k| [c[0][k], c[1][k], c[2][k]]).collect()
    };
    let (mut x, mut v, mut omega) = (vec3(["x", "y", "z"]), vec3(["vx", "vy", "vz"]), vec3(["omegax", "omegay", "omegaz"]));
    let (radius, rmass) = (start.col("radius"), start.col("mass"));
    let n = x.len();
    assert_eq!(start.col("id"), (1..=n).map(|i| i as f64).collect::<Vec<_>>(), "the dump is sorted by ID");
    // the list: LAMMPS's orientation for the touching pairs, i < j for the others
    let mut neigh: Vec<Vec<i32>> = vec![Vec::new(); n];
    let oriented: std::collections::HashSet<(usize, usize)> = pairs.iter().copied().collect();
    for i in 0..n {
        for j in i + 1..n {
            let d2: f64 = (0..3).map(|k| (x[i][k] - x[j][k]).powi(2)).sum();
            let reach = radius[i] + radius[j] + skin;
            if d2 < reach * reach {
                if oriented.contains(&(j, i)) { neigh[j].push(i as i32) } else { neigh[i].push(j as i32) }
            }
        }
    }
    let ilist: Vec<i32> = (0..n as i32).collect();
    let numneigh: Vec<i32> = neigh.iter().map(|l| l.len() as i32).collect();
    let firstneigh: Vec<*const i32> = neigh.iter().map(|l| l.as_ptr()).collect();
    let (type_, tag, mask) = (vec![1; n], (1..=n as i32).collect::<Vec<_>>(), vec![1; n]);
    let mut force = |x: &[[f64; 3]], v: &[[f64; 3]], omega: &[[f64; 3]], setup: bool| {
        let atoms = AtomArrays { nlocal: n, x, v, omega, radius: &radius, rmass: &rmass, type_: &type_, tag: &tag, mask: &mask, freeze_groupbit: 0, mass_rigid: None, temperature: None };
        let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
        let step = StepSettings { dt, history_update: !setup, newton_pair: true, special_lj: [1.0; 4], vflag_global: true, vflag_atom: false };
        let (mut f, mut t, mut virial) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n], [0.0; 6]);
        let mut out = StepOutputs { f: &mut f, torque: &mut t, virial: &mut virial, vatom: None, heatflow: None };
        // SAFETY: the list's pointers index the atoms and live through the call
        let report = unsafe { style.compute(&ForceCall { atoms, list, step }, 1, &mut out, None) }.unwrap();
        (f, t, report)
    };
    // fix nve/sphere: dtf = dt / 2, v += dtf f / m, omega += dtf t / (0.4 m r^2), x += dt v
    let (mut f, mut t, _) = force(&x, &v, &omega, true);
    let mut out = Vec::new();
    let (mut learned, mut contacts) = (0u64, 0u64);
    for _ in 0..steps {
        let kick = |v: &mut [[f64; 3]], omega: &mut [[f64; 3]], f: &[[f64; 3]], t: &[[f64; 3]]| {
            for a in 0..n {
                let (dtfm, dtirot) = (0.5 * dt / rmass[a], 0.5 * dt / (0.4 * radius[a] * radius[a] * rmass[a]));
                for k in 0..3 {
                    v[a][k] += dtfm * f[a][k];
                    omega[a][k] += dtirot * t[a][k];
                }
            }
        };
        kick(&mut v, &mut omega, &f, &t);
        for a in 0..n {
            for k in 0..3 {
                x[a][k] += dt * v[a][k];
            }
        }
        let report;
        (f, t, report) = force(&x, &v, &omega, false);
        kick(&mut v, &mut omega, &f, &t);
        contacts += report.stats.walk.contacts;
        learned += report.stats.walk.contacts - report.stats.fallback;
        out.push((x.clone(), f.clone()));
    }
    // the learned model drove a good part of the contacts (not the fallback alone; at 10 T_R
    // the cluster's fast contacts leave its envelope)
    assert!(learned * 4 > contacts, "learned {learned} of {contacts} contact evaluations");
    out
}

#[test]
fn a_rust_rollout_of_the_learned_model_with_the_implicit_step_is_the_lammps_run() {
    // a jittered cluster of 64 overlapping spheres in a box without periodicity (no ghosts),
    // with random velocities and spins, stepped 10 times at 10 T_R by m0 with the implicit step:
    // LAMMPS with the plugin and the library driven from Rust (the same velocity Verlet) agree
    // in positions to 1e-9 of the mean diameter at every step
    let dir = scratch("implicit_rust_rollout");
    let m0 = root().join("lammps-inputs/models/m0.gnn");
    let mut rng: u64 = 12345;
    let mut uniform = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let (mut atoms, mut velocities) = (String::new(), String::new());
    let mut id = 0;
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                id += 1;
                let d = 1e-3 * (1.0 + 0.04 * uniform());
                let p = [i, j, k].map(|c| c as f64 * 0.985e-3 + 2e-6 * uniform());
                atoms += &format!("{id} 1 {d:.17e} 2500 {:.17e} {:.17e} {:.17e}\n", p[0], p[1], p[2]);
                let (v, w) = ([0.0; 3].map(|_| 0.02 * uniform()), [0.0; 3].map(|_| 40.0 * uniform()));
                velocities += &format!("{id} {:e} {:e} {:e} {:e} {:e} {:e}\n", v[0], v[1], v[2], w[0], w[1], w[2]);
            }
        }
    }
    let data = format!("cluster\n\n64 atoms\n1 atom types\n\n-3e-3 7e-3 xlo xhi\n-3e-3 7e-3 ylo yhi\n-3e-3 7e-3 zlo zhi\n\nAtoms # sphere\n\n{atoms}\nVelocities\n\n{velocities}");
    std::fs::write(dir.join("cluster.data"), data).unwrap();
    let (dt, skin, steps) = (10.0 * rayleigh_time(0.48e-3, 2500.0, 1e7, 0.3), 0.5e-3, 10);
    let deck = format!(
        "units si\ndimension 3\nboundary f f f\natom_style sphere\natom_modify map array\ncomm_modify vel yes\nnewton on\nread_data cluster.data\n\
         pair_style gnn {} implicit yes implicit_tol 1e-12\npair_coeff * * {HERTZ_MINDLIN}\ntimestep {dt:.17e}\nneighbor {skin:e} bin\nneigh_modify delay 0 every 1 check yes\n\
         fix nve all nve/sphere\ncompute cpp all property/local patom1 patom2 cutoff radius\ndump c all local 1000 pairs.dump c_cpp[1] c_cpp[2]\n\
         dump a all custom 1 atoms.dump id radius mass x y z vx vy vz omegax omegay omegaz fx fy fz\ndump_modify a sort id format float %.17g\n\
         thermo_style custom step ke\nthermo 1\nrun {steps}\n",
        m0.display()
    );
    let r = run_deck_text(&dir, &deck, &[]);
    assert!(r.ok, "{:?}\n{}", error_line(&r.output), r.output);
    assert!(r.output.contains("Neighbor list builds = 0"), "the Rust list is built once: {}", r.output);
    let frames = read_dump(&dir.join("atoms.dump"));
    let pairs = read_dump(&dir.join("pairs.dump"));
    let pairs: Vec<(usize, usize)> = pairs[&0].rows.iter().map(|p| (p[0] as usize - 1, p[1] as usize - 1)).collect();
    assert!(pairs.len() > 100, "{} touching pairs", pairs.len());

    let mut style = lammps_gnn::pair::style::PairStyle::default();
    style.set_ntypes(1).unwrap();
    style.pair_coeff(1, 1, 1, 1, &HERTZ_MINDLIN.split(' ').collect::<Vec<_>>()).unwrap();
    style.load_model(&m0).unwrap();
    style.set_option("implicit", 1.0).unwrap();
    style.set_option("implicit_tol", 1e-12).unwrap();
    style.init(false).unwrap();
    let rust = rust_rollout(&mut style, &frames[&0], &pairs, dt, skin, steps);

    let diameter = 2.0 * frames[&0].col("radius").iter().sum::<f64>() / 64.0;
    let x0 = [frames[&0].col("x"), frames[&0].col("y"), frames[&0].col("z")];
    let mut moved: f64 = 0.0;
    for (s, (x, f)) in rust.iter().enumerate() {
        let lmp = &frames[&(s as i64 + 1)];
        let (xl, fl) = ([lmp.col("x"), lmp.col("y"), lmp.col("z")], [lmp.col("fx"), lmp.col("fy"), lmp.col("fz")]);
        let (mut dx, mut df, mut fmax): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for a in 0..64 {
            for k in 0..3 {
                dx = common::nan_max(dx, (x[a][k] - xl[k][a]).abs());
                df = common::nan_max(df, (f[a][k] - fl[k][a]).abs());
                fmax = fmax.max(fl[k][a].abs());
                moved = moved.max((xl[k][a] - x0[k][a]).abs());
            }
        }
        eprintln!("step {}: positions {:.2e} diameters apart, forces {:.2e} of the largest", s + 1, dx / diameter, df / fmax);
        assert!(dx <= 1e-9 * diameter, "step {}: positions differ by {:e} of the diameter", s + 1, dx / diameter);
        assert!(df <= 1e-6 * fmax, "step {}: forces differ by {:e} of the largest", s + 1, df / fmax);
    }
    // the cluster moved: the comparison is not of a state at rest
    assert!(moved > 1e-2 * diameter, "largest displacement {:e} diameters", moved / diameter);
}
