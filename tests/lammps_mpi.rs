//! Several MPI ranks (the wheel's MPICH): pair gnn none gives pair granular's trajectory on the
//! same ranks, bit for bit, with history-free models and with tangential, rolling and twisting
//! history, whose per-contact values move with their atoms between ranks (fix gnn/history,
//! issue 19): a pour of two materials through the sub-domains onto a fix wall/gran floor, with the
//! sub-domain boundary cutting the pile, and the dense compression on 2 and 4 ranks.

mod common;
use common::*;
use std::path::PathBuf;

fn mpirun(dir: &std::path::Path, vars: &[(&str, &str)]) -> LammpsRun {
    run_lammps_ranks(2, dir, &root().join("lammps-inputs/parity/in.dense_compression"), vars)
}

#[test]
fn two_ranks_history_free_model_matches_pair_granular() {
    let c11 = "hooke 300 1e4 damping mass_velocity tangential linear_nohistory 0.5 0.5";
    let c22 = "hooke 400 1.2e4 damping mass_velocity tangential linear_nohistory 0.5 0.4";
    let mut frames = Vec::new();
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("mpi2_{}", style.replace(' ', "_")));
        let r = mpirun(&dir, &[("style", style), ("c11", c11), ("c22", c22), ("nsteps", "500"), ("out", "run")]);
        assert!(r.ok, "{style}: {:?}\n{}", error_line(&r.output), r.output);
        assert!(r.output.contains("on 2 procs"), "ran on two ranks");
        frames.push(read_dump(&dir.join("run.dump")));
    }
    for step in [0, 500] {
        for c in ["x", "y", "z", "fx", "fy", "fz", "tqx", "tqy", "tqz"] {
            assert_eq!(frames[0][&step].col(c), frames[1][&step].col(c), "step {step} column {c}");
        }
    }
}

/// Runs `deck` with pair granular and pair gnn none on `ranks` ranks and returns both runs' last
/// dump frames and thermo rows.
fn both_styles(name: &str, ranks: usize, deck: &str, vars: &[(&str, &str)]) -> Vec<(Frame, Vec<Vec<f64>>)> {
    let mut out = Vec::new();
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("{name}_{}", style.replace(' ', "_")));
        let mut v = vec![("style", style), ("out", "run")];
        v.extend_from_slice(vars);
        let r = run_lammps_ranks(ranks, &dir, &root().join(deck), &v);
        assert!(r.ok, "{name} {style}: {:?}\n{}", error_line(&r.output), r.output);
        assert!(r.output.contains(&format!("on {ranks} procs")), "ran on {ranks} ranks");
        let last = read_dump(&dir.join("run.dump")).into_iter().next_back().expect("a dump frame").1;
        out.push((last, thermo(&r.output).1));
    }
    out
}

fn assert_same(name: &str, runs: &[(Frame, Vec<Vec<f64>>)]) {
    assert_frames_equal(name, &runs[0].0, &runs[1].0);
    assert_eq!(runs[0].1, runs[1].1, "{name}: thermo rows");
}

/// Two materials poured from 3-23 mm onto a granular floor, 20000 steps, on 2 ranks split along x
/// (the boundary at x = 3 mm cuts the pile, so contacts with history join atoms of both ranks
/// and atoms cross it as the pile settles): every state, force, torque and stress of pair gnn
/// none equals pair granular's, newton on and off. Without the history moving with its atoms the
/// runs come apart (checked by sending no ghost records to their owners: the newton-on run
/// failed).
#[test]
fn two_ranks_pour_with_history_matches_pair_granular() {
    for newton in ["on", "off"] {
        let name = format!("mpi2_pour_{newton}");
        let runs = both_styles(&name, 2, "lammps-inputs/parity/in.pour_two_materials", &[("newton", newton), ("procs", "2 1 1")]);
        assert_eq!(runs[0].0.rows.len(), 200, "all 200 spheres poured");
        let z = runs[0].0.col("z");
        assert!(z.iter().cloned().fold(0.0, common::nan_max) < 0.012, "the pile has formed on the floor");
        let x = runs[0].0.col("x");
        assert!(x.iter().any(|&v| (v - 3e-3).abs() < 5e-4), "spheres sit at the sub-domain boundary");
        assert_same(&name, &runs);
    }
}

