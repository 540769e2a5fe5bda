//! Bad input gets a clear LAMMPS `ERROR:` line naming the problem, never a crash.

mod common;
use common::*;

/// A small valid deck; `{ATOM_STYLE}`, `{COMM}`, `{STYLE}` and `{COEFF}` are substituted.
const TEMPLATE: &str = "
units si
atom_style {ATOM_STYLE}
atom_modify map array
lattice sc 1.0e-3
region box block 0 4 0 4 0 4
create_box 2 box
create_atoms 1 box
set type 1 type/fraction 2 0.5 7
{SET}
pair_style {STYLE}
pair_coeff 1 1 {COEFF}
pair_coeff 2 2 {COEFF2}
{COMM}
{FIX}
timestep 1e-6
run 10
";

const GOOD: &str = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";

struct Deck<'a> {
    atom_style: &'a str,
    comm: &'a str,
    style: &'a str,
    coeff: &'a str,
    coeff2: &'a str,
}

impl Default for Deck<'_> {
    fn default() -> Self {
        Deck { atom_style: "sphere", comm: "comm_modify vel yes", style: "gnn none", coeff: GOOD, coeff2: GOOD }
    }
}

fn deck_text(d: &Deck) -> String {
    let sphere = d.atom_style == "sphere";
    let set = if sphere { "set group all diameter 1.05e-3 density 2500" } else { "mass * 1.0" };
    let fix = if sphere { "fix 1 all nve/sphere" } else { "fix 1 all nve" };
    TEMPLATE
        .replace("{ATOM_STYLE}", d.atom_style)
        .replace("{SET}", set)
        .replace("{STYLE}", d.style)
        .replace("{COEFF}", d.coeff)
        .replace("{COEFF2}", d.coeff2)
        .replace("{COMM}", d.comm)
        .replace("{FIX}", fix)
}

fn run(name: &str, d: Deck) -> LammpsRun {
    run_deck_text(&scratch(name), &deck_text(&d), &[])
}

/// Asserts that the run failed with an ERROR line starting with `expected` (the text after it
/// is LAMMPS's source location).
fn assert_error(r: &LammpsRun, expected: &str) {
    assert!(!r.ok, "the run should fail:\n{}", r.output);
    let line = error_line(&r.output).unwrap_or_else(|| panic!("no ERROR line in:\n{}", r.output));
    assert!(line.starts_with(expected), "expected `{expected}`, got `{line}`");
    assert!(!r.output.contains("Segmentation fault") && !r.output.contains("panicked"), "{}", r.output);
}

#[test]
fn the_valid_deck_runs() {
    let r = run("valid", Deck::default());
    assert!(r.ok, "{}", r.output);
    assert!(r.output.contains("pair gnn: types 1 2: hertz/material"), "mixed pair logged:\n{}", r.output);
}

#[test]
fn two_particles_at_one_point_stop_the_run_naming_the_atom() {
    // LAMMPS's own pair granular runs on with NaN thermo; pair gnn stops at the first
    // non-finite position, velocity or spin, naming the atom ID, the step and the quantity
    let text = deck_text(&Deck::default()).replace(
        "set group all diameter 1.05e-3 density 2500",
        "create_atoms 1 single 1.0e-3 1.0e-3 1.0e-3 units box\nset group all diameter 1.05e-3 density 2500",
    );
    let r = run_deck_text(&scratch("same_point"), &text, &[]);
    assert!(!r.ok, "the run should fail:\n{}", r.output);
    let line = error_line(&r.output).unwrap_or_else(|| panic!("no ERROR line in:\n{}", r.output));
    let re_start = "ERROR on proc 0: Pair gnn compute at step ";
    assert!(line.starts_with(re_start) && line.contains(": atom ID ") && line.contains(" has a non-finite position (NaN, NaN, NaN)"), "{line}");
}

