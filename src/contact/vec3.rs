//! Three-vector helpers with the same operation order as LAMMPS `math_extra.h`, so that results
//! agree with `pair granular` to the last bit (no fused multiply-add, left-to-right sums).

/// A Cartesian three-vector.
pub type Vec3 = [f64; 3];

/// `a - b`.
#[inline(always)]
pub fn sub3(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline(always)]
pub fn add3(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s a`.
#[inline(always)]
pub fn scale3(s: f64, a: &Vec3) -> Vec3 {
    [s * a[0], s * a[1], s * a[2]]
}

/// `a . b`, summed left to right.
#[inline(always)]
pub fn dot3(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `|a|^2`.
#[inline(always)]
pub fn lensq3(a: &Vec3) -> f64 {
    a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
}

/// `|a|`.
#[inline(always)]
pub fn len3(a: &Vec3) -> f64 {
    lensq3(a).sqrt()
}

/// `a x b`.
#[inline(always)]
pub fn cross3(a: &Vec3, b: &Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Projects `v` onto the plane normal to the unit vector `n` and rescales it to its former
/// length (LAMMPS `rotate_rescale_vec`; Luding 2008, Granular Matter 10:235, eq. 17).
/// A vector parallel to `n` becomes zero.
#[inline]
pub fn rotate_rescale(v: &Vec3, n: &Vec3) -> Vec3 {
    let rsht = dot3(v, n);
    let shrmag = len3(v);
    let projected = sub3(v, &scale3(rsht, n));
    let prjmag = len3(&projected);
    let factor = if prjmag > 0.0 { shrmag / prjmag } else { 0.0 };
    scale3(factor, &projected)
}
