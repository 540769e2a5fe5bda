//! The stability suite (`scripts/stability`, decks in lammps-inputs/stability/) in the real
//! LAMMPS with the real plugin: every case with pair granular, pair gnn none and pair gnn with
//! the small model trained here (the README's table is the same suite with the default model).
//!
//! Checked for every case and style: the run ends, every value stays finite, no atom is lost,
//! the momentum is conserved where no external force acts, pair gnn none prints pair granular's
//! thermo digit for digit, pair gnn warns once exactly when the timestep is above the stable
//! limit it computes, the contact crossing a periodic boundary ends as the one away from it, and
//! pair granular's long pile comes to rest. Pair granular itself must be stable in every case but
//! one: at 4 Rayleigh times the head-on impact creates energy (its restitution coefficient
//! exceeds 1), and the suite must say so; pair gnn none must then say the same.
//!
//! Whether a learned model has pair granular's outcome class is a property of the model, not of
//! the code: the README's table measures it for the default model. Here the small test model is
//! held to the properties every model must keep whatever its accuracy (finite values, no lost
//! atoms, momentum, the warning, the history across the boundary) and to pair granular's outcome
//! except where its case names another ([`learned_exception`]), with its accuracy floor off
//! (`load_floor no`): its floor trusts nothing, and the point is to run learned forces.
//!
//! The suite also runs with the implicit step (`--implicit 10`: gnn none and the model with
//! `implicit yes` at 10 times each case's timestep). Those styles must be stable in every case
//! without an external force, print no timestep warning, and keep every value finite and every
//! atom where a wall or gravity acts (those forces stay explicit, and at 10 times the step a wall
//! contact can gain energy: the README's table).
#![cfg(feature = "train")]

mod common;
use common::*;
use serde_json::Value;
use std::process::Command;

/// The outcome other than pair granular's that the small test model may have in a case, and
/// only there: above the stable timestep (the cases where pair gnn warns) a learned force is not
/// bound to dissipate, so an impact may gain energy; in the 1e5-step pile its accuracy floor is
/// off, and the weakest contacts run on forces it cannot get right (the README's pile), so the
/// pile need not come to rest. Everything else must end as it does with pair granular.
fn learned_exception(name: &str, flags: &Value) -> Option<&'static str> {
    if flags["dt_warn"] == true {
        Some("energy created")
    } else if name == "pile_long" {
        Some("kinetic energy grows")
    } else {
        None
    }
}