#[test]
fn wrong_atom_style() {
    let r = run("atom_style", Deck { atom_style: "atomic", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn requires atom_style sphere (per-atom radius, rmass and omega)");
}

#[test]
fn missing_comm_modify_vel_yes() {
    let r = run("comm_vel", Deck { comm: "", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn requires ghost atoms store velocity: add 'comm_modify vel yes'");
}

#[test]
fn negative_modulus() {
    let c = "hertz/material -1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
    let r = run("neg_modulus", Deck { coeff: c, ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: hertz/material normal model: Young's modulus E = -10000000 must be > 0");
}

#[test]
fn poisson_ratio_out_of_range() {
    let c = "hertz/material 1e7 0.5 0.7 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
    let r = run("poisson", Deck { coeff: c, ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: hertz/material normal model: Poisson's ratio nu = 0.7 must be in (-1, 0.5]");
}

#[test]
fn restitution_out_of_range() {
    let c = "hertz/material 1e7 1.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5";
    let r = run("restitution", Deck { coeff: c, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn pair_coeff: hertz/material normal model with coeff_restitution damping: restitution coefficient e = 1.5 must be in (0, 1]",
    );
}

#[test]
fn unknown_keyword() {
    let c = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5 stickiness 3";
    let r = run("keyword", Deck { coeff: c, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn pair_coeff: unknown keyword 'stickiness' (valid: damping, tangential, rolling, twisting, heat, limit_damping, synchronized_verlet, cutoff)",
    );
}

#[test]
fn unknown_and_unsupported_models() {
    let r = run("unknown_model", Deck { coeff: "hertz/plastic 1e7 0.5 tangential linear_nohistory 0 0", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: unknown normal model 'hertz/plastic' (valid: hooke, hertz, hertz/material, dmt, jkr)");
    let c = "hertz/material 1e7 0.5 0.3 damping mdr tangential mindlin NULL 1.0 0.5";
    let r = run("unsupported", Deck { coeff: c, ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: damping model 'mdr' is not supported by pair gnn yet (supported: ");
}

#[test]
fn rolling_and_twisting_coefficients_are_counted_and_checked() {
    let base = GOOD;
    let cases = [
        ("rolling sds 1e3 0.1", "sds rolling model needs 3 coefficients (k_roll, gamma_roll, mu_roll), got 2"),
        ("rolling sds -1e3 0.1 0.1", "sds rolling model: k_roll = -1000 must be >= 0"),
        ("rolling sds 1e3 -0.1 0.1", "sds rolling model: gamma_roll = -0.1 must be >= 0"),
        ("rolling sds 1e3 0.1 -0.1", "sds rolling model: mu_roll = -0.1 must be >= 0"),
        ("rolling sds 1e3 0.1 x", "sds: mu_roll = 'x' is not a number"),
        ("twisting sds 1e-5 1e-10", "sds twisting model needs 3 coefficients (k_twist, gamma_twist, mu_twist), got 2"),
        ("twisting sds -1e-5 1e-10 1e-5", "sds twisting model: k_twist = -0.00001 must be >= 0"),
        ("twisting sds 1e-5 1e-10 -1e-5", "sds twisting model: mu_twist = -0.00001 must be >= 0"),
        ("rolling bristles 1 2 3", "unknown rolling model 'bristles' (valid: none, sds)"),
        ("twisting sds 1e-5 1e-10 1e-5 twisting spring", "unknown twisting model 'spring' (valid: none, marshall, sds)"),
    ];
    for (k, (extra, message)) in cases.iter().enumerate() {
        let c = format!("{base} {extra}");
        let r = run(&format!("roll_twist_{k}"), Deck { coeff: &c, ..Default::default() });
        assert_error(&r, &format!("ERROR: Pair gnn pair_coeff: {message}"));
    }
    // the rolling slot must name the same model on both types for the pair 1 2 to be mixed
    let c = format!("{base} rolling sds 1e3 0.1 0.1");
    let r = run("roll_mixing", Deck { coeff: &c, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn init: granular models of types 1 and 2 differ in the rolling slot (sds vs none) and cannot be mixed: set pair_coeff 1 2 explicitly",
    );
}

#[test]
fn heat_models_count_and_check_their_coefficients() {
    let cases = [
        ("heat radius", "radius heat model needs 1 coefficients (conductivity), got 0"),
        ("heat area", "area heat model needs 1 coefficients (heat transfer coefficient), got 0"),
        ("heat radius -2", "radius heat model: conductivity = -2 must be >= 0"),
        ("heat area -1e4", "area heat model: heat transfer coefficient = -10000 must be >= 0"),
        ("heat area x", "area: heat transfer coefficient = 'x' is not a number"),
        ("heat conduction 1", "unknown heat model 'conduction' (valid: none, radius, area)"),
        ("heat", "missing heat model name after 'heat' (valid: none, radius, area)"),
    ];
    for (k, (extra, message)) in cases.iter().enumerate() {
        let c = format!("{GOOD} {extra}");
        let r = run(&format!("heat_coeff_{k}"), Deck { coeff: &c, coeff2: &c, ..Default::default() });
        assert_error(&r, &format!("ERROR: Pair gnn pair_coeff: {message}"));
    }
    // the heat slot must name the same model on both types for the pair 1 2 to be mixed
    let c = format!("{GOOD} heat area 1e4");
    let r = run("heat_mixing", Deck { coeff: &c, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn init: granular models of types 1 and 2 differ in the heat slot (area vs none) and cannot be mixed: set pair_coeff 1 2 explicitly",
    );
}

/// The template deck with heat models on both types, `props` (a fix property/atom line or
/// nothing) and fix heat/flow.
fn heat_deck(heat: &str, props: &str) -> String {
    let c = format!("{GOOD} {heat}");
    deck_text(&Deck { coeff: &c, coeff2: &c, ..Default::default() })
        .replace("timestep 1e-6", &format!("{props}\nfix conduct all heat/flow constant 1.0\ntimestep 1e-6"))
}

#[test]
fn heat_needs_the_per_atom_temperature_and_heatflow() {
    let need = |what: &str| {
        format!("ERROR: Pair gnn: heat conduction requires the per-atom {what} property: add 'fix ID all property/atom temperature heatflow' (and fix heat/flow)")
    };
    for heat in ["heat radius 1.0", "heat area 1e4"] {
        let r = run_deck_text(&scratch("heat_no_props"), &heat_deck(heat, ""), &[]);
        assert_error(&r, &need("temperature"));
        let r = run_deck_text(&scratch("heat_no_heatflow"), &heat_deck(heat, "fix props all property/atom temperature"), &[]);
        assert_error(&r, &need("heatflow"));
        let r = run_deck_text(&scratch("heat_props"), &heat_deck(heat, "fix props all property/atom temperature heatflow"), &[]);
        assert!(r.ok, "{heat} with the per-atom properties runs:\n{}", r.output);
    }
    // heat none conducts nothing and needs neither (pair granular asks for them all the same)
    let text = deck_text(&Deck { coeff: &format!("{GOOD} heat none"), coeff2: &format!("{GOOD} heat none"), ..Default::default() });
    let r = run_deck_text(&scratch("heat_none"), &text, &[]);
    assert!(r.ok, "heat none without the per-atom properties runs:\n{}", r.output);
}

#[test]
fn mindlin_variants_check_their_coefficients() {
    let cases = [
        ("hooke 1000 0.5 tangential mindlin_rescale NULL 1.0 0.5", "mindlin_rescale tangential model with k_t = NULL needs a normal model with material properties (hertz/material, dmt, jkr), not hooke"),
        ("hooke 1000 0.5 tangential mindlin/force -1e6 1.0 0.5", "mindlin/force tangential model: k_t = -1000000 must be >= 0"),
        ("hooke 1000 0.5 tangential mindlin_rescale/force 1e6 -1.0 0.5", "mindlin_rescale/force tangential model: x_gamma_t = -1 must be >= 0"),
        ("hooke 1000 0.5 tangential mindlin_rescale 1e6 1.0", "mindlin_rescale tangential model needs 3 coefficients (k_t, x_gamma_t, mu), got 2"),
        // as pair granular: "Cannot use synchronized verlet with a non-synchronized tangential model"
        ("hooke 1000 0.5 tangential linear_nohistory 0.5 0.5 synchronized_verlet", "synchronized_verlet needs a tangential model with history that supports it (linear_history, mindlin, mindlin_rescale, mindlin/force, mindlin_rescale/force), not linear_nohistory"),
        ("hooke 1000 0.5 tangential mindlin/liggghts 1e6 1.0 0.5 synchronized_verlet", "synchronized_verlet needs a tangential model with history that supports it (linear_history, mindlin, mindlin_rescale, mindlin/force, mindlin_rescale/force), not mindlin/liggghts"),
    ];
    for (k, (c, message)) in cases.iter().enumerate() {
        let r = run(&format!("mindlin_variant_{k}"), Deck { coeff: c, ..Default::default() });
        assert_error(&r, &format!("ERROR: Pair gnn pair_coeff: {message}"));
    }
}

#[test]
fn missing_tangential_model_and_short_coefficients() {
    let r = run("no_tangential", Deck { coeff: "hooke 1000 0.5", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: a tangential model is required");
    let r = run("short", Deck { coeff: "hooke 1000", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: hooke normal model needs 2 coefficients (k_n, damping coefficient), got 1");
}

#[test]
fn mindlin_null_needs_material_properties() {
    let r = run("mindlin_null", Deck { coeff: "hooke 1000 0.5 tangential mindlin NULL 1.0 0.5", ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn pair_coeff: mindlin tangential model with k_t = NULL needs a normal model with material properties (hertz/material, dmt, jkr), not hooke",
    );
}

#[test]
fn cohesive_normal_models_name_their_bad_coefficients() {
    let cases = [
        ("jkr_short", "jkr 1e7 0.5 0.3", "jkr normal model needs 4 coefficients (Young's modulus E, damping coefficient, Poisson's ratio nu, cohesion gamma), got 3"),
        ("dmt_short", "dmt 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5", "dmt: cohesion gamma = 'tangential' is not a number"),
        ("jkr_gamma", "jkr 1e7 0.5 0.3 -0.1 tangential mindlin NULL 1.0 0.5", "jkr normal model: cohesion gamma = -0.1 must be >= 0"),
        ("dmt_modulus", "dmt -1e7 0.5 0.3 0.1 tangential mindlin NULL 1.0 0.5", "dmt normal model: Young's modulus E = -10000000 must be > 0"),
        ("jkr_poisson", "jkr 1e7 0.5 0.7 0.1 tangential mindlin NULL 1.0 0.5", "jkr normal model: Poisson's ratio nu = 0.7 must be in (-1, 0.5]"),
        ("jkr_damping", "jkr 1e7 -0.5 0.3 0.1 tangential mindlin NULL 1.0 0.5", "jkr normal model: damping coefficient = -0.5 must be >= 0"),
        // pair granular refuses these with a cohesive normal model (allow_cohesion, limit_damping)
        ("jkr_tsuji", "jkr 1e7 0.5 0.3 0.1 damping tsuji tangential mindlin NULL 1.0 0.5", "tsuji damping cannot be used with a cohesive normal model (jkr)"),
        ("dmt_cr", "dmt 1e7 0.5 0.3 0.1 damping coeff_restitution tangential mindlin NULL 1.0 0.5", "coeff_restitution damping cannot be used with a cohesive normal model (dmt)"),
        ("jkr_limit", "jkr 1e7 0.5 0.3 0.1 tangential mindlin NULL 1.0 0.5 limit_damping", "limit_damping cannot be used with a cohesive normal model (jkr)"),
    ];
    for (name, c, msg) in cases {
        let r = run(name, Deck { coeff: c, ..Default::default() });
        assert_error(&r, &format!("ERROR: Pair gnn pair_coeff: {msg}"));
    }
}

#[test]
fn models_that_cannot_be_mixed() {
    let c2 = "hooke 1000 0.5 damping mass_velocity tangential linear_history 300 0.5 0.5";
    let r = run("mixing", Deck { coeff2: c2, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn init: granular models of types 1 and 2 differ in the normal slot (hertz/material vs hooke) and cannot be mixed: set pair_coeff 1 2 explicitly",
    );
}

#[test]
fn missing_empty_and_foreign_model_files_are_refused_clearly() {
    let r = run("model_missing", Deck { style: "gnn model.gnn", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn model: model.gnn: cannot read model file: No such file or directory");
    let dir = scratch("model_empty");
    std::fs::write(dir.join("empty.gnn"), b"").unwrap();
    let r = run_deck_text(&dir, &deck_text(&Deck { style: "gnn empty.gnn", ..Default::default() }), &[]);
    assert_error(&r, "ERROR: Pair gnn model: empty.gnn: model file is empty");
    let dir = scratch("model_foreign");
    std::fs::write(dir.join("deck.gnn"), TEMPLATE).unwrap();
    let r = run_deck_text(&dir, &deck_text(&Deck { style: "gnn deck.gnn", ..Default::default() }), &[]);
    assert_error(&r, "ERROR: Pair gnn model: deck.gnn: not a valid model file (truncated or corrupt safetensors");
}

#[test]
fn gnn_none_takes_only_the_cutoff_and_implicit_keywords() {
    let r = run("none_keyword", Deck { style: "gnn none margin 0.1", ..Default::default() });
    assert_error(&r, "ERROR: Illegal pair_style gnn command: unknown keyword 'margin' for gnn none (valid: cutoff, implicit, implicit_tol, implicit_iter, implicit_damping, implicit_filter, implicit_friction)");
}

#[test]
fn plugin_load_by_path_works_without_the_plugin_path() {
    let dir = scratch("plugin_load");
    let text = format!("plugin load {}\n{}", plugin_dir().join("gnnplugin.so").display(), deck_text(&Deck::default()));
    let deck = dir.join("in.test");
    std::fs::write(&deck, text).unwrap();
    let out = std::process::Command::new(lmp())
        .current_dir(&dir)
        .args(["-in", "in.test", "-log", "none", "-nocite"])
        .env_remove("LAMMPS_PLUGIN_PATH")
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{s}");
    assert!(s.contains("Loading plugin: learned (GNN) granular contact model"), "{s}");
}

/// The plugin loads the library beside it (DT_RPATH $ORIGIN, searched before LD_LIBRARY_PATH),
/// not another liblammps_gnn.so that comes first on LD_LIBRARY_PATH: there a broken one (cargo
/// test puts its own target folders, with their builds of the library, on that path; a user may
/// have an older build on it).
#[test]
fn the_plugin_loads_its_own_library_whatever_ld_library_path_holds() {
    let dir = scratch("plugin_own_library");
    let decoy = dir.join("decoy");
    std::fs::create_dir_all(&decoy).unwrap();
    std::fs::write(decoy.join("liblammps_gnn.so"), b"not a library").unwrap();
    let path = std::env::var("LD_LIBRARY_PATH").map_or(decoy.display().to_string(), |p| format!("{}:{p}", decoy.display()));
    std::fs::write(dir.join("in.test"), deck_text(&Deck::default())).unwrap();
    let out = lammps_command(1, &dir, &dir.join("in.test"), &[]).env("LD_LIBRARY_PATH", path).output().unwrap();
    let s = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{s}");
    assert!(s.contains("Loaded 1 plugins"), "{s}");
}

#[test]
fn classic_laws_name_bad_arguments() {
    let r = run("classic_count", Deck { coeff: "classic/hooke 300 NULL 1e4 NULL 0.5", coeff2: "classic/hooke 300 NULL 1e4 NULL 0.5", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: classic/hooke needs 6 or 7 arguments (kn kt gamma_n gamma_t xmu dampflag [limit_damping]), got 5");
    let c = "classic/hooke/history 300 NULL 1e4 NULL 0.5 2";
    let r = run("classic_dampflag", Deck { coeff: c, coeff2: c, ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: classic/hooke/history: dampflag = '2' must be 0 or 1");
    let c = "classic/hertz/history -1e8 NULL 2e7 NULL 0.5 1";
    let r = run("classic_negative", Deck { coeff: c, coeff2: c, ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: classic/hertz/history: kn = -100000000 must be >= 0");
    let c = "classic/hooke 300 NULL 1e4 -5 0.5 1";
    let r = run("classic_negative_gammat", Deck { coeff: c, coeff2: c, ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn pair_coeff: classic/hooke: gamma_t = -5 must be >= 0");
    let c = "classic/hooke 300 NULL 1e4 NULL 0.5 1 tangential linear_history 85 0.5 0.5";
    let r = run("classic_slots", Deck { coeff: c, coeff2: c, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn pair_coeff: classic/hooke is a whole contact model: 'tangential' cannot follow it (it takes kn kt gamma_n gamma_t xmu dampflag [limit_damping] only)",
    );
}

#[test]
fn classic_laws_mix_only_with_the_same_law() {
    let c = "classic/hooke/history 300 NULL 1e4 NULL 0.5 1";
    let r = run("classic_mix_granular", Deck { coeff: c, ..Default::default() });
    assert_error(
        &r,
        "ERROR: Pair gnn init: types 1 and 2 have different laws ('classic/hooke/history 300 NULL 10000 NULL 0.5 1' vs a pair granular model); \
         a classic law mixes only with the same law: set pair_coeff 1 2 explicitly",
    );
    let r = run("classic_mix_other", Deck { coeff: c, coeff2: "classic/hooke/history 400 NULL 1e4 NULL 0.5 1", ..Default::default() });
    assert_error(&r, "ERROR: Pair gnn init: types 1 and 2 have different laws ('classic/hooke/history 300 NULL 10000 NULL 0.5 1' vs 'classic/hooke/history 400 NULL 10000 NULL 0.5 1')");
    // the same law mixes into itself, and an explicit pair_coeff 1 2 may set any law
    let r = run("classic_mix_same", Deck { coeff: c, coeff2: c, ..Default::default() });
    assert!(r.ok, "{}", r.output);
    assert!(r.output.contains("pair gnn: types 1 2: classic/hooke/history 300 NULL 10000 NULL 0.5 1 (mixed)"), "{}", r.output);
    let text = deck_text(&Deck { coeff: c, coeff2: GOOD, ..Default::default() }).replace("{COMM}", "").replace(
        "comm_modify vel yes",
        "pair_coeff 1 2 classic/hertz/history 1e8 NULL 2e7 NULL 0.5 1\ncomm_modify vel yes",
    );
    let r = run_deck_text(&scratch("classic_explicit"), &text, &[]);
    assert!(r.ok, "{}", r.output);
    assert!(r.output.contains("pair gnn: types 1 2: classic/hertz/history 100000000 NULL 20000000 NULL 0.5 1\n"), "{}", r.output);
}

#[test]
fn classic_hertz_needs_units_without_pressure_conversion() {
    let c = "classic/hertz/history 1e8 NULL 2e7 NULL 0.5 1";
    let text = deck_text(&Deck { coeff: c, coeff2: c, ..Default::default() }).replace("units si", "units metal");
    let r = run_deck_text(&scratch("classic_units"), &text, &[]);
    assert_error(
        &r,
        "ERROR: Pair gnn model: types 1 1: classic/hertz/history in units metal is not supported (gran/hertz/history converts kn and kt by nktv2p there); \
         use units lj, si, cgs, micro or nano",
    );
}

/// A fix that migrates atoms in its pre_exchange (fix balance) defined before pair gnn would move
/// atoms away from the history's list entries before they are stored: refused, naming the fix,
/// as LAMMPS refuses it for pair granular.
#[test]
fn history_model_after_fix_balance() {
    let text = deck_text(&Deck::default()).replace("pair_style gnn none", "fix bal all balance 100 1.0 shift xyz 5 1.1\npair_style gnn none");
    let r = run_deck_text(&scratch("after_balance"), &text, &[]);
    assert_error(&r, "ERROR: Pair gnn with contact history must be defined before fix bal balance, which migrates atoms in pre_exchange");
}

/// Fix gnn/history is pair gnn's own: a deck that names it gets an error, not a fix that does
/// nothing.
#[test]
fn fix_gnn_history_by_hand() {
    let text = deck_text(&Deck::default()).replace("pair_style gnn none", "fix h all gnn/history 3\npair_style gnn none");
    let r = run_deck_text(&scratch("fix_by_hand"), &text, &[]);
    assert_error(&r, "ERROR: Fix gnn/history is created and used by pair gnn; it cannot be used on its own");
}

/// A cutoff (global or per type pair) that reaches more than three widths of a periodic box
/// with the skin would make millions of ghost copies of each atom (LAMMPS builds them without
/// a word, for pair granular too, until memory or time runs out): refused at init, naming the
/// range and where it comes from (a cutoff, or the particles' diameters), the axis and the
/// width. Within three widths, or across a box that is not periodic, it runs.
#[test]
fn a_cutoff_of_many_periodic_box_widths_is_refused() {
    // the deck's box is 4 mm wide, periodic, and units si give a skin of 1 mm; without the
    // check a deck hangs while LAMMPS builds its ghosts, hence the time limit
    let bounded = |name: &str, text: String| {
        let b = run_deck_for_a_minute(name, &text);
        assert!(!b.timed_out, "still running after 60 s:\n{}", b.output);
        LammpsRun { ok: b.code == Some(0), output: b.output }
    };
    let deck = |style: &str, coeff: &str| deck_text(&Deck { style, coeff, ..Default::default() });
    let r = bounded("reach_global", deck("gnn none cutoff 0.5", GOOD));
    assert_error(
        &r,
        "ERROR: Pair gnn init: the cutoff: the interaction range 0.5 plus the skin 0.001 is 125 widths of the periodic box in x (width 0.004): \
         LAMMPS would make about 1.6e7 ghost copies of each atom",
    );
    let r = bounded("reach_pair", deck("gnn none", &format!("{GOOD} cutoff 0.02")));
    assert_error(&r, "ERROR: Pair gnn init: types 1 1: the interaction range 0.02 plus the skin 0.001 is 5.25 widths of the periodic box in x");
    // spheres of 20 mm in the 4 mm box, without a cutoff keyword
    let r = bounded("reach_radii", deck("gnn none", GOOD).replace("diameter 1.05e-3", "diameter 0.02"));
    assert_error(
        &r,
        "ERROR: Pair gnn init: types 1 1: the largest contact distance of their particles, 0.02, plus the skin 0.001 is 5.25 widths of the periodic box in x",
    );
    assert!(r.output.contains("check the diameters (set, create_atoms, read_data) against the box"), "{}", r.output);
    // a skin of 0.5 m
    let r = bounded("reach_skin", deck("gnn none", GOOD).replace("timestep", "neighbor 0.5 bin\ntimestep"));
    assert_error(&r, "ERROR: Pair gnn init: types 1 1: the largest contact distance of their particles, 0.00105, plus the skin 0.5 is 125 widths");
    assert!(r.output.contains("most of it is the neighbour skin: set a smaller one (neighbor command)"), "{}", r.output);
    let r = bounded("reach_within", deck("gnn none cutoff 0.0105", GOOD));
    assert!(r.ok, "{}", r.output);
    let r = bounded("reach_not_periodic", deck("gnn none cutoff 0.5", GOOD).replace("atom_style", "boundary f f f\natom_style"));
    assert!(r.ok, "{}", r.output);
    let r = bounded("reach_z_periodic", deck("gnn none cutoff 0.5", GOOD).replace("atom_style", "boundary f f p\natom_style"));
    assert_error(&r, "ERROR: Pair gnn init: the cutoff: the interaction range 0.5 plus the skin 0.001 is 125 widths of the periodic box in z (width 0.004): LAMMPS would make about 2.5e2 ghost copies");
}

/// Runs `text` as a deck on one rank in the scratch folder `name`, killed after 60 s.
fn run_deck_for_a_minute(name: &str, text: &str) -> Bounded {
    let dir = scratch(name);
    std::fs::write(dir.join("in.test"), text).unwrap();
    run_bounded(&mut lammps_command(1, &dir, &dir.join("in.test"), &[]), std::time::Duration::from_secs(60))
}

/// Runs `text` as a deck in the scratch folder `name` for at most 60 s: it must end, by itself,
/// without a panic or a segmentation fault, and with an ERROR line if it fails. `what` (the
/// deck's words that vary) goes into the failure's message with the output.
fn run_or_stop_with_an_error_line(name: &str, text: &str, what: &str) -> Result<(), proptest::test_runner::TestCaseError> {
    let b = run_deck_for_a_minute(name, text);
    let shown = format!("{what}\n{}", b.output);
    proptest::prop_assert!(!b.timed_out, "still running after 60 s: {}", shown);
    proptest::prop_assert!(b.code.is_some(), "killed by a signal: {}", shown);
    proptest::prop_assert!(!b.output.contains("panicked") && !b.output.contains("Segmentation fault"), "{}", shown);
    if b.code != Some(0) {
        proptest::prop_assert!(error_line(&b.output).is_some(), "a failed run without an ERROR line: {}", shown);
    }
    Ok(())
}

/// Keywords of `pair_style gnn MODEL` (and one that is none), values of every kind, and words
/// of a pair_coeff line, for the property below.
const STYLE_WORDS: [&str; 20] = ["cutoff", "implicit", "implicit_tol", "implicit_iter", "implicit_damping", "implicit_filter", "implicit_friction", "margin", "coulomb_tol", "max_ratio", "shadow", "load_floor", "blend", "blend_floor", "slip", "slip_band", "threads", "warn_fraction", "frobnicate", "none"];
const VALUES: [&str; 14] = ["0", "-1", "nan", "inf", "1e999", "yes", "no", "x", "0.5", "2", "1e-3", "1.5", "7", "*"];
const COEFF_WORDS: [&str; 17] = ["damping", "cutoff", "tangential", "rolling", "twisting", "heat", "limit_damping", "mindlin", "sds", "tsuji", "hooke", "hertz", "dmt", "jkr", "NULL", "linear_history", "coeff_restitution"];

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(std::env::var("GNN_DECK_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(40)))]

    /// A deck with random keywords and values on `pair_style gnn MODEL` (the shipped m0) and a
    /// mutated pair_coeff line (words dropped, replaced by values, keywords put in) runs, or
    /// stops with an ERROR line; never a crash, a panic or a hang (60 s).
    #[test]
    fn random_pair_style_and_pair_coeff_words_run_or_stop_with_an_error_line(
        keywords in proptest::collection::vec((0usize..STYLE_WORDS.len(), 0usize..VALUES.len(), 0u8..8), 0..4),
        edits in proptest::collection::vec((0usize..32, 0u8..3, 0usize..64), 0..3),
    ) {
        let model = root().join("lammps-inputs/models/m0.gnn");
        let mut style = format!("gnn {}", model.display());
        for (k, v, how) in &keywords {
            style += &format!(" {}", STYLE_WORDS[*k]);
            if *how > 0 {
                // mostly a keyword with a value, sometimes one without
                style += &format!(" {}", VALUES[*v]);
            }
        }
        let mut coeff: Vec<String> = GOOD.split_whitespace().map(String::from).collect();
        for (at, what, pick) in &edits {
            let k = at % (coeff.len() + 1);
            match what {
                0 if k < coeff.len() => drop(coeff.remove(k)),
                1 if k < coeff.len() => coeff[k] = VALUES[pick % VALUES.len()].to_string(),
                _ => coeff.insert(k, COEFF_WORDS[pick % COEFF_WORDS.len()].to_string()),
            }
        }
        let coeff = coeff.join(" ");
        let text = deck_text(&Deck { style: &style, coeff: &coeff, ..Default::default() });
        run_or_stop_with_an_error_line("random_deck_words", &text, &format!("pair_style {style}\npair_coeff 1 1 {coeff}"))?;
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(std::env::var("GNN_SCENE_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(20)))]

    /// A deck with a random box (lattice spacing S, 4 S wide, each boundary periodic, fixed or
    /// shrink-wrapped), sphere diameters from half of S to 20 S, a random neighbour skin and a
    /// random cutoff (none, or 0.5 S to 100 S), with pair gnn none or the shipped m0: it runs, or
    /// stops with an ERROR line; never a crash, a panic or a hang (60 s). Ranges of many box
    /// widths were a hang before the reach check.
    #[test]
    fn random_boxes_diameters_skins_and_cutoffs_run_or_stop_with_an_error_line(
        spacing in proptest::sample::select(vec![5e-4, 1e-3, 2e-3]),
        boundary in proptest::collection::vec(proptest::sample::select(vec!["p", "f", "s"]), 3),
        diameter in proptest::sample::select(vec![0.5, 1.05, 1.5, 3.0, 20.0]),
        skin in proptest::sample::select(vec![None, Some(1e-5), Some(1e-3), Some(1e-2), Some(0.5)]),
        cutoff in proptest::sample::select(vec![None, Some(0.5), Some(2.0), Some(10.0), Some(100.0)]),
        learned in proptest::bool::ANY,
    ) {
        let model = root().join("lammps-inputs/models/m0.gnn");
        let mut style = if learned { format!("gnn {}", model.display()) } else { "gnn none".to_string() };
        if let Some(c) = cutoff {
            style += &format!(" cutoff {}", c * spacing);
        }
        let mut text = deck_text(&Deck { style: &style, ..Default::default() })
            .replace("lattice sc 1.0e-3", &format!("lattice sc {spacing}"))
            .replace("diameter 1.05e-3", &format!("diameter {}", diameter * spacing))
            .replace("atom_style", &format!("boundary {}\natom_style", boundary.join(" ")));
        if let Some(s) = skin {
            text = text.replace("timestep", &format!("neighbor {s} bin\ntimestep"));
        }
        run_or_stop_with_an_error_line("random_scene", &text, &text)?;
    }
}
