//! Cross-check against the real LIGGGHTS 3.8 (Debian's `liggghts`, installed by
//! scripts/setup.sh): `scripts/crosscheck` runs binary impacts in LIGGGHTS
//! (`pair_style gran model hertz tangential history`) and in LAMMPS (pair granular and pair gnn
//! none with `hertz/material ... damping coeff_restitution tangential mindlin NULL x_gamma_t mu`,
//! the mapping documented in scripts/gnndata/crosscheck.py).
//!
//! Head-on impacts, E 70 GPa and 10 MPa, 0.01 to 1 m/s, restitution 0.5 to 0.95: restitution
//! coefficient and contact duration agree to 1e-6 (the mapping makes the normal models the same
//! law). Oblique impacts with the tangential damping off in both codes: the spin after the impact
//! agrees to 1e-6 when the contact slides and to 1% when it sticks (LAMMPS's relative velocity at
//! the contact takes the spins with the full radii as levers, LIGGGHTS's with R - delta/2). With
//! the tangential damping on, pair granular differs by a few percent, because LAMMPS caps the
//! spring plus the damping at mu |F_n| and LIGGGHTS only the spring: no pair granular parameter
//! removes that, so it is reported by the script, not held to a bar here. Pair gnn none with
//! `tangential mindlin/liggghts` (LIGGGHTS's friction law, implemented in the library) must agree
//! with LIGGGHTS to 1e-6 in every impact, damped or not.
//!
//! Compression (300 spheres to strain 0.005, LIGGGHTS's `fix deform` twin of the training
//! scene): pair granular follows LIGGGHTS's axial stress within 5% (the bar) with the same
//! coordination and NPMNCF pattern; pair gnn none is pair granular; pair gnn none with
//! LIGGGHTS's friction law is within the same bars.

mod common;
use common::*;
use serde_json::Value;
use std::process::Command;

/// The script's key of pair gnn none with `tangential mindlin/liggghts`.
const LIGGGHTS_LAW: &str = "gnn none mindlin/liggghts";

#[test]
fn binary_impacts_agree_with_liggghts() {
    let out = scratch("crosscheck");
    let o = Command::new(root().join("scripts/crosscheck"))
        .args(["--model", "none", "--out", out.to_str().unwrap(), "--n", "300", "--strain", "0.005"])
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{text}");
    let res: Value = serde_json::from_str(&std::fs::read_to_string(out.join("crosscheck.json")).unwrap()).unwrap();
    let head_on = res["head_on"].as_array().unwrap();
    assert_eq!(head_on.len(), 30, "2 moduli x 3 speeds x 5 restitution coefficients");
    for r in head_on {
        let l = &r["codes"]["liggghts"];
        let e = r["case"]["e"].as_f64().unwrap();
        // LIGGGHTS itself reproduces the requested restitution to the time-step resolution
        assert!((l["restitution"].as_f64().unwrap() - e).abs() < 1e-3, "{r}");
        for code in ["granular", "gnn none", LIGGGHTS_LAW] {
            let m = &r["codes"][code];
            assert!(m["restitution_rel_diff"].as_f64().unwrap() <= 1e-6, "{code}: {r}");
            assert!(m["contact_time_rel_diff"].as_f64().unwrap() <= 1e-6, "{code}: {r}");
        }
    }
    assert!(!res["oblique_undamped"].as_array().unwrap().is_empty() && !res["oblique"].as_array().unwrap().is_empty(), "oblique impacts ran: {res}");
    for r in res["oblique_undamped"].as_array().unwrap() {
        let bar = if r["case"]["regime"] == "sliding" { 1e-6 } else { 1e-2 };
        assert!(r["codes"]["liggghts"]["spin1"].as_f64().unwrap().abs() > 1.0, "the impact spins the spheres: {r}");
        for code in ["granular", "gnn none"] {
            assert!(r["codes"][code]["spin_rel_diff"].as_f64().unwrap() <= bar, "{code}: {r}");
        }
        assert!(r["codes"][LIGGGHTS_LAW]["spin_rel_diff"].as_f64().unwrap() <= 1e-6, "LIGGGHTS's own law, undamped: {r}");
    }
    for r in res["oblique"].as_array().unwrap() {
        assert_eq!(r["codes"]["granular"]["spin1"], r["codes"]["gnn none"]["spin1"], "pair gnn none is pair granular: {r}");
        assert!(r["codes"]["liggghts"]["spin1"].as_f64().unwrap().abs() > 1.0, "the impact spins the spheres: {r}");
        assert!(r["codes"][LIGGGHTS_LAW]["spin_rel_diff"].as_f64().unwrap() <= 1e-6, "LIGGGHTS's own law, damped: {r}");
    }
    let c = &res["compression"]["codes"];
    let g = &c["granular"];
    assert!(g["stress"]["max_rel"].as_f64().unwrap() <= 0.05, "stress-strain within 5% of LIGGGHTS: {g}");
    assert_eq!(g["stress"]["finite"], true);
    assert!(g["coordination_max_abs_dev"].as_f64().unwrap() <= 0.1, "coordination: {g}");
    assert!(!g["npmncf_pearson"].as_array().unwrap().is_empty(), "NPMNCF of every snapshot: {g}");
    assert!(g["npmncf_pearson"].as_array().unwrap().iter().all(|p| p.as_f64().unwrap() >= 0.99), "NPMNCF: {g}");
    assert!(c["liggghts"]["contacts_end"].as_i64().unwrap() > 300, "a contact network: {}", c["liggghts"]);
    assert_eq!(c["gnn none"]["final_axial_stress"], g["final_axial_stress"], "pair gnn none is pair granular");
    assert_eq!(c["gnn none"]["position_max_dev_diam"], g["position_max_dev_diam"]);
    let l = &c[LIGGGHTS_LAW];
    assert!(l["stress"]["max_rel"].as_f64().unwrap() <= 0.05, "LIGGGHTS's law, stress-strain: {l}");
    assert_eq!(l["npmncf_pearson"].as_array().unwrap().len(), g["npmncf_pearson"].as_array().unwrap().len(), "NPMNCF of every snapshot: {l}");
    assert!(l["npmncf_pearson"].as_array().unwrap().iter().all(|p| p.as_f64().unwrap() >= 0.99), "NPMNCF: {l}");
}
