//! The numerical kernels of the native forward pass on contiguous row-major buffers, where the
//! lane kernels of [`super::lanes`] (f32 on AVX-512 or AVX2) do not run (f64 models, other CPUs): a
//! dense layer as the bias plus a register-blocked product ([`gemm_acc`], which allocates
//! nothing), SiLU with a branch-free exponential that vectorises, and LayerNorm with lane-wise
//! sums. These kernels are compiled for AVX-512 and AVX2 as well and picked at run time (the
//! library itself targets baseline x86-64). The GEMM probe of `gnn-train bench` is here too; it
//! runs matrixmultiply's GEMM, a well-kept reference the network is compared with.
//!
//! Before 2026-12-24 the dense layer ran matrixmultiply's GEMM as well. That allocated its
//! packing buffers in every call (18 allocations per force call for an H 16 per-contact f64
//! model), so an f64 model, or an f32 model on a CPU without AVX2 and FMA, allocated in every
//! force call.

use super::network::Real;

/// y = x W^T + b, followed by SiLU when `silu`, for the `rows` rows of x [rows, k]; `wt` = W^T
/// [k, n] row-major (W in the PyTorch layout [n, k]), y [rows, n]. The bias is the initial
/// value of the accumulators.
pub fn dense<T: Real>(x: &[T], rows: usize, k: usize, wt: &[T], b: &[T], y: &mut [T], silu: bool) {
    let n = b.len();
    assert!(x.len() >= rows * k && wt.len() == n * k && y.len() >= rows * n, "dense layer buffer sizes");
    for row in y[..rows * n].chunks_exact_mut(n) {
        row.copy_from_slice(b);
    }
    gemm_acc(x, rows, k, wt, n, y);
    if silu {
        T::silu(&mut y[..rows * n]);
    }
}

