//! The uniaxial-compression decks (lammps-inputs/uniaxial) run in 3D and 2D: a packing is made
//! and compressed, the time series and dumps are written, the axial stress grows with strain,
//! and the same compression with pair gnn none gives the same time series and the same
//! per-contact records (compute pair/local) as pair granular.

mod common;
use common::*;

fn decks() -> std::path::PathBuf {
    root().join("lammps-inputs/uniaxial")
}

fn pack_and_compress(name: &str, common_vars: &[(&str, &str)], strain: f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let dir = scratch(name);
    let d = decks();
    let dstr = d.to_str().unwrap().to_string();
    let mut vars = vec![("decks", dstr.as_str()), ("n", "300"), ("out", "packing")];
    vars.extend_from_slice(common_vars);
    let r = run_lammps(&dir, &d.join("pack.in"), &vars);
    assert!(r.ok, "{name} packing: {:?}\n{}", error_line(&r.output), r.output);
    assert!(dir.join("packing.data").exists());
    let s = format!("{strain}");
    let mut out = Vec::new();
    for (style, tag) in [("granular", "granular"), ("gnn", "gnn")] {
        let mut vars = vec![
            ("decks", dstr.as_str()),
            ("packing", "packing.data"),
            ("rate", "1.0"),
            ("strain", s.as_str()),
            ("K", "500"),
            ("wlen", "4"),
            ("pstyle", style),
            ("out", tag),
        ];
        vars.extend_from_slice(common_vars);
        let r = run_lammps(&dir, &d.join("compress.in"), &vars);
        assert!(r.ok, "{name} compress {style}: {:?}\n{}", error_line(&r.output), r.output);
        let frames = read_dump(&dir.join(format!("{tag}.window.dump")));
        assert_eq!(frames.len(), 5, "dense window: 4 steps after its first frame");
        let steps: Vec<i64> = frames.keys().copied().collect();
        assert!(steps.windows(2).all(|w| w[1] == w[0] + 1), "consecutive steps {steps:?}");
        assert!(!read_dump(&dir.join(format!("{tag}.atoms.dump"))).is_empty());
        out.push(read_rows(&dir.join(format!("{tag}.series"))));
    }
    // compute pair/local (via single()) gives pair granular's values with either style; pair
    // gnn adds the tangential history columns after them where the model has history
    let g = read_dump(&dir.join("granular.contacts.dump"));
    let n = read_dump(&dir.join("gnn.contacts.dump"));
    assert_eq!(g.keys().collect::<Vec<_>>(), n.keys().collect::<Vec<_>>(), "same snapshot steps");
    for (fg, fnn) in g.values().zip(n.values()) {
        assert!(!fg.rows.is_empty());
        assert_eq!(fg.rows.len(), fnn.rows.len());
        for (a, b) in fg.rows.iter().zip(&fnn.rows) {
            assert_eq!(a[..], b[..a.len()], "{name}: contact row identical to pair granular's");
        }
    }
    (out.remove(0), out.remove(0))
}

fn check_series(name: &str, s: &[Vec<f64>], strain: f64) {
    // columns: step time strain s_axial s_lateral coordination ke
    assert!(s.len() >= 50, "{name}: {} rows", s.len());
    let (first, last) = (&s[0], &s[s.len() - 1]);
    assert!((last[2] - strain).abs() < 0.02 * strain, "{name}: final strain {} for {strain}", last[2]);
    assert!(last[3] > first[3] && first[3] > 0.0, "{name}: axial stress {} -> {}", first[3], last[3]);
    assert!(last[5] > 2.0, "{name}: coordination {}", last[5]);
    assert!(s.iter().all(|r| r.iter().all(|x| x.is_finite())), "{name}: non-finite values");
}

#[test]
fn uniaxial_compression_3d_frictional_hertz() {
    let vars = [("dim", "3"), ("model", "hertz_cr"), ("mu", "0.5")];
    let (g, n) = pack_and_compress("uniaxial_3d", &vars, 0.01);
    check_series("3d granular", &g, 0.01);
    assert_eq!(g, n, "pair gnn none reproduces the pair granular time series exactly");
}

#[test]
fn uniaxial_compression_2d_frictionless_hooke() {
    let vars = [("dim", "2"), ("model", "hooke_lh"), ("mu", "0")];
    let (g, n) = pack_and_compress("uniaxial_2d", &vars, 0.01);
    check_series("2d granular", &g, 0.01);
    assert_eq!(g, n, "pair gnn none reproduces the pair granular time series exactly");
}
