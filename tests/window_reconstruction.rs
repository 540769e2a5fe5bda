//! The window of each run, turned back into the states of its force calls, reproduces the
//! recorded per-atom forces and torques with the run's analytic model: positions, half-step
//! velocities and angular velocities, the remap of fix deform and the history propagation are
//! what LAMMPS used. Covers 3D with friction, 3D frictionless Hooke and 2D with friction.

mod common;

use lammps_gnn::contact::model::analytic_model;
use lammps_gnn::contact::vec3::*;
use lammps_gnn::dataset::window::Window;
use lammps_gnn::dataset::RunData;

fn max_rel(a: &[Vec3], b: &[Vec3]) -> f64 {
    let scale = b.iter().map(len3).fold(0.0, common::nan_max);
    a.iter()
        .zip(b)
        .map(|(x, y)| len3(&sub3(x, y)))
        .fold(0.0, common::nan_max)
        / scale
}

#[test]
fn window_states_reproduce_recorded_forces() {
    let dir = common::tiny_training_data();
    let mut checked = 0;
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let (mut worst_f, mut worst_t) = (0.0f64, 0.0f64);
    for name in manifest["runs"].as_object().unwrap().keys() {
        let path = dir.join("runs").join(name).join("run.safetensors");
        let run = RunData::open(&path).unwrap();
        let (_, model) = analytic_model(&run.meta.pair_coeff).unwrap();
        let w = Window::from_run(&run, &model).unwrap();
        assert_eq!(w.frames(), run.f64("win/pos").unwrap().shape()[0]);
        for (f, c) in w.calls.iter().enumerate() {
            let ef = max_rel(&c.analytic_force, &c.force);
            // frame 0 (setup call, dumped velocities) agrees to 1e-11; later frames take their
            // half-step velocities from differences of 17-digit positions, whose round-off
            // (about 1e-16 |x| / dt) the damping forces carry: observed up to 1.0e-9
            worst_f = common::nan_max(worst_f, ef);
            assert!(
                ef < 1e-8,
                "{}: frame {f}: force max rel. difference {ef:e}",
                path.display()
            );
            if run.meta.friction {
                let et = max_rel(&c.analytic_torque, &c.torque);
                worst_t = common::nan_max(worst_t, et);
                assert!(
                    et < 1e-8,
                    "{}: frame {f}: torque max rel. difference {et:e}",
                    path.display()
                );
            }
        }
        checked += 1;
    }
    eprintln!(
        "window reconstruction: max rel. force difference {worst_f:.2e}, torque {worst_t:.2e}"
    );
    assert_eq!(checked, 4, "the tiny sweep has four runs with a window");
}