/// y [rows, n] += x [rows, k] w [k, n], all row-major, allocating nothing. Each output is
/// y + x[r, 0] w[0, c] + x[r, 1] w[1, c] + ..., added in that order with a rounded multiply and
/// a rounded add (no fused multiply-add), so that the result does not depend on the CPU or on
/// which of the compiled versions runs (`gemm_acc_is_the_ordered_sum_of_products` checks it bit
/// for bit). Tiles of 4 rows by 16 columns of f32 or 8 of f64 keep their accumulators in
/// registers over the whole of k (8 of AVX2's 16); the last rows and columns go by narrower
/// tiles. At the network's layer shapes (1024 rows; 6, 16, 48, 64 or 192 inputs; 3, 16 or 64
/// outputs) its AVX-512 version reached 0.5-1.0 times matrixmultiply's rate for f64 and 0.6-1.4
/// for f32 on an AVX-512 machine (one run, medians of 7, 2026-12-24).
pub fn gemm_acc<T: Real>(x: &[T], rows: usize, k: usize, w: &[T], n: usize, y: &mut [T]) {
    assert!(x.len() >= rows * k && w.len() >= k * n && y.len() >= rows * n, "GEMM buffer sizes");
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { gemm_acc_avx512(x, rows, k, w, n, y) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { gemm_acc_avx2(x, rows, k, w, n, y) };
        }
    }
    gemm_acc_rows(x, rows, k, w, n, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn gemm_acc_avx512<T: Real>(x: &[T], rows: usize, k: usize, w: &[T], n: usize, y: &mut [T]) {
    gemm_acc_rows(x, rows, k, w, n, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gemm_acc_avx2<T: Real>(x: &[T], rows: usize, k: usize, w: &[T], n: usize, y: &mut [T]) {
    gemm_acc_rows(x, rows, k, w, n, y)
}

#[inline(always)]
fn gemm_acc_rows<T: Real>(x: &[T], rows: usize, k: usize, w: &[T], n: usize, y: &mut [T]) {
    let mut r = 0;
    // 16 columns of f32 or 8 of f64: two 256-bit registers a row
    let wide = std::mem::size_of::<T>() == 4;
    while r + 4 <= rows {
        if wide {
            gemm_acc_cols::<T, 4, 16>(x, r, k, w, n, y);
        } else {
            gemm_acc_cols::<T, 4, 8>(x, r, k, w, n, y);
        }
        r += 4;
    }
    while r < rows {
        gemm_acc_cols::<T, 1, 8>(x, r, k, w, n, y);
        r += 1;
    }
}

#[inline(always)]
fn gemm_acc_cols<T: Real, const R: usize, const C: usize>(x: &[T], r0: usize, k: usize, w: &[T], n: usize, y: &mut [T]) {
    let mut c = 0;
    while c + C <= n {
        gemm_acc_tile::<T, R, C>(x, r0, k, w, n, c, y);
        c += C;
    }
    while c + 8 <= n {
        gemm_acc_tile::<T, R, 8>(x, r0, k, w, n, c, y);
        c += 8;
    }
    while c + 4 <= n {
        gemm_acc_tile::<T, R, 4>(x, r0, k, w, n, c, y);
        c += 4;
    }
    // the last 1-3 columns in one tile (a decoder's 3 outputs in one pass over x)
    match n - c {
        3 => gemm_acc_tile::<T, R, 3>(x, r0, k, w, n, c, y),
        2 => gemm_acc_tile::<T, R, 2>(x, r0, k, w, n, c, y),
        1 => gemm_acc_tile::<T, R, 1>(x, r0, k, w, n, c, y),
        _ => {}
    }
}

/// The tile of rows r0..r0 + R and columns c0..c0 + C of [`gemm_acc`].
#[inline(always)]
fn gemm_acc_tile<T: Real, const R: usize, const C: usize>(x: &[T], r0: usize, k: usize, w: &[T], n: usize, c0: usize, y: &mut [T]) {
    let mut acc = [[T::zero(); C]; R];
    for (i, a) in acc.iter_mut().enumerate() {
        a.copy_from_slice(&y[(r0 + i) * n + c0..][..C]);
    }
    let xs: [&[T]; R] = std::array::from_fn(|i| &x[(r0 + i) * k..][..k]);
    for p in 0..k {
        let wp: &[T; C] = w[p * n + c0..][..C].try_into().expect("C columns");
        for i in 0..R {
            let a = xs[i][p];
            for j in 0..C {
                acc[i][j] = acc[i][j] + a * wp[j];
            }
        }
    }
    for (i, a) in acc.iter().enumerate() {
        y[(r0 + i) * n + c0..][..C].copy_from_slice(a);
    }
}

/// Seconds of plain GEMMs C += A B with A [rows, k], B [k, n], in blocks of `chunk` rows as the
/// network runs them (the probe `gnn-train bench` compares the network with): the median of
/// `reps` passes on fixed buffers, after one warm-up.
pub fn gemm_probe<T: Real>(rows: usize, k: usize, n: usize, chunk: usize, reps: usize) -> f64 {
    let a: Vec<T> = (0..rows * k).map(|i| T::from((i % 17) as f64 * 0.01).unwrap()).collect();
    let b: Vec<T> = (0..k * n).map(|i| T::from((i % 13) as f64 * 0.01).unwrap()).collect();
    let mut c = vec![T::zero(); rows * n];
    let mut times = Vec::with_capacity(reps);
    for r in 0..=reps {
        let t = std::time::Instant::now();
        for r0 in (0..rows).step_by(chunk.max(1)) {
            let m = chunk.min(rows - r0);
            // SAFETY: the buffers hold these row-major matrices.
            unsafe { T::gemm(m, k, n, a.as_ptr().add(r0 * k), k as isize, 1, b.as_ptr(), n as isize, 1, c.as_mut_ptr().add(r0 * n), n as isize, 1) };
        }
        if r > 0 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    std::hint::black_box(&c);
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// The exponential of f32 without libm: Cody-Waite reduction x = n ln 2 + r and Cephes's
/// degree-6 polynomial for e^r (relative error within 2 ulp of the correctly rounded value on
/// [-87.3, 88.4]), so that loops over it vectorise. Clamped to the finite range; NaN stays NaN.
#[inline(always)]
pub fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5 * 2^23: adding and subtracting it rounds to the nearest integer
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.336_55, 88.376_26);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    // n as an integer from the mantissa of t (a float-to-int conversion would not vectorise)
    let ni = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_2e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 5.000_000_1e-1;
    let e = p * r * r + r + 1.0;
    // 2^n through the exponent bits (n in [-126, 127] after the clamp)
    e * f32::from_bits((ni.wrapping_add(127) << 23) as u32)
}

/// SiLU of one f32 with [`exp_f32`].
#[inline(always)]
fn silu_one(v: f32) -> f32 {
    v / (1.0 + exp_f32(-v))
}

/// SiLU of 16 f32 lanes on AVX-512: [`exp_f32`]'s reduction and polynomial, and 1 / (1 + e^-x)
/// as the 14-bit reciprocal estimate refined by one Newton step (within 2 ulp of the division,
/// at a fraction of its cost). A NaN stays NaN (x itself is the last factor).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn silu_x16(v: std::arch::x86_64::__m512) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    let set = _mm512_set1_ps;
    let x = _mm512_min_ps(_mm512_max_ps(_mm512_sub_ps(_mm512_setzero_ps(), v), set(-87.336_55)), set(88.376_26));
    let round = set(12_582_912.0);
    let t = _mm512_add_ps(_mm512_mul_ps(x, set(std::f32::consts::LOG2_E)), round);
    let n = _mm512_sub_ps(t, round);
    let ni = _mm512_sub_epi32(_mm512_castps_si512(t), _mm512_castps_si512(round));
    let r = _mm512_sub_ps(_mm512_sub_ps(x, _mm512_mul_ps(n, set(0.693_359_4))), _mm512_mul_ps(n, set(-2.121_944_4e-4)));
    let mut p = set(1.987_569_1e-4);
    for c in [1.398_2e-3, 8.333_452e-3, 4.166_579_6e-2, 1.666_666_5e-1, 5.000_000_1e-1] {
        p = _mm512_fmadd_ps(p, r, set(c));
    }
    let e = _mm512_add_ps(_mm512_fmadd_ps(_mm512_mul_ps(p, r), r, r), set(1.0));
    let pow2n = _mm512_castsi512_ps(_mm512_slli_epi32::<23>(_mm512_add_epi32(ni, _mm512_set1_epi32(127))));
    let d = _mm512_fmadd_ps(e, pow2n, set(1.0));
    let r0 = _mm512_rcp14_ps(d);
    let r1 = _mm512_fmadd_ps(r0, _mm512_fnmadd_ps(d, r0, set(1.0)), r0);
    _mm512_mul_ps(v, r1)
}

/// SiLU of 8 f32 lanes on AVX2 with FMA: [`silu_x16`]'s operations on 8 lanes (the fused
/// polynomial, 1 + e^-x fused), with 1 / (1 + e^-x) as the 12-bit reciprocal estimate
/// (`vrcpps`) refined by one Newton step, within 2 ulp of the division (AVX-512's estimate has
/// 14 bits, so the two differ in the last bits). Before 2026-12-23 (evening) it had the scalar
/// [`silu_one`]'s unfused operations and a division: the division and the longer chains made
/// SiLU about a third of a small network's time on AVX2. A NaN stays NaN (x itself is the last
/// factor).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn silu_x8(v: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let set = _mm256_set1_ps;
    let x = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(_mm256_setzero_ps(), v), set(-87.336_55)), set(88.376_26));
    let round = set(12_582_912.0);
    let t = _mm256_add_ps(_mm256_mul_ps(x, set(std::f32::consts::LOG2_E)), round);
    let n = _mm256_sub_ps(t, round);
    let ni = _mm256_sub_epi32(_mm256_castps_si256(t), _mm256_castps_si256(round));
    let r = _mm256_sub_ps(_mm256_sub_ps(x, _mm256_mul_ps(n, set(0.693_359_4))), _mm256_mul_ps(n, set(-2.121_944_4e-4)));
    let mut p = set(1.987_569_1e-4);
    for c in [1.398_2e-3, 8.333_452e-3, 4.166_579_6e-2, 1.666_666_5e-1, 5.000_000_1e-1] {
        p = _mm256_fmadd_ps(p, r, set(c));
    }
    let e = _mm256_add_ps(_mm256_fmadd_ps(_mm256_mul_ps(p, r), r, r), set(1.0));
    let pow2n = _mm256_castsi256_ps(_mm256_slli_epi32::<23>(_mm256_add_epi32(ni, _mm256_set1_epi32(127))));
    let d = _mm256_fmadd_ps(e, pow2n, set(1.0));
    let r0 = _mm256_rcp_ps(d);
    let r1 = _mm256_fmadd_ps(r0, _mm256_fnmadd_ps(d, r0, set(1.0)), r0);
    _mm256_mul_ps(v, r1)
}

