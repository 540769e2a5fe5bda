//! `pair_style gnn none` against `pair_style granular` on the kinds of scene of LAMMPS's granular
//! example decks (issue 19): examples/pour (in.pour, in.pour.2d, in.pour.2d.molecule) and
//! examples/granregion (in.granregion.box, .funnel, .mixer), which use the classic gran/* pair
//! styles. Our own decks (lammps-inputs/parity/in.example_*) use the same LAMMPS features with an
//! equivalent pair_style granular law, shortened to seconds; examples/granular/in.pour.drum is
//! lammps-inputs/parity/in.drum (tests/lammps_history.rs).
//!
//! Each test runs its deck with pair granular and with pair gnn none (the same pair_coeff line)
//! and asserts every column of every dumped frame and every thermo row equal, bit for bit
//! (%.17g), and that the scene did what it is for (spheres poured, bodies formed, atoms lost).

mod common;
use common::*;
use std::collections::BTreeMap;

/// Thermo rows of a screen output, as [`common::thermo`], but reading on over `WARNING` lines
/// inside a run's thermo block (fix pour's and thermo's lost-atom warnings appear there).
fn thermo_rows(output: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let kept: String = output.lines().filter(|l| !l.starts_with("WARNING")).map(|l| format!("{l}\n")).collect();
    thermo(&kept)
}

struct Run {
    frames: BTreeMap<i64, Frame>,
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
    output: String,
}

/// Runs `deck` (in lammps-inputs/parity) with pair granular and with pair gnn none on `ranks`
/// ranks with `vars`, asserts the two runs equal (every dumped frame, every column, and every
/// thermo row), and returns pair granular's run.
fn compare(deck: &str, tag: &str, ranks: usize, vars: &[(&str, &str)]) -> Run {
    let deck = root().join("lammps-inputs/parity").join(deck);
    let mut runs = Vec::new();
    for style in ["granular", "gnn none"] {
        let dir = scratch(&format!("examples_{tag}_{}", style.replace(' ', "_")));
        let mut v = vec![("style", style), ("out", "run")];
        v.extend_from_slice(vars);
        let r = run_lammps_ranks(ranks, &dir, &deck, &v);
        assert!(r.ok, "{tag} {style}: {:?}\n{}", error_line(&r.output), r.output);
        let (header, rows) = thermo_rows(&r.output);
        runs.push(Run { frames: read_dump(&dir.join("run.dump")), header, rows, output: r.output });
    }
    let b = runs.pop().unwrap();
    let a = runs.pop().unwrap();
    assert!(b.output.contains("pair gnn"), "{tag}: the second run used pair gnn");
    assert!(!a.output.contains("pair gnn"), "{tag}: the first run used pair granular");
    assert!(a.frames.len() >= 2, "{tag}: at least two dumped frames");
    assert_eq!(a.frames.keys().collect::<Vec<_>>(), b.frames.keys().collect::<Vec<_>>(), "{tag}: dumped steps");
    for (step, fa) in &a.frames {
        assert_frames_equal(&format!("{tag}, step {step}"), fa, &b.frames[step]);
    }
    assert_eq!(a.header, b.header, "{tag}: thermo columns");
    assert!(a.rows.len() >= 5, "{tag}: thermo rows");
    assert_eq!(a.rows.len(), b.rows.len(), "{tag}: thermo row count");
    for (x, y) in a.rows.iter().zip(&b.rows) {
        for (k, name) in a.header.iter().enumerate() {
            assert!(x[k] == y[k], "{tag}: thermo {name} at step {}: {:e} against {:e}", x[0], x[k], y[k]);
        }
    }
    a
}

/// The last dumped frame.
fn last(run: &Run) -> &Frame {
    run.frames.values().next_back().unwrap()
}

/// The largest value of thermo column `name`.
fn thermo_max(run: &Run, name: &str) -> f64 {
    let k = run.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no thermo column {name}"));
    run.rows.iter().map(|r| r[k]).fold(f64::NEG_INFINITY, f64::max)
}

/// examples/pour/in.pour: fix pour by volume fraction into a p p fm box onto a fix wall/gran
/// floor, gravity in spherical angles, then fix gravity chute (the same fix ID); newton off.
#[test]
fn pour_3d_chute() {
    let run = compare("in.example_pour", "pour", 1, &[]);
    let f = last(&run);
    assert!(f.rows.len() > 400, "spheres poured: {}", f.rows.len());
    // the chute's gravity has an x component: the pile flows along +x
    let vx = f.col("vx").iter().sum::<f64>() / f.rows.len() as f64;
    assert!(vx > 0.1, "the pile flows down the chute: mean vx {vx}");
}

