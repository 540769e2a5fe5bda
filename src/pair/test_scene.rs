//! A test scene shared by the force loops' tests: a jittered lattice of spheres of two types
//! with its half neighbour list, and a table of type-pair models from pair_coeff lines.

use super::table::TypePairTable;
use crate::contact::parse::parse_pair_coeff;
use crate::contact::vec3::Vec3;

/// A jittered lattice of two types, many blocks of contacts and pairs that do not touch,
/// special-bond weights, random velocities and spins.
pub(crate) struct Scene {
    pub x: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub v: Vec<Vec3>,
    pub omega: Vec<Vec3>,
    pub rmass: Vec<f64>,
    pub type_: Vec<i32>,
    pub tag: Vec<i32>,
    pub mask: Vec<i32>,
    pub neigh: Vec<Vec<i32>>,
}

pub(crate) fn scene() -> Scene {
    scene_of(7)
}

/// The scene on a lattice of n x n x n spheres.
pub(crate) fn scene_of(n: usize) -> Scene {
    let mut state = 7u64;
    let mut u = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut x: Vec<Vec3> = Vec::new();
    for p in 0..n * n * n {
        let (i, j, k) = (p % n, (p / n) % n, p / (n * n));
        x.push([i as f64 * 0.97e-3 + 3e-5 * u(), j as f64 * 0.97e-3 + 3e-5 * u(), k as f64 * 0.97e-3 + 3e-5 * u()]);
    }
    let na = x.len();
    let radius: Vec<f64> = (0..na).map(|_| 0.5e-3 * (0.9 + 0.2 * u())).collect();
    let v: Vec<Vec3> = (0..na).map(|_| [0.05 * (u() - 0.5), 0.05 * (u() - 0.5), 0.05 * (u() - 0.5)]).collect();
    let omega: Vec<Vec3> = (0..na).map(|_| [50.0 * (u() - 0.5), 50.0 * (u() - 0.5), 50.0 * (u() - 0.5)]).collect();
    let rmass: Vec<f64> = radius.iter().map(|r| 2500.0 * 4.19 * r * r * r).collect();
    let type_: Vec<i32> = (0..na).map(|a| 1 + (a % 3 == 0) as i32).collect();
    let (tag, mask): (Vec<i32>, Vec<i32>) = ((1..=na as i32).collect(), (0..na as i32).map(|a| (a % 11 == 0) as i32 * 4).collect());
    // neighbours within the skin; every 13th entry carries a special-bond kind
    let neigh: Vec<Vec<i32>> = (0..na)
        .map(|a| {
            ((a + 1)..na)
                .filter(|&b| (0..3).map(|d| (x[a][d] - x[b][d]).powi(2)).sum::<f64>() < (radius[a] + radius[b] + 1e-4).powi(2))
                .map(|b| b as i32 | if (a + b) % 13 == 0 { 1 << 30 } else { 0 })
                .collect()
        })
        .collect();
    Scene { x, radius, v, omega, rmass, type_, tag, mask, neigh }
}


pub(crate) fn table_of(lines: [&str; 3]) -> TypePairTable {
    let mut table = TypePairTable::new(2);
    for ((i, j), c) in [(1, 1), (2, 2), (1, 2)].into_iter().zip(lines) {
        if !c.is_empty() {
            table.set(i, i, j, j, &parse_pair_coeff(&c.split(' ').collect::<Vec<_>>()).unwrap()).unwrap();
        }
    }
    table.init(false).unwrap();
    table
}
