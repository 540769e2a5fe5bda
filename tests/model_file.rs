//! The model file and native inference, without libtorch: a model with random weights is saved
//! and loaded back; bad files are refused with messages that say why; the predicted contact
//! force obeys Newton's third law and rotation invariance by construction.

use lammps_gnn::contact::{contact_geometry, separation, GeometryNeeds, PairState};
use lammps_gnn::model::features::{edge_features, DampingUnit, MaterialInput, NormalOutput, OutputUnit, NORMAL_DAMPING_OUTPUT, OUTPUTS_FRICTION_LOAD};
use lammps_gnn::model::file::{save_model, Model, ModelParts};
use lammps_gnn::model::graph::{node_features, Graph};
use lammps_gnn::model::network::Architecture;
use lammps_gnn::model::normalization::OutputScale;
use ndarray::{Array1, Array2};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/lammps-tests").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Deterministic pseudo-random numbers in [0, 1) (a 64-bit LCG).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 33) as f64 / (1u64 << 31) as f64
    }
}

/// A model with deterministic pseudo-random weights.
fn parts(m: usize, dtype: &str) -> ModelParts {
    let arch = Architecture { latent: 8, depth: 2, message_passing: m, edge_in: 6, node_in: 2, out: 3 };
    let mut p = parts_of(arch);
    p.meta.dtype = dtype.into();
    p
}

/// [`parts`] of architecture `arch` (f32, three outputs named, statistics for three).
fn parts_of(arch: Architecture) -> ModelParts {
    common::random_weight_parts(arch, "f32", "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5")
}

fn saved(dir: &Path, m: usize, dtype: &str) -> PathBuf {
    let p = dir.join(format!("m{m}_{dtype}.gnn"));
    save_model(&p, &parts(m, dtype)).unwrap();
    p
}

/// A graph of one contact (i = 0, j = 1) and the same contact listed as (j, i).
fn contact_graphs(dx: [f64; 3], vi: [f64; 3], wi: [f64; 3], h: [f64; 3]) -> (Graph, Graph) {
    let mk = |xi: [f64; 3], xj: [f64; 3], vi: [f64; 3], vj: [f64; 3], wi: [f64; 3], wj: [f64; 3], h: [f64; 3], ri: f64, rj: f64| {
        let s = PairState { xi, xj, vi, vj, omegai: wi, omegaj: wj, radi: ri, radj: rj, meff: 1e-6 };
        let sep = separation(&s.xi, &s.xj, ri, rj);
        let g = contact_geometry(&s, &sep, GeometryNeeds::default());
        let mut x = vec![0.0; 6];
        let fs = 1e7 * g.reff * g.reff;
        let frame = edge_features(&g, Some(&h), fs, OutputUnit::ForceScale, &mut x);
        let ei = vec![0u32];
        let ej = vec![1u32];
        let node_x = node_features(2, &ei, &ej, &[ri, rj], None);
        Graph { n_nodes: 2, edge_i: ei, edge_j: ej, edge_x: Array2::from_shape_vec((1, 6), x).unwrap(), node_x, frames: vec![frame], agg: None }
    };
    let z = [0.0; 3];
    let a = mk(dx, z, vi, z, wi, z, h, 5e-4, 4e-4);
    let b = mk(z, dx, z, vi, z, wi, [-h[0], -h[1], -h[2]], 4e-4, 5e-4);
    (a, b)
}

#[test]
fn saved_models_load_back_and_both_dtypes_agree() {
    let dir = scratch("model_file_roundtrip");
    for m in [0, 2] {
        let a = Model::load(&saved(&dir, m, "f32")).unwrap();
        let b = Model::load(&saved(&dir, m, "f64")).unwrap();
        assert_eq!(a.meta.arch.message_passing, m);
        let (g, _) = contact_graphs([9.0e-4, 0.0, 0.0], [0.0, 1e-3, -2e-3], [1.0, 0.0, 2.0], [1e-6, 2e-6, 0.0]);
        let (pa, pb) = (a.predict(&g), b.predict(&g));
        let rel = (pa.fn_total[0] - pb.fn_total[0]).abs() / pb.fn_total[0].abs();
        assert!(rel < 1e-5, "f32 against f64 inference: {rel:e}");
    }
}