/// examples/pour/in.pour.2d: disks (dimension 2, fix enforce2d) poured into a f fm p container
/// of fix wall/gran xplane and yplane walls.
#[test]
fn pour_2d_container() {
    let run = compare("in.example_pour_2d", "pour_2d", 1, &[]);
    let f = last(&run);
    assert_eq!(f.rows.len(), 500, "every disk poured");
    let ymax = f.col("y").iter().fold(0.0f64, |m, &y| m.max(y));
    assert!(ymax < 12.0, "the disks have landed: highest at y = {ymax}");
}

/// examples/pour/in.pour.2d.molecule: T-shaped molecules of four disks (our
/// lammps-inputs/parity/tee.molecule, fix property/atom mol) poured as rigid bodies of fix
/// rigid/small (fix pour ... mol ... rigid) into a 2D container; the contacts use the bodies'
/// masses. On 1 rank and on 2 (bodies across the sub-domain boundary).
#[test]
fn pour_2d_rigid_molecules() {
    for ranks in [1, 2] {
        let run = compare("in.example_pour_2d_molecule", &format!("pour_2d_molecule{ranks}"), ranks, &[]);
        assert!(run.output.contains("Read molecule template tee:"), "the molecule file was read");
        let f = last(&run);
        assert_eq!(f.rows.len(), 600, "{ranks} ranks: every molecule poured (150 of 4 disks)");
        let mut mols = f.col("mol");
        mols.dedup();
        assert_eq!(mols.len(), 150, "{ranks} ranks: one molecule ID per body");
        assert!(thermo_max(&run, "c_rbody") > 1.0, "{ranks} ranks: the bodies spin in their contacts");
    }
}

/// examples/granregion/in.granregion.box: pair_style hybrid with the one sub-style (hooke +
/// linear_nohistory), fix pour ... ignore of the second type into a fix wall/gran/region block,
/// which is deleted and defined anew between five runs, turning about z, still, about (1,1,1),
/// still; boundary f f f, dynamic degrees of freedom and the pressure in the thermo output.
#[test]
fn granregion_box_turning() {
    let run = compare("in.example_granregion_box", "granregion_box", 1, &[]);
    let f = last(&run);
    assert_eq!(f.rows.len(), 150, "every sphere poured and kept in the box");
    assert!(f.col("type").iter().all(|&t| t == 2.0), "poured as type 2");
    assert!(run.output.contains("Region properties for region cage changed between runs"), "the region was redefined");
    assert!(thermo_max(&run, "c_ts") > 5.0, "the turning box stirs the spheres");
}

/// examples/granregion/in.granregion.funnel: a union of a cone and a cylinder with open faces as
/// one fix wall/gran/region wall; the pour settles, the cylinder and union are redefined with the
/// bottom open and the wall fix replaced, and the spheres run out of the box (lost atoms);
/// balance and fix balance, newton off, SI units. On 1 rank and on 2.
#[test]
fn granregion_funnel_drains() {
    for ranks in [1, 2] {
        let run = compare("in.example_granregion_funnel", &format!("granregion_funnel{ranks}"), ranks, &[]);
        let f = last(&run);
        assert!(run.output.contains("Lost atoms: original 400"), "{ranks} ranks: spheres left the box");
        assert!(f.rows.len() < 380, "{ranks} ranks: the hopper drains: {} left", f.rows.len());
    }
}

/// examples/granregion/in.granregion.mixer: two crossed blades (blocks, side out, rotate
/// v_theta) intersected with a cylinder as one moving fix wall/gran/region wall, turning while
/// the spheres are poured and after; neighbor multi, comm_modify mode multi, balance, newton on.
/// On 1 rank and on 2.
#[test]
fn granregion_mixer_turning() {
    for ranks in [1, 2] {
        let run = compare("in.example_granregion_mixer", &format!("granregion_mixer{ranks}"), ranks, &[]);
        let f = last(&run);
        assert_eq!(f.rows.len(), 400, "{ranks} ranks: every sphere poured and kept");
        assert!((thermo_max(&run, "v_theta") - 2.0 * std::f64::consts::PI).abs() < 1e-9, "{ranks} ranks: one turn of the blades");
    }
}