#[test]
fn stability_suite_every_case_every_style() {
    let model = tiny_model("stability_model");
    let out = scratch("stability");
    let readme = std::fs::read(root().join("README.md")).unwrap();
    let o = Command::new(root().join("scripts/stability"))
        .args(["--model", model.to_str().unwrap(), "--model-args", "load_floor no", "--out", out.to_str().unwrap(), "--jobs", "2", "--implicit", "10"])
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{text}");
    let res: Value = serde_json::from_str(&std::fs::read_to_string(out.join("stability.json")).unwrap()).unwrap();
    let cases = res["cases"].as_object().unwrap();
    assert_eq!(cases.len(), 20, "the whole suite ran");
    // the cases under an external force (a wall, gravity) are these; every other one is free
    let forced: Vec<&str> = cases.iter().filter(|(_, c)| c["flags"]["free"] != true).map(|(n, _)| n.as_str()).collect();
    assert_eq!(forced, ["impact10_wall", "impact50_wall", "pile_long"], "the cases with an external force");
    let learned = "gnn tiny";
    for (name, c) in cases {
        let st = c["styles"].as_object().unwrap();
        let g = &st["granular"];
        let want = if name == "stiff_dt4" { "energy created" } else { "stable" };
        assert_eq!(g["outcome"], want, "{name}: pair granular: {g}");
        assert_eq!(c["gnn_none_identical"], true, "{name}: pair gnn none prints pair granular's thermo");
        assert_eq!(c["dt_warning_ok"], true, "{name}: pair gnn warns once exactly above the stable limit: {c}");
        for (style, r) in st {
            let outcome = r["outcome"].as_str().unwrap();
            if outcome == "n/a" {
                assert!(name.ends_with("_2d") && style.starts_with(learned), "{name} {style}: only a 3D model on a 2D case is skipped");
                continue;
            }
            // granular and gnn none: the outcome asserted above and below; the learned style:
            // pair granular's, or the one exception its case allows (learned_exception); the
            // implicit styles: stable where no external force acts, no warning
            let implicit = style.ends_with(" implicit x10");
            if implicit {
                assert_eq!(r["dt_warnings"], 0, "{name} {style}: no explicit limit, no warning");
                if c["flags"]["free"] == true {
                    assert_eq!(outcome, "stable", "{name} {style}: {r}");
                }
            } else if style == learned {
                let allowed = learned_exception(name, &c["flags"]);
                assert!(outcome == g["outcome"] || Some(outcome) == allowed, "{name} {style}: {outcome} (pair granular: {}, allowed: {allowed:?}): {r}", g["outcome"]);
            }
            assert_eq!(r["finite"], true, "{name} {style}");
            assert_eq!(r["atoms_end"], r["atoms_start"], "{name} {style}: no atom lost");
            // every learned run (explicit and implicit) reports its final kinetic energy over
            // pair granular's; the analytic styles do not
            let gk = g["ke_end"].as_f64().unwrap();
            if style.starts_with(learned) && gk > 0.0 {
                let ratio = r["ke_end_over_granular"].as_f64().unwrap_or_else(|| panic!("{name} {style}: no KE ratio: {r}"));
                let want = r["ke_end"].as_f64().unwrap() / gk;
                assert!((ratio - want).abs() <= 1e-12 * want.abs(), "{name} {style}: KE ratio {ratio}, want {want}");
            } else {
                assert!(r["ke_end_over_granular"].is_null(), "{name} {style}: {r}");
            }
            // every case without an external force reports its momentum drift, and it is round-off
            if c["flags"]["free"] == true {
                let d = r["momentum_drift"].as_f64().unwrap_or_else(|| panic!("{name} {style}: no momentum drift reported: {r}"));
                assert!(d <= 1e-9, "{name} {style}: momentum drift {d}");
            } else {
                assert!(r["momentum_drift"].is_null(), "{name} {style}: a drift under an external force means nothing: {r}");
            }
            if name == "periodic_contact" {
                let d = r["history_deviation"].as_f64().unwrap();
                assert!(d <= 1e-9, "{name} {style}: the contact across the boundary ends {d} away from the reference");
            }
            if name == "pile_long" {
                assert_eq!(r["steps"], 100000);
                if style != learned && !implicit {
                    assert_eq!(r["ke_decays"], true, "{name} {style}: kinetic energy decays: {r}");
                }
            }
        }
        assert_eq!(st["gnn none"]["outcome"], g["outcome"], "{name}: pair gnn none has pair granular's outcome");
        assert!(st.contains_key("gnn none implicit x10") && st.contains_key("gnn tiny implicit x10"), "{name}: {:?}", st.keys());
    }
    // the timestep warning names the formula and the particle
    let log = std::fs::read_to_string(out.join("stiff_dt4/gnn_none/log.lammps")).unwrap();
    let w = log.lines().find(|l| l.starts_with("WARNING: Pair gnn: timestep")).unwrap();
    assert!(w.contains("4.00 times the stable limit of its contacts") && w.contains("Rayleigh time pi r sqrt(rho/G)/(0.1631 nu + 0.8766)"), "{w}");
    // the table goes into OUT; into the README only on request (--readme)
    assert!(out.join("stability.md").exists());
    assert!(std::fs::read(root().join("README.md")).unwrap() == readme, "the suite without --readme left README.md as it was");
}
