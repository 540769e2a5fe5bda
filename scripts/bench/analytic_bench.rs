//! Scratch timing of pair gnn none's force loop on a jittered packing (not part of the suite).
use lammps_gnn::contact::vec3::Vec3;
use lammps_gnn::pair::style::PairStyle;
use lammps_gnn::pair::{AtomArrays, ForceCall, NeighborList, StepOutputs, StepSettings};

fn main() {
    let n = 16usize;
    let mut state = 12345u64;
    let mut u = || { state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (state >> 33) as f64 / (1u64 << 31) as f64 };
    let mut x: Vec<Vec3> = Vec::new();
    for i in 0..n { for j in 0..n { for k in 0..n {
        x.push([i as f64 * 0.97e-3 + 2e-5 * u(), j as f64 * 0.97e-3 + 2e-5 * u(), k as f64 * 0.97e-3 + 2e-5 * u()]);
    }}}
    let na = x.len();
    let radius: Vec<f64> = (0..na).map(|_| 0.5e-3 * (0.9 + 0.2 * u())).collect();
    let v: Vec<Vec3> = (0..na).map(|_| [0.01 * (u() - 0.5), 0.01 * (u() - 0.5), 0.01 * (u() - 0.5)]).collect();
    let omega: Vec<Vec3> = (0..na).map(|_| [10.0 * (u() - 0.5), 10.0 * (u() - 0.5), 10.0 * (u() - 0.5)]).collect();
    let rmass: Vec<f64> = radius.iter().map(|r| 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r).collect();
    let type_: Vec<i32> = (0..na).map(|a| 1 + (a % 3 == 0) as i32).collect();
    let tag: Vec<i32> = (1..=na as i32).collect();
    let mask = vec![0; na];
    let neigh: Vec<Vec<i32>> = (0..na).map(|a| ((a + 1)..na).filter(|&b| { let d2: f64 = (0..3).map(|d| (x[a][d] - x[b][d]).powi(2)).sum(); d2 < (radius[a] + radius[b] + 1e-4).powi(2) }).map(|b| b as i32).collect()).collect();
    let mut style = PairStyle::default();
    style.set_ntypes(2).unwrap();
    let c11: Vec<&str> = "hertz/material 1e7 0.5 0.3 damping coeff_restitution tangential mindlin NULL 1.0 0.5".split(' ').collect();
    let c22: Vec<&str> = "hertz/material 2e7 0.6 0.25 damping coeff_restitution tangential mindlin NULL 1.0 0.4".split(' ').collect();
    style.pair_coeff(1, 1, 1, 1, &c11).unwrap();
    style.pair_coeff(2, 2, 2, 2, &c22).unwrap();
    style.init(false).unwrap();
    let ilist: Vec<i32> = (0..na as i32).collect();
    let numneigh: Vec<i32> = neigh.iter().map(|l| l.len() as i32).collect();
    let firstneigh: Vec<*const i32> = neigh.iter().map(|l| l.as_ptr()).collect();
    let (mut f, mut torque, mut virial) = (vec![[0.0; 3]; na], vec![[0.0; 3]; na], [0.0; 6]);
    let mut times = Vec::new();
    let mut contacts = 0;
    for call in 0..400 {
        let atoms = AtomArrays { nlocal: na, x: &x, v: &v, omega: &omega, radius: &radius, rmass: &rmass, type_: &type_, tag: &tag, mask: &mask, freeze_groupbit: 0, mass_rigid: None, temperature: None };
        let list = NeighborList { ilist: &ilist, numneigh: &numneigh, firstneigh: &firstneigh, build: 1 };
        let step = StepSettings { dt: 1e-7, history_update: call > 0, newton_pair: true, special_lj: [1.0; 4], vflag_global: true, vflag_atom: false };
        let fc = ForceCall { atoms, list, step };
        let mut out = StepOutputs { f: &mut f, torque: &mut torque, virial: &mut virial, vatom: None, heatflow: None };
        let t = std::time::Instant::now();
        let r = unsafe { style.compute(&fc, 1, &mut out, None) }.unwrap();
        times.push(t.elapsed().as_secs_f64());
        contacts = r.stats.walk.contacts;
    }
    times.sort_by(f64::total_cmp);
    let pairs: i32 = numneigh.iter().sum();
    println!("{na} atoms, {pairs} pairs, {contacts} contacts: min {:.4} us/atom, p10 {:.4}, median {:.4}; checksum {:e}", times[0] / na as f64 * 1e6, times[40] / na as f64 * 1e6, times[200] / na as f64 * 1e6, f.iter().map(|a| a[0].abs()).sum::<f64>());
}
