//! The weights with which a learned force enters a contact's force (`src/pair/learned.rs`: the
//! contact takes w F_learned + (1 - w) F_analytic, w the product of its trust variables'
//! weights): the accuracy floor's, the Coulomb guard's and the size guard's, each a smoothstep
//! (`crate::model::envelope::smoothstep`) over its band, or the hard step of `blend 0`. Pure
//! functions of the contact's values, so that the force is continuous in them.

use crate::contact::vec3::*;

/// The floor weight of a contact with overlap `delta_over_r`: 0 below `floor`, 1 at and above
/// floor (1 + `band`), a smoothstep in between; `band` 0 (or no floor) is the hard step at
/// the floor.
#[inline(always)]
pub fn floor_weight(delta_over_r: f64, floor: f64, band: f64) -> f64 {
    if !(delta_over_r >= floor) {
        0.0
    } else if band <= 0.0 || floor <= 0.0 {
        1.0
    } else {
        let (above, width) = (delta_over_r - floor, band * floor);
        // above >= width makes the quotient at least 1 (rounding is monotone and 1 is a
        // float), where the smoothstep is 1: no division
        if above >= width {
            1.0
        } else {
            crate::model::envelope::smoothstep(above / width)
        }
    }
}

/// The Coulomb guard's weight of a learned tangential force `ft` against the bound `mu_fn`
/// (mu |F_n| of the learned normal force): 1 up to (1 + tol / 2) mu |F_n|, 0 from
/// (1 + tol) mu |F_n| on (the hard guard's limit), a smoothstep in between of |ft|; `hard` (or
/// tol 0): the step at (1 + tol) mu |F_n|.
#[inline(always)]
pub fn coulomb_weight(ft: &Vec3, mu_fn: f64, tol: f64, hard: bool) -> f64 {
    guard_weight(ft, (1.0 + 0.5 * tol) * mu_fn, (1.0 + tol) * mu_fn + 1e-300, hard || tol <= 0.0)
}

/// The size guard's weight of a learned force `learned` against the analytic one: 1 up to 0.8
/// `max_ratio` times |analytic|, 0 from `max_ratio` times it on (the hard guard's limit), a
/// smoothstep of |learned| in between; `hard`: the step at `max_ratio`.
#[inline(always)]
pub fn ratio_weight(learned: &Vec3, analytic: &Vec3, max_ratio: f64, hard: bool) -> f64 {
    let limit = max_ratio * len3(analytic).max(1e-300);
    guard_weight(learned, 0.8 * limit, limit, hard)
}

/// A guard's weight of the vector `v`'s length x = |v|: 1 up to `start`, 0 from `limit` on, a
/// falling smoothstep in between; `hard`: 1 up to and at `limit`, 0 above it (the guards before
/// the blend). Where |v|^2 is clearly below start^2 (start below limit), the weight is 1 without
/// the square root: the value of the definition (see the comparison below).
#[inline(always)]
pub fn guard_weight(v: &Vec3, start: f64, limit: f64, hard: bool) -> f64 {
    // |v|^2 <= fl(start^2) (1 - 1e-15) puts |v|^2 below start^2 (fl(start^2), a normal float
    // far from overflow, is at most start^2 (1 + 2^-53)), so |v| < start and its rounded square
    // root is at most start: at most start < limit, the weight is 1 whether hard or not
    let s2 = start * start;
    if 0.0 <= start && start < limit && (1e-300..=1e300).contains(&s2) && lensq3(v) <= s2 * (1.0 - 1e-15) {
        return 1.0;
    }
    let x = len3(v);
    if hard {
        return if x > limit { 0.0 } else { 1.0 };
    }
    if !(x < limit) {
        return 0.0;
    }
    // below the band the smoothstep is 0 (start < limit): no division
    if x <= start {
        return 1.0;
    }
    1.0 - crate::model::envelope::smoothstep((x - start) / (limit - start))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guards' and the floor's weights as their definitions compute them (|v| by its
    /// square root, the floor's quotient), whatever the shortcuts (|v|^2 against start^2, the
    /// floor's band top without the division): on random vectors and bands, and at the edges
    /// (|v| one ulp from the band's start, bands as narrow as a few ulps, tiny and huge values).
    #[test]
    fn the_guard_and_floor_weights_are_their_definitions() {
        use crate::model::envelope::smoothstep;
        let guard = |x: f64, start: f64, limit: f64, hard: bool| {
            if hard {
                return if x > limit { 0.0 } else { 1.0 };
            }
            if !(x < limit) {
                0.0
            } else if x <= start {
                1.0
            } else {
                1.0 - smoothstep((x - start) / (limit - start))
            }
        };
        let floor_def = |d: f64, floor: f64, band: f64| {
            if !(d >= floor) {
                0.0
            } else if band <= 0.0 || floor <= 0.0 {
                1.0
            } else {
                smoothstep((d - floor) / (band * floor))
            }
        };
        // xorshift64*, seeded: uniform in [0, 1)
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut checked, mut in_band) = (0, 0);
        for _ in 0..200_000 {
            let scale = 10f64.powf(-160.0 + 320.0 * uniform());
            let start = scale * (0.5 + uniform());
            let width = [1e-15, 4e-16, 1e-9, 0.3][(uniform() * 4.0) as usize];
            let limit = start * (1.0 + width);
            // |v| near start: within a few of the band's widths, or one ulp from it
            let x = match (uniform() * 3.0) as usize {
                0 => start * (1.0 + width * (4.0 * uniform() - 2.0)),
                1 => f64::from_bits(start.to_bits() + (uniform() * 3.0) as u64).max(0.0) - if uniform() < 0.5 { start * 1e-16 } else { 0.0 },
                _ => start * 3.0 * uniform(),
            };
            let (a, b) = (uniform(), uniform());
            let dir = [a.cos() * b.sin(), a.sin() * b.sin(), b.cos()];
            let v = scale3(x, &dir);
            for hard in [false, true] {
                let want = guard(len3(&v), start, limit, hard);
                assert_eq!(guard_weight(&v, start, limit, hard).to_bits(), want.to_bits(), "|v| {:e}, start {start:e}, limit {limit:e}, hard {hard}", len3(&v));
                in_band += (want > 0.0 && want < 1.0) as u32;
            }
            let floor = 10f64.powf(-5.0 + 3.0 * uniform());
            let band = [0.0, 1e-12, 0.1, 0.5][(uniform() * 4.0) as usize];
            let d = match (uniform() * 2.0) as usize {
                0 => floor * (1.0 + band * (1.0 + 1e-12 * (2.0 * uniform() - 1.0))),
                _ => floor * (1.0 + 1.2 * band * uniform()),
            };
            assert_eq!(floor_weight(d, floor, band).to_bits(), floor_def(d, floor, band).to_bits(), "delta/R {d:e}, floor {floor:e}, band {band}");
            checked += 1;
        }
        assert!(checked == 200_000 && in_band > 1000, "{in_band} guard weights in a band");
        // the guards of a zero bound and of no bound
        for hard in [false, true] {
            assert_eq!(coulomb_weight(&[0.0; 3], 0.0, 0.05, hard), guard(0.0, 0.0, 1e-300, hard));
            assert_eq!(ratio_weight(&[0.0; 3], &[0.0; 3], 0.0, hard), guard(0.0, 0.0, 0.0, hard));
            assert_eq!(ratio_weight(&[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], f64::INFINITY, hard), 1.0);
        }
    }
}
