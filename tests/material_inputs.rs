//! A model with the law's coefficients as inputs (`select.material_inputs`) takes the deck's
//! values: one contact of two spheres under each shipped coverage model (`m0_coverage`, H 32, and
//! `m0_coverage_h16`, H 16; e and nu as inputs), at a fixed overlap, sheared at a constant tangential velocity through `PairStyle::compute` as pair
//! gnn runs it, at two Poisson ratios inside its trained range (0.2 to 0.45). Mindlin's
//! k_t / k_n = 4 (1 - nu) / (2 - nu) falls by 12.5% from nu 0.25 to 0.4, and the network's
//! tangential output (in units of F_s d^(p-1) |xi|/R, where F_s has E* but not G*) has to
//! carry it: the learned tangential force follows the law's at each nu, closer than a network
//! blind to nu could at both (given nu 0.3 at both, a mutation, m0_coverage is 4.4% and 8.9% off).

mod common;
use common::two_sphere_call;
use lammps_gnn::model::Model;
use lammps_gnn::pair::style::PairStyle;

// The overlap DELTA (delta / R_eff = 0.02) lies inside the envelope and above both models'
// accuracy floors (2.8e-3 and 4.3e-3).
use common::sheared_pair::{DELTA, DT, MASS, R};
/// Tangential speed of j [m/s]: the spring grows by 6.9e-9 m a step; after STEPS steps the
/// contact is at about 70% of its Coulomb limit, still sticking.
const SPEED: f64 = 2e-3;
const STEPS: usize = 200;

/// The shipped model's law with Poisson's ratio `nu` (hertz/material E e nu ...).
fn law(model: &Model, nu: f64) -> Vec<String> {
    let mut w: Vec<String> = model.meta.analytic.split_whitespace().map(String::from).collect();
    assert_eq!(w[0], "hertz/material", "{}", model.meta.analytic);
    w[3] = nu.to_string();
    w
}

/// The shipped models with e and nu as inputs.
const MODELS: [&str; 2] = ["m0_coverage", "m0_coverage_h16"];

/// The tangential force on j along the shear (y) per step [N], with the shipped model `name`
/// (`learned`) or with pair gnn none under its law, at the deck's `nu`, and the number of
/// contact-steps that fell back.
fn shear(name: &str, nu: f64, learned: bool) -> (Vec<f64>, u64) {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("lammps-inputs/models/{name}.gnn"));
    let model = Model::load(&path).unwrap();
    let words = law(&model, nu);
    let words: Vec<&str> = words.iter().map(String::as_str).collect();
    let mut s = PairStyle::default();
    s.set_ntypes(1).unwrap();
    s.pair_coeff(1, 1, 1, 1, &words).unwrap();
    if learned {
        s.load_model(&path).unwrap();
        s.set_option("threads", 1.0).unwrap();
    }
    s.init(false).unwrap();
    let (mut ft, mut fallback) = (vec![], 0);
    for k in 0..STEPS {
        let (f, _, st) = two_sphere_call(&mut s, [2.0 * R - DELTA, 0.0, 0.0], [0.0, SPEED, 0.0], R, MASS, DT, k == 0);
        ft.push(f[1][1]);
        fallback += st.fallback;
    }
    (ft, fallback)
}

/// Largest |a - b| over the steps where the law's force is above 30% of its last value (where
/// the spring k_t xi, not the damping of the first steps, makes the force), relative to the
/// law's force there.
fn worst_rel(a: &[f64], law: &[f64]) -> f64 {
    let last = law.last().unwrap().abs();
    a.iter().zip(law).filter(|(_, l)| l.abs() > 0.3 * last).map(|(x, l)| (x - l).abs() / l.abs()).fold(0.0, common::nan_max)
}

/// The bar on the learned tangential force's deviation from the law's (the models' test F_t
/// RMSE are 2.5% and 1.4%).
const BAR: f64 = 0.05;

#[test]
fn the_learned_tangential_force_follows_the_laws_at_the_decks_poisson_ratio() {
    let nus = [0.25, 0.4];
    for name in MODELS {
        let mut last = vec![];
        for nu in nus {
            let (analytic, _) = shear(name, nu, false);
            let (learned, fallback) = shear(name, nu, true);
            assert_eq!(fallback, 0, "{name}, nu {nu}: the contact takes learned forces throughout");
            let off = worst_rel(&learned, &analytic);
            println!("{name}, nu {nu}: learned F_t within {off:.3e} of the law's (last {:.4e} N)", analytic.last().unwrap());
            assert!(off < BAR, "{name}, nu {nu}: the learned tangential force is {off:.3e} off the law's");
            last.push(*analytic.last().unwrap());
        }
        // The network's output is F_t over a scale proportional to E* = E / (1 - nu^2). For both
        // forces to be within BAR, its output must change between the two nu by the ratio of the
        // scales over the ratio of the forces: more than 2 BAR, so a network blind to nu cannot
        // meet the bar at both.
        let estar = (1.0 - nus[0] * nus[0]) / (1.0 - nus[1] * nus[1]);
        let change = estar / (last[1] / last[0]) - 1.0;
        println!("{name}: the network's output has to change by {change:.3e} from nu 0.25 to 0.4");
        assert!(change > 2.0 * BAR, "{name}: the output has to change by only {change:.3e}: the test does not tell nu");
    }
}
