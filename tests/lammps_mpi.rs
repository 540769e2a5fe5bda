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