#[test]
fn bad_model_files_are_refused_with_the_reason() {
    let dir = scratch("model_file_bad");
    let good = saved(&dir, 1, "f32");
    let bytes = std::fs::read(&good).unwrap();
    let err = |p: &Path| Model::load(p).err().expect("refused").to_string();

    assert!(err(&dir.join("none.gnn")).contains("none.gnn: cannot read model file"));
    std::fs::write(dir.join("empty.gnn"), b"").unwrap();
    assert!(err(&dir.join("empty.gnn")).ends_with("empty.gnn: model file is empty"));
    std::fs::write(dir.join("trunc.gnn"), &bytes[..bytes.len() - 100]).unwrap();
    assert!(err(&dir.join("trunc.gnn")).contains("not a valid model file (truncated or corrupt"), "{}", err(&dir.join("trunc.gnn")));
    let mut flipped = bytes.clone();
    let k = bytes.len() - 40;
    flipped[k] ^= 0x10;
    std::fs::write(dir.join("flip.gnn"), &flipped).unwrap();
    assert!(err(&dir.join("flip.gnn")).contains("weights or metadata do not match their stored sha256: the file is corrupt"));

    // another format version, another format: same tensors, edited metadata
    // (the header itself: the 8-byte length before it need not be UTF-8)
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header = std::str::from_utf8(&bytes[8..8 + header_len]).unwrap();
    for (name, from, to, msg) in [
        ("v3.gnn", "\"format_version\":\"2\"", "\"format_version\":\"3\"", "model format version 3 is not supported (this build reads 2)"),
        ("v1.gnn", "\"format_version\":\"2\"", "\"format_version\":\"1\"", "model format version 1 is not supported (this build reads 2, which stores the accuracy floor and the rollout timesteps as typed fields): retrain the model"),
        // metadata is covered by the stored sha256: an edited timestep is refused
        // (the metadata JSON is a string inside the header: its quotes are escaped)
        ("meta.gnn", "\\\"dt\\\":1e-6", "\\\"dt\\\":2e-6", "weights or metadata do not match their stored sha256"),
        ("other.gnn", "\"format\":\"lammps-gnn-model\"", "\"format\":\"lammps-gnn-datas\"", "file format 'lammps-gnn-datas' is not a lammps-gnn-model file"),
    ] {
        assert!(header.contains(from), "{from} in the header");
        let h2 = header.replace(from, to);
        assert_eq!(h2.len(), header.len());
        let mut b2 = bytes[..8].to_vec();
        b2.extend_from_slice(h2.as_bytes());
        b2.extend_from_slice(&bytes[8 + header_len..]);
        std::fs::write(dir.join(name), b2).unwrap();
        assert!(err(&dir.join(name)).contains(msg), "{}", err(&dir.join(name)));
    }
    // features or outputs in another order than this build computes them
    let mut p = parts(1, "f32");
    p.meta.edge_features.swap(0, 1);
    save_model(&dir.join("order.gnn"), &p).unwrap();
    let e = err(&dir.join("order.gnn"));
    assert!(e.contains("the model's edge features are [vn_over_vs, delta_over_r, vt_over_vs") && e.contains("this build computes [delta_over_r, vn_over_vs,"), "{e}");
    let mut p = parts(1, "f32");
    p.meta.outputs[1] = "ft_other".into();
    save_model(&dir.join("outputs.gnn"), &p).unwrap();
    assert!(err(&dir.join("outputs.gnn")).contains("the model's outputs are [fn_over_fs, ft_other, ft_vt_coeff]"), "{}", err(&dir.join("outputs.gnn")));
    // an elastic-load model's outputs say so, and its exponent is a load's
    let mut p = parts(1, "f32");
    p.meta.output_unit = OutputUnit::ContactLoad { exponent: 1.5 };
    save_model(&dir.join("unit.gnn"), &p).unwrap();
    assert!(err(&dir.join("unit.gnn")).contains("the model's outputs are [fn_over_fs, ft_xi_coeff, ft_vt_coeff], this build computes [fn_over_load, ft_xi_over_load, ft_vt_over_load]"), "{}", err(&dir.join("unit.gnn")));
    p.meta.outputs = OUTPUTS_FRICTION_LOAD.iter().map(|s| s.to_string()).collect();
    save_model(&dir.join("unit.gnn"), &p).unwrap();
    assert_eq!(Model::load(&dir.join("unit.gnn")).unwrap().meta.output_unit, OutputUnit::ContactLoad { exponent: 1.5 });
    p.meta.output_unit = OutputUnit::ContactLoad { exponent: -1.0 };
    save_model(&dir.join("exponent.gnn"), &p).unwrap();
    assert!(err(&dir.join("exponent.gnn")).contains("output unit contact_load with exponent -1: it must lie in (0, 3]"), "{}", err(&dir.join("exponent.gnn")));
    // a model with material inputs names them as its last edge features, each once
    let mut p = parts(1, "f32");
    p.meta.material_inputs = vec![MaterialInput::Restitution];
    save_model(&dir.join("material.gnn"), &p).unwrap();
    assert!(err(&dir.join("material.gnn")).contains("this build computes [delta_over_r, vn_over_vs, vt_over_vs, xi_over_r, xi_dot_vt, xi_dot_n, restitution_damping_ratio]"), "{}", err(&dir.join("material.gnn")));
    p.meta.material_inputs = vec![MaterialInput::Friction, MaterialInput::Friction];
    save_model(&dir.join("material2.gnn"), &p).unwrap();
    assert!(err(&dir.join("material2.gnn")).contains("name a coefficient twice"), "{}", err(&dir.join("material2.gnn")));
    // a damping unit is the unit of a damping output
    let mut p = parts(1, "f32");
    p.meta.damping_unit = DampingUnit::RestitutionDampingRatio;
    save_model(&dir.join("zeta_total.gnn"), &p).unwrap();
    assert!(err(&dir.join("zeta_total.gnn")).contains("damping unit restitution_damping_ratio without a dissipative normal output"), "{}", err(&dir.join("zeta_total.gnn")));
    // a dissipative normal output: the damping output is named, its network is blind to
    // v_n/v_s (zero first-layer weights on it), its unit is the force scale
    let mut p = parts(1, "f32");
    p.meta.normal_output = NormalOutput::Dissipative { exponent: 1.5 };
    p.meta.arch.out = 4;
    p.meta.outputs.push(NORMAL_DAMPING_OUTPUT.into());
    p.out = OutputScale { shift: Array1::zeros(4), scale: Array1::from_elem(4, 1e-3) };
    p.weights = parts_of(p.meta.arch).weights;
    save_model(&dir.join("diss.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss.gnn")).contains("a dissipative normal output needs a network blind to vn_over_vs: edge_enc.0.weight has non-zero weights on it"), "{}", err(&dir.join("diss.gnn")));
    let (h, ne) = (p.meta.arch.latent, p.meta.arch.edge_in);
    let w = &mut p.weights.iter_mut().find(|(n, _, _)| n == "edge_enc.0.weight").unwrap().2;
    for r in 0..h {
        w[r * ne + 1] = 0.0;
    }
    save_model(&dir.join("diss.gnn"), &p).unwrap();
    assert_eq!(Model::load(&dir.join("diss.gnn")).unwrap().meta.normal_output, NormalOutput::Dissipative { exponent: 1.5 });
    p.meta.outputs.pop();
    p.meta.outputs.push("fn_damping".into());
    save_model(&dir.join("diss_name.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_name.gnn")).contains("this build computes [fn_over_fs, ft_xi_coeff, ft_vt_coeff, fn_damping_coeff]"), "{}", err(&dir.join("diss_name.gnn")));
    p.meta.outputs.pop();
    p.meta.outputs.push(NORMAL_DAMPING_OUTPUT.into());
    p.meta.output_unit = OutputUnit::ContactLoad { exponent: 1.5 };
    save_model(&dir.join("diss_unit.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_unit.gnn")).contains("a dissipative normal output needs the output unit force_scale"), "{}", err(&dir.join("diss_unit.gnn")));
    // the elastic output over the elastic load: the same checks, and it goes with the
    // tangential load's unit (whose normal unit is F_s) but not with the contact load's
    p.meta.normal_output = NormalOutput::DissipativeLoad { exponent: 1.5 };
    save_model(&dir.join("diss_load.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_load.gnn")).contains("a dissipative normal output needs the output unit force_scale"), "{}", err(&dir.join("diss_load.gnn")));
    p.meta.output_unit = OutputUnit::TangentialLoad { exponent: 1.5 };
    save_model(&dir.join("diss_load.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_load.gnn")).contains("this build computes [fn_over_fs, ft_xi_over_load, ft_vt_over_load, fn_damping_coeff]"), "{}", err(&dir.join("diss_load.gnn")));
    p.meta.outputs = vec!["fn_over_fs".into(), "ft_xi_over_load".into(), "ft_vt_over_load".into(), NORMAL_DAMPING_OUTPUT.into()];
    save_model(&dir.join("diss_load.gnn"), &p).unwrap();
    let m = Model::load(&dir.join("diss_load.gnn")).unwrap();
    assert_eq!((m.meta.normal_output, m.meta.output_unit), (NormalOutput::DissipativeLoad { exponent: 1.5 }, OutputUnit::TangentialLoad { exponent: 1.5 }));
    // the damping in units of zeta(e) needs e among the inputs (a model with it: training.rs)
    p.meta.damping_unit = DampingUnit::RestitutionDampingRatio;
    save_model(&dir.join("diss_zeta.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_zeta.gnn")).contains("damping_unit \"restitution_damping_ratio\" needs e among the material inputs"), "{}", err(&dir.join("diss_zeta.gnn")));
    p.meta.damping_unit = DampingUnit::One;
    p.meta.normal_output = NormalOutput::DissipativeLoad { exponent: 0.0 };
    save_model(&dir.join("diss_load.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_load.gnn")).contains("normal output dissipative_load with exponent 0: it must lie in (0, 3]"), "{}", err(&dir.join("diss_load.gnn")));
    p.meta.normal_output = NormalOutput::DissipativeLoad { exponent: 1.5 };
    p.meta.output_unit = OutputUnit::TangentialLoad { exponent: 4.0 };
    save_model(&dir.join("diss_load.gnn"), &p).unwrap();
    assert!(err(&dir.join("diss_load.gnn")).contains("output unit tangential_load with exponent 4: it must lie in (0, 3]"), "{}", err(&dir.join("diss_load.gnn")));
    // a data set file is not a model
    let junk = dir.join("junk.gnn");
    std::fs::write(&junk, b"{\"not\": \"safetensors\"}").unwrap();
    assert!(err(&junk).contains("not a valid model file"));
}