/// The dense compression with tangential, rolling and twisting history (hertz/material + mindlin
/// + rolling sds + twisting marshall, two materials, spinning spheres) on 2 and 4 ranks (4 on
/// this machine's 2 cores: oversubscribed, short).
#[test]
fn two_and_four_ranks_compression_with_history_matches_pair_granular() {
    let c11 = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5 rolling sds 1e3 0.01 0.1 twisting marshall";
    let c22 = "hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4 rolling sds 2e3 0.02 0.2 twisting marshall";
    for (ranks, newton) in [(2, "on"), (2, "off"), (4, "on")] {
        let name = format!("mpi{ranks}_compress_{newton}");
        let vars = [("newton", newton), ("ncell", "6"), ("nsteps", "1000"), ("spin", "20"), ("c11", c11), ("c22", c22)];
        let runs = both_styles(&name, ranks, "lammps-inputs/parity/in.dense_compression", &vars);
        assert_eq!(runs[0].0.rows.len(), 864);
        assert_same(&name, &runs);
    }
}

/// A message-passing model on several ranks runs without a warning about the decomposition
/// (its steps are completed across ranks: see the next test), and logs its thread count.
#[test]
fn message_passing_model_on_two_ranks_runs_unwarned() {
    for model in ["default.gnn", "m0.gnn"] {
        let dir = scratch(&format!("mpi2_warn_{model}"));
        let style = format!("gnn {}", root().join("lammps-inputs/models").join(model).display());
        let r = run_lammps_ranks(2, &dir, &root().join("lammps-inputs/parity/in.dense_compression"), &[("style", &style), ("ncell", "4"), ("nsteps", "10"), ("out", "run")]);
        assert!(r.ok, "{model}: {:?}\n{}", error_line(&r.output), r.output);
        assert!(!r.output.contains("decomposition"), "{model}: no decomposition warning\n{}", r.output);
        assert!(r.output.contains("pair gnn: network threads per rank: 1 (2 rank(s) on this node)"), "{model}\n{}", r.output);
    }
}

/// Without the `threads` keyword or OMP_NUM_THREADS, the ranks on a node share its cores: each
/// rank's network runs on cores / ranks threads (at least 1), so that ranks times threads never
/// exceed the cores by default. With one rank it keeps one thread per core.
#[test]
fn ranks_times_threads_do_not_oversubscribe_by_default() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for ranks in [1usize, 2] {
        let dir = scratch(&format!("mpi_threads_{ranks}"));
        let style = format!("gnn {}", root().join("lammps-inputs/models/m0.gnn").display());
        let deck = root().join("lammps-inputs/parity/in.dense_compression");
        let mut cmd = lammps_command(ranks, &dir, &deck, &[("style", style.as_str()), ("ncell", "4"), ("nsteps", "10"), ("out", "run")]);
        let r = output_of(cmd.env_remove("OMP_NUM_THREADS"));
        let text = r.output;
        assert!(r.ok, "{ranks} ranks: {:?}\n{text}", error_line(&text));
        let line = text.lines().find(|l| l.starts_with("pair gnn: network threads per rank: ")).unwrap_or_else(|| panic!("no thread line:\n{text}"));
        let want = if ranks == 1 { "one per core".to_string() } else { (cores / ranks).max(1).to_string() };
        assert_eq!(line, format!("pair gnn: network threads per rank: {want} ({ranks} rank(s) on this node)"));
    }
}

