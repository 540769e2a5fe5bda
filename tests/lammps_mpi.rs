//! Several MPI ranks (the wheel's MPICH): a history-free model gives the same trajectory as
//! pair granular; a history model is refused with a clear error instead of losing history
//! when contacts migrate between ranks.

mod common;
use common::*;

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

#[test]
fn two_ranks_history_model_is_refused() {
    let dir = scratch("mpi2_history");
    let r = mpirun(&dir, &[("style", "gnn none"), ("nsteps", "10"), ("out", "run")]);
    assert!(!r.ok);
    let line = error_line(&r.output).unwrap_or_default();
    assert!(
        line.starts_with("ERROR: Pair gnn: tangential history across several MPI ranks is not supported yet"),
        "{line}\n{}",
        r.output
    );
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