/// SiLU with [`silu_one`], element by element (what [`silu_f32`] runs without AVX-512 or AVX2).
#[inline(always)]
fn silu_f32_lanes(y: &mut [f32]) {
    for v in y.iter_mut() {
        *v = silu_one(*v);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn silu_f32_avx512(y: &mut [f32]) {
    use std::arch::x86_64::*;
    let mut chunks = y.chunks_exact_mut(16);
    for c in &mut chunks {
        _mm512_storeu_ps(c.as_mut_ptr(), silu_x16(_mm512_loadu_ps(c.as_ptr())));
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let m: u16 = (1u16 << rest.len()) - 1;
        _mm512_mask_storeu_ps(rest.as_mut_ptr(), m, silu_x16(_mm512_maskz_loadu_ps(m, rest.as_ptr())));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn silu_f32_avx2(y: &mut [f32]) {
    use std::arch::x86_64::*;
    let mut chunks = y.chunks_exact_mut(8);
    for c in &mut chunks {
        _mm256_storeu_ps(c.as_mut_ptr(), silu_x8(_mm256_loadu_ps(c.as_ptr())));
    }
    // the last 1-7 values through a padded vector: the lane kernels' numbers for every value
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let mut pad = [0f32; 8];
        pad[..rest.len()].copy_from_slice(rest);
        _mm256_storeu_ps(pad.as_mut_ptr(), silu_x8(_mm256_loadu_ps(pad.as_ptr())));
        rest.copy_from_slice(&pad[..rest.len()]);
    }
}

/// SiLU x / (1 + e^-x) in place, f32, with [`exp_f32`].
pub fn silu_f32(y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { silu_f32_avx512(y) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has AVX2 and FMA.
            return unsafe { silu_f32_avx2(y) };
        }
    }
    silu_f32_lanes(y)
}

/// [`silu_f32`] as the row-major kernels of `isa` compute it (which the CPU must have): the
/// reference of the lane kernels' tests.
#[cfg(all(test, target_arch = "x86_64"))]
pub(super) fn silu_f32_on(isa: super::lanes::Isa, y: &mut [f32]) {
    assert!(isa.runs_here(), "SiLU on {isa:?}: this CPU does not have it");
    // SAFETY: the CPU has the ISA (asserted above).
    match isa {
        super::lanes::Isa::Avx512 => unsafe { silu_f32_avx512(y) },
        super::lanes::Isa::Avx2 => unsafe { silu_f32_avx2(y) },
    }
}

/// SiLU in place with the standard library's exponential (f64).
pub fn silu_exact<T: Real>(y: &mut [T]) {
    for v in y.iter_mut() {
        *v = *v / (T::one() + (-*v).exp());
    }
}

/// Independent partial sums of a LayerNorm row: lane l sums the elements l, l + LANES, ...,
/// then the lanes are added pairwise.
const LANES: usize = 16;

#[inline(always)]
fn lane_sum<T: Real>(row: &[T], f: impl Fn(T) -> T) -> T {
    let mut acc = [T::zero(); LANES];
    let mut chunks = row.chunks_exact(LANES);
    for c in &mut chunks {
        for l in 0..LANES {
            acc[l] += f(c[l]);
        }
    }
    for (l, &v) in chunks.remainder().iter().enumerate() {
        acc[l] += f(v);
    }
    // pairwise: four dependent additions instead of fifteen
    let mut w = LANES;
    while w > 1 {
        w /= 2;
        for l in 0..w {
            let v = acc[l + w];
            acc[l] += v;
        }
    }
    acc[0]
}

#[inline(always)]
fn layer_norm_lanes<T: Real>(h: &mut [T], width: usize, gamma: &[T], beta: &[T], eps: T) {
    let n = T::from(width).unwrap();
    for row in h.chunks_exact_mut(width) {
        let mean = lane_sum(row, |x| x) / n;
        let var = lane_sum(row, |x| (x - mean) * (x - mean)) / n;
        let inv = T::one() / (var + eps).sqrt();
        for ((x, &g), &b) in row.iter_mut().zip(gamma).zip(beta) {
            *x = (*x - mean) * inv * g + b;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn layer_norm_avx512<T: Real>(h: &mut [T], width: usize, gamma: &[T], beta: &[T], eps: T) {
    layer_norm_lanes(h, width, gamma, beta, eps)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn layer_norm_avx2<T: Real>(h: &mut [T], width: usize, gamma: &[T], beta: &[T], eps: T) {
    layer_norm_lanes(h, width, gamma, beta, eps)
}

/// LayerNorm of every row of `h` [rows, width]: (x - mean) / sqrt(var + eps) gamma + beta, the
/// variance biased as torch's.
pub fn layer_norm<T: Real>(h: &mut [T], width: usize, gamma: &[T], beta: &[T], eps: T) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { layer_norm_avx512(h, width, gamma, beta, eps) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has AVX2 and FMA.
            return unsafe { layer_norm_avx2(h, width, gamma, beta, eps) };
        }
    }
    layer_norm_lanes(h, width, gamma, beta, eps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_f32_is_within_two_ulp_of_libm() {
        let mut worst = 0.0f64;
        for k in -87_000..88_000 {
            let x = k as f32 * 1e-3 + 1.234e-4;
            let (a, b) = (exp_f32(x) as f64, (x as f64).exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 2.0 * f32::EPSILON as f64, "worst relative error {worst:e}");
        assert!(exp_f32(f32::NAN).is_nan());
        assert!(exp_f32(-1e4) > 0.0 && exp_f32(1e4).is_finite());
    }

    #[test]
    fn silu_f32_is_within_four_ulp_of_the_exact_function() {
        let mut y: Vec<f32> = (-87_000..88_000).map(|k| k as f32 * 1e-3 + 1.234e-4).collect();
        let x = y.clone();
        silu_f32(&mut y);
        for (&a, &v) in y.iter().zip(&x) {
            let want = v as f64 / (1.0 + (-v as f64).exp());
            assert!((a as f64 - want).abs() <= 4.0 * f32::EPSILON as f64 * want.abs() + 1e-37, "silu({v}) = {a}, not {want}");
        }
        let mut special = [f32::NAN, f32::INFINITY, 0.0, -0.0];
        silu_f32(&mut special);
        assert!(special[0].is_nan() && special[1] == f32::INFINITY && special[2] == 0.0 && special[3] == 0.0, "{special:?}");
    }

    #[test]
    fn kernels_equal_their_plain_definitions() {
        // n = 19: the GEMM; 48, 64, 80: the f32 kernel's column blocks, 1 and 3 its narrow
        // outputs (where the CPU has it)
        for n in [1, 3, 19, 48, 64, 80] {
            kernels_at(37, 6, n);
            kernels_at(9, 64, n);
        }
    }

    /// Every output of [`gemm_acc`] is the sum in its documented order, bit for bit, for f32 and
    /// f64, at shapes with every tile width and a remainder of rows; the values outside the
    /// product stay as they were.
    #[test]
    fn gemm_acc_is_the_ordered_sum_of_products() {
        fn check<T: Real>(rows: usize, k: usize, n: usize) {
            let v = |i: usize, a: usize, m: usize| T::of_f64(((i * a % m) as f64 - m as f64 / 2.0) * 0.0173 + 1e-3 * (i % 7) as f64);
            let x: Vec<T> = (0..rows * k).map(|i| v(i, 37, 101)).collect();
            let w: Vec<T> = (0..k * n).map(|i| v(i, 13, 29)).collect();
            let y0: Vec<T> = (0..rows * n + 3).map(|i| v(i, 7, 11)).collect();
            let mut y = y0.clone();
            gemm_acc(&x, rows, k, &w, n, &mut y);
            for r in 0..rows {
                for c in 0..n {
                    let mut want = y0[r * n + c];
                    for p in 0..k {
                        want = want + x[r * k + p] * w[p * n + c];
                    }
                    assert_eq!(y[r * n + c].to_f64().unwrap().to_bits(), want.to_f64().unwrap().to_bits(), "({r}, {c}) of {rows}x{k} by {k}x{n}");
                }
            }
            assert_eq!(&y[rows * n..], &y0[rows * n..], "beyond the product");
        }
        for (rows, k, n) in [(37, 6, 64), (9, 64, 3), (4, 16, 16), (5, 48, 19), (1, 1, 1), (7, 24, 13), (0, 8, 8), (6, 5, 30), (8, 3, 2), (4, 2, 7)] {
            check::<f32>(rows, k, n);
            check::<f64>(rows, k, n);
        }
    }

    fn kernels_at(rows: usize, k: usize, n: usize) {
        let x: Vec<f32> = (0..rows * k).map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.03).collect();
        let w: Vec<f32> = (0..n * k).map(|i| ((i * 13 % 29) as f32 - 14.0) * 0.05).collect();
        let b: Vec<f32> = (0..n).map(|i| i as f32 * 0.1 - 1.0).collect();
        // the outputs' old contents must not leak in (a kernel starts from the bias)
        let mut y = vec![f32::NAN; rows * n];
        let wt: Vec<f32> = (0..k * n).map(|i| w[(i % n) * k + i / n]).collect();
        dense(&x, rows, k, &wt, &b, &mut y, false);
        let mut fused = vec![f32::NAN; rows * n];
        dense(&x, rows, k, &wt, &b, &mut fused, true);
        let mut separate = y.clone();
        silu_f32(&mut separate);
        assert_eq!(fused, separate, "SiLU fused into the dense layer is the separate pass, bit for bit");
        for r in 0..rows {
            for c in 0..n {
                let want: f64 = b[c] as f64 + (0..k).map(|q| x[r * k + q] as f64 * w[c * k + q] as f64).sum::<f64>();
                assert!((y[r * n + c] as f64 - want).abs() <= 1e-5 * (1.0 + want.abs()), "dense ({r}, {c})");
            }
        }
        let mut s = y.clone();
        silu_f32(&mut s);
        for (a, v) in s.iter().zip(&y) {
            let want = *v as f64 / (1.0 + (-*v as f64).exp());
            assert!((*a as f64 - want).abs() <= 4.0 * f32::EPSILON as f64 * want.abs() + 1e-30, "silu({v}) = {a}, not {want}");
        }
        let (g, be): (Vec<f32>, Vec<f32>) = ((0..n).map(|i| 1.0 + i as f32 * 0.01).collect(), (0..n).map(|i| i as f32 * -0.02).collect());
        let mut ln = y.clone();
        layer_norm(&mut ln, n, &g, &be, 1e-5);
        for r in 0..rows {
            let row: Vec<f64> = y[r * n..(r + 1) * n].iter().map(|&v| v as f64).collect();
            let mean = row.iter().sum::<f64>() / n as f64;
            let var = row.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
            for c in 0..n {
                let want = (row[c] - mean) / (var + 1e-5).sqrt() * g[c] as f64 + be[c] as f64;
                assert!((ln[r * n + c] as f64 - want).abs() <= 1e-5 * (1.0 + want.abs()), "layer norm ({r}, {c})");
            }
        }
    }
}