#[test]
fn envelope_flags_features_outside_the_training_range() {
    let dir = scratch("model_file_envelope");
    let model = Model::load(&saved(&dir, 0, "f32")).unwrap();
    let x = Array1::from_vec(vec![0.5, -0.5, 0.0, 0.9, 0.0, 0.0]);
    assert!(model.envelope.contains(x.view(), 0.0));
    let out = Array1::from_vec(vec![1.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(!model.envelope.contains(out.view(), 0.0));
    assert!(model.envelope.contains(out.view(), 0.3), "inside with a 30% margin of the range 2");
    assert_eq!(model.envelope.first_outside(out.view(), 0.0), Some(0));
    let nan = Array1::from_vec(vec![f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(!model.envelope.contains(nan.view(), 10.0), "non-finite is never inside");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Listing a contact as (j, i) instead of (i, j) gives exactly the opposite force on the
    /// first particle (Newton's third law by construction), and rotating the whole contact
    /// rotates its force.
    #[test]
    fn learned_force_is_antisymmetric_and_rotation_equivariant(
        dir in prop::array::uniform3(-1.0f64..1.0), gap in 0.001f64..0.05,
        v in prop::array::uniform3(-0.01f64..0.01), w in prop::array::uniform3(-5.0f64..5.0),
        h in prop::array::uniform3(-5e-6f64..5e-6), angle in 0.0f64..6.28,
    ) {
        let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        prop_assume!(n > 0.1);
        let r = (5e-4 + 4e-4) * (1.0 - gap);
        let dx = [dir[0] / n * r, dir[1] / n * r, dir[2] / n * r];
        let model = Model::load(&saved(&scratch(&format!("model_prop_{}", std::process::id())), 2, "f64")).unwrap();
        let (a, b) = contact_graphs(dx, v, w, h);
        let (pa, pb) = (model.predict(&a), model.predict(&b));
        let fa: Vec<f64> = (0..3).map(|k| pa.fn_total[0] * a.frames[0].n[k] + pa.ft[0][k]).collect();
        let fb: Vec<f64> = (0..3).map(|k| pb.fn_total[0] * b.frames[0].n[k] + pb.ft[0][k]).collect();
        let scale = fa.iter().map(|x| x.abs()).fold(0.0, common::nan_max);
        for k in 0..3 {
            prop_assert!((fa[k] + fb[k]).abs() <= 1e-9 * scale, "F(i,j) = -F(j,i): {fa:?} {fb:?}");
        }
        // rotation about z
        let (c, s) = (angle.cos(), angle.sin());
        let rot = |p: [f64; 3]| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]];
        let (ar, _) = contact_graphs(rot(dx), rot(v), rot(w), rot(h));
        let pr = model.predict(&ar);
        let fr: Vec<f64> = (0..3).map(|k| pr.fn_total[0] * ar.frames[0].n[k] + pr.ft[0][k]).collect();
        let want = rot([fa[0], fa[1], fa[2]]);
        for k in 0..3 {
            prop_assert!((fr[k] - want[k]).abs() <= 1e-7 * scale, "rotated force {fr:?} vs {want:?}");
        }
    }
}

/// A packing-like graph: a jittered 5 x 5 x 5 lattice of spheres of radius 0.5 mm whose lattice
/// neighbours overlap, with pseudo-random velocities, spins and histories.
fn lattice_graph(seed: u64) -> Graph {
    let mut u = uniform(seed);
    let mut rnd = move || u() - 0.5;
    let (n, r, a) = (5usize, 5e-4, 9.9e-4);
    let mut x = Vec::new();
    for p in 0..n * n * n {
        let (i, j, k) = (p % n, (p / n) % n, p / (n * n));
        x.push([i as f64 * a + 1e-5 * rnd(), j as f64 * a + 1e-5 * rnd(), k as f64 * a + 1e-5 * rnd()]);
    }
    let radius = vec![r; x.len()];
    let (mut ei, mut ej, mut rows, mut frames) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for p in 0..x.len() {
        for q in p + 1..x.len() {
            let s = PairState {
                xi: x[p], xj: x[q], vi: [rnd() * 1e-2, rnd() * 1e-2, rnd() * 1e-2], vj: [0.0; 3],
                omegai: [rnd(), rnd(), rnd()], omegaj: [rnd(), rnd(), rnd()], radi: r, radj: r, meff: 1e-6,
            };
            let sep = separation(&s.xi, &s.xj, r, r);
            if !sep.touching() {
                continue;
            }
            let g = contact_geometry(&s, &sep, GeometryNeeds::default());
            let h = [rnd() * 1e-6, rnd() * 1e-6, rnd() * 1e-6];
            let mut f = vec![0.0; 6];
            frames.push(edge_features(&g, Some(&h), 1e7 * g.reff * g.reff, OutputUnit::ForceScale, &mut f));
            rows.extend(f);
            ei.push(p as u32);
            ej.push(q as u32);
        }
    }
    let ne = ei.len();
    let node_x = node_features(x.len(), &ei, &ej, &radius, None);
    Graph { n_nodes: x.len(), edge_i: ei, edge_j: ej, edge_x: Array2::from_shape_vec((ne, 6), rows).unwrap(), node_x, frames, agg: None }
}

#[test]
fn the_network_on_a_receptive_field_gives_the_whole_graphs_outputs() {
    // the pair style predicts only on the receptive field of the contacts that can take a learned
    // force; those contacts must get exactly the forces of the whole graph, for every depth of
    // message passing, and the field must be smaller than the graph when few are eligible
    use lammps_gnn::model::receptive::receptive_field;
    let dir = scratch("model_file_receptive");
    let g = lattice_graph(7);
    let ne = g.edge_i.len();
    assert!(ne > 250, "{ne} contacts");
    for m in [0, 1, 2, 3] {
        for dtype in ["f64", "f32"] {
            let model = Model::load(&saved(&dir, m, dtype)).unwrap();
            let full = model.predict(&g);
            for (fraction, seed) in [(0.02, 1u64), (0.2, 2), (0.7, 3)] {
                let mut u = uniform(seed);
                let needed: Vec<bool> = (0..ne).map(|_| u() < fraction).collect();
                let part = model.predict_needed(&g, &needed);
                for k in 0..ne {
                    match part[k] {
                        Some((f, t)) => {
                            assert!(needed[k]);
                            assert_eq!(f.to_bits(), full.fn_total[k].to_bits(), "M = {m} {dtype}: edge {k} normal force");
                            for d in 0..3 {
                                assert_eq!(t[d].to_bits(), full.ft[k][d].to_bits(), "M = {m} {dtype}: edge {k} tangential force");
                            }
                        }
                        None => assert!(!needed[k], "M = {m}: edge {k} is needed but was not predicted"),
                    }
                }
                let field = receptive_field(&g, &needed, m).edges.len();
                let n_needed = needed.iter().filter(|&&n| n).count();
                if m <= 1 {
                    assert_eq!(field, n_needed, "M = {m}: the field of per-contact outputs is the contacts themselves");
                } else if m == 2 && fraction < 0.05 {
                    assert!(field < ne / 2, "M = {m}: {field} of {ne} edges for {n_needed} needed");
                }
            }
            assert!(model.predict_needed(&g, &vec![false; ne]).iter().all(|p| p.is_none()));
        }
    }
}

#[test]
fn model_files_are_written_with_the_mode_of_ordinary_files() {
    use std::os::unix::fs::PermissionsExt;
    let d = scratch("model_file_mode");
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o7777;
    // what the umask gives a file created the ordinary way (0644 under the usual 022)
    let reference = d.join("reference");
    std::fs::File::create(&reference).unwrap();
    let p = d.join("m.gnn");
    save_model(&p, &parts(1, "f32")).unwrap();
    assert_eq!(format!("{:o}", mode(&p)), format!("{:o}", mode(&reference)), "save_model");
    // rewritten in place (metrics, accuracy floor): the same mode, atomically, still a model
    let metrics = BTreeMap::from([("x".to_string(), 1.0)]);
    lammps_gnn::model::file::update_metrics(&p, &metrics).unwrap();
    assert_eq!(format!("{:o}", mode(&p)), format!("{:o}", mode(&reference)), "update_metrics");
    assert_eq!(Model::load(&p).unwrap().meta.metrics["x"], 1.0);
    let left: Vec<_> = std::fs::read_dir(&d).unwrap().flatten().map(|e| e.file_name()).filter(|n| n != "m.gnn" && n != "reference").collect();
    assert!(left.is_empty(), "no temporary file left: {left:?}");
}

/// Five lattice graphs (seeds `seed0`..) and all of them as one graph of more than one chunk of
/// the network (1024 rows).
fn lattice_graphs_and_batch(seed0: u64) -> (Vec<Graph>, Graph) {
    let graphs: Vec<Graph> = (0..5).map(|s| lattice_graph(seed0 + s)).collect();
    let big = lammps_gnn::model::graph::batch(&graphs.iter().collect::<Vec<_>>());
    assert!(big.edge_i.len() > 1024, "{} contacts: more than one chunk", big.edge_i.len());
    (graphs, big)
}

#[test]
fn the_per_contact_batch_gives_the_forces_of_the_graph_prediction() {
    // pair gnn runs a per-contact model on a batch filled contact by contact (normalised as it
    // goes, buffers kept from call to call); its forces must be those of Model::predict on the
    // same contacts, bit for bit, in both element types, serial or parallel, over several
    // chunks of the network and after a larger call (stale buffer contents must not leak in)
    use lammps_gnn::model::batch::ContactBatch;
    let dir = scratch("model_file_batch");
    let (graphs, big) = lattice_graphs_and_batch(20);
    for dtype in ["f64", "f32"] {
        let model = Model::load(&saved(&dir, 0, dtype)).unwrap();
        let mut b = ContactBatch::default();
        for (g, parallel) in [(&big, true), (&graphs[0], false), (&big, false), (&graphs[1], true)] {
            let want = model.predict(g);
            b.clear();
            for k in 0..g.edge_i.len() {
                assert_eq!(b.push(&model, g.edge_x.row(k).as_slice().unwrap()), k);
            }
            b.run(&model, parallel);
            for k in 0..g.edge_i.len() {
                let (f, t) = b.force(&model, k, &g.frames[k]);
                assert_eq!(f.to_bits(), want.fn_total[k].to_bits(), "{dtype}, parallel {parallel}: contact {k} normal force");
                for d in 0..3 {
                    assert_eq!(t[d].to_bits(), want.ft[k][d].to_bits(), "{dtype}, parallel {parallel}: contact {k} tangential force");
                }
            }
        }
    }
}

#[test]
fn the_graph_batch_gives_the_forces_of_the_receptive_field_prediction() {
    // pair gnn runs a message-passing model on a graph filled contact by contact, in buffers
    // kept from call to call, on the receptive field of the needed contacts with the last edge
    // update and the decoder on those alone; its forces must be those of Model::predict_needed
    // bit for bit: both element types, M = 1 to 3, serial or parallel, over several chunks of
    // the network, with senders, after larger calls (stale buffer contents must not leak in)
    use lammps_gnn::model::graph_batch::GraphBatch;
    let dir = scratch("model_file_graph_batch");
    let (graphs, big) = lattice_graphs_and_batch(40);
    // half of the edges of the big graph send no messages (a contact listed twice)
    let mut sent = big.clone();
    let mut u = uniform(99);
    let flags: Vec<bool> = (0..sent.edge_i.len()).map(|_| u() < 0.5).collect();
    let radius = vec![5e-4; sent.n_nodes];
    sent.node_x = node_features(sent.n_nodes, &sent.edge_i, &sent.edge_j, &radius, Some(&flags));
    sent.agg = Some(flags);
    let cases = [(&big, 1.0, true), (&graphs[0], 0.2, false), (&big, 0.7, false), (&sent, 0.9, true), (&sent, 0.05, false), (&big, 0.0, true), (&graphs[1], 0.5, true)];
    for m in [1, 2, 3] {
        for dtype in ["f64", "f32"] {
            let model = Model::load(&saved(&dir, m, dtype)).unwrap();
            let mut b = GraphBatch::default();
            for (case, &(g, fraction, parallel)) in cases.iter().enumerate() {
                let ne = g.edge_i.len();
                let mut u = uniform(case as u64 + 7);
                let needed: Vec<bool> = (0..ne).map(|_| u() < fraction).collect();
                let want = model.predict_needed(g, &needed);
                b.clear();
                for k in 0..ne {
                    let sends = g.agg.as_ref().is_none_or(|a| a[k]);
                    assert_eq!(b.push(g.edge_x.row(k).as_slice().unwrap(), g.edge_i[k], g.edge_j[k], sends, needed[k]), k);
                }
                b.run(&model, g.n_nodes, &vec![5e-4; g.n_nodes], parallel, None);
                for k in 0..ne {
                    let got = b.force(&model, k, &g.frames[k]);
                    match (got, want[k]) {
                        (None, None) => {}
                        (Some((f, t)), Some((fw, tw))) => {
                            assert_eq!(f.to_bits(), fw.to_bits(), "M = {m} {dtype}, case {case}: contact {k} normal force {f} against {fw}");
                            for d in 0..3 {
                                assert_eq!(t[d].to_bits(), tw[d].to_bits(), "M = {m} {dtype}, case {case}: contact {k} tangential force");
                            }
                        }
                        (got, want) => panic!("M = {m} {dtype}, case {case}: contact {k}: {got:?} against {want:?}"),
                    }
                }
            }
        }
    }
}