/// Learned models give the same forces on 1, 2 and 4 ranks (issue 19), message-passing ones
/// included: on several ranks the plugin completes each message-passing step across ranks
/// (ghosts' message sums into their owners with newton on, owners' node values to their ghosts).
/// lammps-inputs/parity/in.ranks is one packing on any decomposition (values from atom IDs
/// assigned by position). Random-weight f64 models (M = 0, 1, 2; latent 8): forces and torques
/// at the first step within 1e-10 of the largest force of the 1-rank run (summation order
/// only). The shipped default (M = 2, f32): within 1e-6 (f32 summation order: 1-rank newton on
/// against off differ by about 4e-8 too). Without the exchange (ghosts as nodes of their own) the
/// M >= 1 models differ by about the force itself.
#[test]
fn learned_models_give_the_same_forces_on_1_2_and_4_ranks() {
    use lammps_gnn::model::network::Architecture;
    let law = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
    let dir = scratch("mpi_learned_models");
    let mut models: Vec<(String, PathBuf, f64)> = Vec::new();
    for m in [0usize, 1, 2] {
        let arch = Architecture { latent: 8, depth: 2, message_passing: m, edge_in: 6, node_in: 2, out: 3 };
        let path = dir.join(format!("random_m{m}.gnn"));
        lammps_gnn::model::file::save_model(&path, &random_weight_parts(arch, "f64", law)).unwrap();
        models.push((format!("random f64 M = {m}"), path, 1e-10));
    }
    models.push(("shipped default (f32, M = 2)".into(), root().join("lammps-inputs/models/default.gnn"), 1e-6));
    for (name, path, bound) in &models {
        let mut frames = Vec::new();
        // the last: 2 ranks of 2 network threads each, so that the message-passing exchange is
        // called from the pool's threads
        for (ranks, newton, threads) in [(1, "on", 1), (2, "on", 1), (2, "off", 1), (4, "on", 1), (2, "on", 2)] {
            let style = format!("gnn {} threads {threads}", path.display());
            let newton_threads = format!("{newton}, {threads} thread(s) per rank");
            let d = scratch(&format!("mpi_learned_{}_{ranks}_{newton}_{threads}", path.file_stem().unwrap().to_string_lossy()));
            let r = run_lammps_ranks(ranks, &d, &root().join("lammps-inputs/parity/in.ranks"), &[("style", &style), ("c11", law), ("newton", newton), ("stats", "yes"), ("out", "run")]);
            assert!(r.ok, "{name} on {ranks}: {:?}\n{}", error_line(&r.output), r.output);
            let (head, rows) = thermo(&r.output);
            let k = head.iter().position(|h| h == "c_pg[3]").expect("fallback fraction column");
            assert!(rows[0][k] < 0.9, "{name}: at least a tenth of the contacts take the network's force (fallback {})", rows[0][k]);
            frames.push((ranks, newton_threads, read_dump(&d.join("run.dump")).remove(&0).expect("step 0")));
        }
        let reference = &frames[0].2;
        let scale = ["fx", "fy", "fz"].iter().flat_map(|c| reference.col(c)).fold(0.0, |m: f64, v| common::nan_max(m, v.abs()));
        for (ranks, newton, f) in &frames[1..] {
            assert_eq!(f.col("id"), reference.col("id"));
            assert_eq!(f.col("x"), reference.col("x"), "the same packing");
            for c in ["fx", "fy", "fz", "tqx", "tqy", "tqz"] {
                let d = f.col(c).iter().zip(reference.col(c)).map(|(a, b)| (a - b).abs()).fold(0.0, common::nan_max) / scale;
                assert!(d <= *bound, "{name} on {ranks} ranks, newton {newton}: {c} differs by {d:e} of the largest force (bound {bound:e})");
            }
        }
    }
}

#[test]
fn two_ranks_heat_conduction_matches_pair_granular() {
    // the ghosts' temperatures come from fix heat/flow's forward communication, their heat flows
    // (newton on) go back to the owners by its reverse communication
    let c11 = "hooke 300 1e4 damping mass_velocity tangential linear_nohistory 0.5 0.5 heat radius 1.0";
    let c22 = "hooke 400 1.2e4 damping mass_velocity tangential linear_nohistory 0.5 0.4 heat area 2e4";
    let c22_radius = "hooke 400 1.2e4 damping mass_velocity tangential linear_nohistory 0.5 0.4 heat radius 2.0";
    for (newton, c22) in [("on", c22_radius), ("off", c22_radius), ("on", c22)] {
        let mut frames = Vec::new();
        for style in ["granular", "gnn none"] {
            let dir = scratch(&format!("mpi2_heat_{newton}_{}", style.replace(' ', "_")));
            let vars = [("style", style), ("c11", c11), ("c22", c22), ("newton", newton), ("nsteps", "500"), ("out", "run")];
            let r = run_lammps_ranks(2, &dir, &root().join("lammps-inputs/parity/in.heat"), &vars);
            if c22 != c22_radius {
                // heat radius and heat area cannot be mixed for the pair 1 2, in either style
                assert!(!r.ok && error_line(&r.output).is_some(), "{style}: mixing radius with area is refused\n{}", r.output);
                continue;
            }
            assert!(r.ok, "{style}: {:?}\n{}", error_line(&r.output), r.output);
            assert!(r.output.contains("on 2 procs"), "ran on two ranks");
            frames.push(read_dump(&dir.join("run.dump")));
        }
        if frames.is_empty() {
            continue;
        }
        for step in [0, 250, 500] {
            for c in ["x", "y", "z", "fx", "fy", "fz", "c_heat[1]", "c_heat[2]"] {
                assert_eq!(frames[0][&step].col(c), frames[1][&step].col(c), "newton {newton} step {step} column {c}");
            }
        }
    }
}
