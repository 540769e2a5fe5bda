//! The contact network of a snapshot: pairs whose gap |x_i - x_j| - (R_i + R_j) is below a
//! tolerance times their mean radius (0: touching spheres only; with noisy positions a positive
//! tolerance keeps the contacts that the noise opened). A cell list over the box, with the
//! nearest periodic image along periodic axes: O(n).

use super::Snapshot;
use crate::contact::vec3::*;

/// One edge of the network: rows i < j of the snapshot and the branch vector x_i - x_j
/// (nearest image) [length].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    pub i: usize,
    pub j: usize,
    pub branch: Vec3,
}

/// Whether a pair at branch `b` is in the network at tolerance `tol` (fraction of the mean radius).
#[inline]
pub fn within(b: &Vec3, ri: f64, rj: f64, tol: f64) -> bool {
    let reach = (ri + rj) * (1.0 + 0.5 * tol);
    lensq3(b) < reach * reach
}

/// The branch vector of a pair (nearest image).
pub fn branch(s: &Snapshot, i: usize, j: usize) -> Vec3 {
    s.min_image(sub3(&s.pos[i], &s.pos[j]))
}

/// Edges of the given pairs (rows, for example from a per-contact dump), with their branches.
pub fn edges_of_pairs(s: &Snapshot, pairs: &[(usize, usize)]) -> Vec<Edge> {
    pairs.iter().map(|&(i, j)| Edge { i, j, branch: branch(s, i, j) }).collect()
}

/// Every pair within `tol` (fraction of the pair's mean radius), sorted by (i, j).
pub fn contact_network(s: &Snapshot, tol: f64) -> Vec<Edge> {
    let n = s.len();
    if n < 2 {
        return vec![];
    }
    let rmax = s.radius.iter().copied().fold(0.0, f64::max);
    let cut = 2.0 * rmax * (1.0 + 0.5 * tol.max(0.0));
    let l = s.lengths();
    // particles may sit slightly outside a non-periodic box: bin from their own extent there
    let mut lo = s.box_lo;
    let mut span = l;
    for d in 0..3 {
        if !s.periodic[d] || d >= s.dim {
            let (a, b) = s.pos.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x[d]), b.max(x[d])));
            lo[d] = a;
            span[d] = (b - a).max(cut);
        }
    }
    let mut nc = [1usize; 3];
    for d in 0..s.dim {
        nc[d] = ((span[d] / cut).floor() as usize).clamp(1, 1 << 10);
    }
    // a sparse box (few particles in a large box) gets coarser cells: at most about 2 per particle
    while nc[0] * nc[1] * nc[2] > 2 * n + 8 {
        let d = (0..3).max_by_key(|&d| nc[d]).expect("three axes");
        nc[d] = (nc[d] / 2).max(1);
    }
    let cell_of = |x: &Vec3| -> [usize; 3] {
        let mut c = [0usize; 3];
        for d in 0..s.dim {
            let mut f = (x[d] - lo[d]) / span[d];
            if s.periodic[d] {
                f -= f.floor();
            }
            c[d] = ((f * nc[d] as f64) as isize).clamp(0, nc[d] as isize - 1) as usize;
        }
        c
    };
    let index = |c: [usize; 3]| (c[2] * nc[1] + c[1]) * nc[0] + c[0];
    let total = nc[0] * nc[1] * nc[2];
    let mut head = vec![usize::MAX; total];
    let mut next = vec![usize::MAX; n];
    let cells: Vec<[usize; 3]> = s.pos.iter().map(cell_of).collect();
    for a in (0..n).rev() {
        let c = index(cells[a]);
        next[a] = head[c];
        head[c] = a;
    }
    let mut out = vec![];
    let range = |d: usize| -> Vec<isize> {
        if d >= s.dim {
            vec![0]
        } else if nc[d] < 3 {
            (0..nc[d] as isize).collect()
        } else {
            vec![-1, 0, 1]
        }
    };
    for a in 0..n {
        let c = cells[a];
        let mut seen_cells = Vec::with_capacity(27);
        for dz in range(2) {
            for dy in range(1) {
                for dx in range(0) {
                    let mut cc = [0usize; 3];
                    let mut skip = false;
                    for (d, off) in [dx, dy, dz].into_iter().enumerate() {
                        let small = d < s.dim && nc[d] < 3;
                        let v = if small { off } else { c[d] as isize + off };
                        if v < 0 || v >= nc[d] as isize {
                            if s.periodic[d] && d < s.dim {
                                cc[d] = v.rem_euclid(nc[d] as isize) as usize;
                            } else {
                                skip = true;
                            }
                        } else {
                            cc[d] = v as usize;
                        }
                    }
                    if skip {
                        continue;
                    }
                    let ci = index(cc);
                    if seen_cells.contains(&ci) {
                        continue;
                    }
                    seen_cells.push(ci);
                    let mut b = head[ci];
                    while b != usize::MAX {
                        if b > a {
                            let br = branch(s, a, b);
                            if within(&br, s.radius[a], s.radius[b], tol) {
                                out.push(Edge { i: a, j: b, branch: br });
                            }
                        }
                        b = next[b];
                    }
                }
            }
        }
    }
    out.sort_by_key(|e| (e.i, e.j));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_snapshot(n: usize, l: f64, periodic: bool, seed: u64) -> Snapshot {
        let mut r = seed;
        let mut u = || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            (r >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut s = Snapshot { source: "test".into(), step: 0, ids: vec![], types: vec![], radius: vec![], pos: vec![], dim: 3, box_lo: [0.0; 3], box_hi: [l; 3], periodic: [periodic; 3] };
        for a in 0..n {
            s.ids.push(a as i64 + 1);
            s.types.push(1);
            s.radius.push(0.4 + 0.2 * u());
            s.pos.push([l * u(), l * u(), l * u()]);
        }
        s
    }

    #[test]
    fn cell_list_finds_exactly_the_pairs_of_the_all_pairs_search() {
        for (periodic, tol) in [(true, 0.0), (true, 0.05), (false, 0.02)] {
            let s = random_snapshot(400, 8.0, periodic, 7);
            let got = contact_network(&s, tol);
            let mut want = vec![];
            for i in 0..s.len() {
                for j in i + 1..s.len() {
                    let b = branch(&s, i, j);
                    if within(&b, s.radius[i], s.radius[j], tol) {
                        want.push((i, j));
                    }
                }
            }
            assert!(!want.is_empty());
            assert_eq!(got.iter().map(|e| (e.i, e.j)).collect::<Vec<_>>(), want, "periodic {periodic} tol {tol}");
        }
    }
}
