//! The f32 forward pass of a chain of MLPs in lane-major blocks, on CPUs with AVX-512 or AVX2
//! (with FMA; [`Isa`]): each block of [`LANE_ROWS`] rows (contacts or nodes) is transposed once
//! into a buffer [features][LANE_ROWS], so that every vector lane is a row. Then every layer, its SiLU and
//! the LayerNorm run on whole vectors, whatever the widths: a 3-wide output layer or a 16-wide
//! latent uses every lane, and the LayerNorm's sums over a row's features are sums of vectors
//! (no horizontal reduction). The block's activations (at most two of [widest layer] x 32
//! values) stay in L1 through all layers of the chain (a per-contact model's encoder and decoder
//! run as one chain), and the weights are read as broadcast scalars.
//!
//! The numbers are bit for bit those of the row-major AVX-512 kernels they replace (2026-12-16):
//! each output is the FMA chain from the bias over k in order, SiLU is [`super::kernels`]'s
//! (`silu_x16`), and the LayerNorm is [`super::kernels::layer_norm`]'s, with its 16 partial
//! sums added pairwise. Only the layout differs; the tests in this file compare a chain with
//! these scalar definitions. On AVX2 (2026-12-23: this project's machines are not all
//! AVX-512) the layers are the same FMA chains on 8-lane vectors, the LayerNorm the same
//! operations, SiLU AVX-512's on 8 lanes (`kernels::silu_x8`, with a 12-bit reciprocal
//! estimate where AVX-512 has a 14-bit one), and the transposes scalar loops: bit for bit the
//! row-major AVX2 definitions, which differ from AVX-512's in SiLU's reciprocal only. Before, AVX2 ran `kernels::dense`, matrixmultiply's
//! GEMM and a separate SiLU pass; the lane kernels took `gnn-train bench`'s network rate from
//! 9.3-11.6 to 14.2-20.5 GFLOP/s for H 16 depth 2, 28 to 43 for m0 and 29 to 38 for the M = 2
//! default model, one thread. (Without either, `kernels::dense` runs, whose sums are ordered
//! otherwise.)

/// Rows of one lane block: two AVX-512 vectors of 16 f32 per feature.
pub const LANE_ROWS: usize = 32;

/// The vector instructions a lane kernel runs on: AVX-512F with FMA (16 lanes a vector), or
/// AVX2 with FMA (8 lanes; the transposes are scalar loops there).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2,
}

impl Isa {
    /// The widest one this CPU has, if any.
    #[inline]
    pub fn detect() -> Option<Isa> {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            if std::arch::is_x86_feature_detected!("avx512f") && fma {
                return Some(Isa::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2") && fma {
                return Some(Isa::Avx2);
            }
        }
        None
    }

    /// Whether this CPU has it.
    pub fn runs_here(self) -> bool {
        match (self, Isa::detect()) {
            (_, None) => false,
            (Isa::Avx2, Some(_)) => true,
            (Isa::Avx512, Some(d)) => d == Isa::Avx512,
        }
    }
}

/// Whether this CPU runs the lane kernels (AVX-512F or AVX2, with FMA).
#[inline]
pub fn available() -> bool {
    Isa::detect().is_some()
}

/// One layer of a chain as the lane kernels read it: W^T [k, n] row-major, the bias [n], and
/// whether SiLU follows.
#[derive(Clone, Copy, Debug)]
pub struct LaneLayer<'a> {
    pub wt: &'a [f32],
    pub b: &'a [f32],
    pub k: usize,
    pub n: usize,
    pub silu: bool,
}

/// A step of a chain: a layer, or a LayerNorm (gamma, beta [n], eps) of the current values.
#[derive(Clone, Copy, Debug)]
pub enum LaneStep<'a> {
    Dense(LaneLayer<'a>),
    Norm { gamma: &'a [f32], beta: &'a [f32], eps: f32 },
}

/// Runs the chain `steps` (from `nin` inputs) on `rows` rows of x [rows, nin] into y [rows, nout]
/// (row-major), in blocks of [`LANE_ROWS`] rows, with the two block buffers `bufs` (grown to
/// [widest step] x LANE_ROWS values once; no allocation afterwards).
///
/// # Panics
/// If the CPU has neither ISA ([`available`]) or the sizes do not match.
pub fn run_chain<'a>(steps: impl Iterator<Item = LaneStep<'a>> + Clone, nin: usize, x: &[f32], rows: usize, y: &mut [f32], bufs: &mut [Vec<f32>; 2]) {
    let isa = Isa::detect().expect("the lane kernels need AVX-512F or AVX2, with FMA");
    run_chain_on(isa, steps, nin, x, rows, y, bufs)
}

/// [`run_chain`] on the instructions `isa` (which the CPU must have).
pub fn run_chain_on<'a>(isa: Isa, steps: impl Iterator<Item = LaneStep<'a>> + Clone, nin: usize, x: &[f32], rows: usize, y: &mut [f32], bufs: &mut [Vec<f32>; 2]) {
    assert!(x.len() >= rows * nin, "chain input size");
    run_chain_from(isa, steps, nin, rows, |r0, m, xt| to_lanes(isa, &x[r0 * nin..(r0 + m) * nin], nin, m, xt), y, bufs)
}

/// [`run_chain_on`] with the inputs of each block written by `fill(r0, m, xt)`: rows r0..r0 + m
/// into xt [nin][LANE_ROWS], the rows m.. zero.
///
/// # Panics
/// If the CPU does not have `isa`, or the sizes do not match.
pub fn run_chain_from<'a>(isa: Isa, steps: impl Iterator<Item = LaneStep<'a>> + Clone, nin: usize, rows: usize, mut fill: impl FnMut(usize, usize, &mut [f32]), y: &mut [f32], bufs: &mut [Vec<f32>; 2]) {
    assert!(isa.runs_here(), "the lane kernels on {isa:?}: this CPU does not have it");
    let mut width = nin;
    let mut widest = nin;
    for s in steps.clone() {
        match s {
            LaneStep::Dense(l) => {
                assert!(l.k == width && l.wt.len() == l.k * l.n && l.b.len() == l.n, "a layer of {} inputs after {width} values", l.k);
                width = l.n;
            }
            LaneStep::Norm { gamma, beta, .. } => assert!(gamma.len() == width && beta.len() == width, "a LayerNorm of {} values after {width}", gamma.len()),
        }
        widest = widest.max(width);
    }
    let nout = width;
    assert!(y.len() >= rows * nout, "chain output size");
    for b in bufs.iter_mut() {
        if b.len() < widest * LANE_ROWS {
            b.resize(widest * LANE_ROWS, 0.0);
        }
    }
    let [a, b] = bufs;
    let mut r0 = 0;
    while r0 < rows {
        let m = LANE_ROWS.min(rows - r0);
        fill(r0, m, &mut a[..nin * LANE_ROWS]);
        let (mut src, mut dst) = (&mut *a, &mut *b);
        let mut k = nin;
        for s in steps.clone() {
            match s {
                LaneStep::Dense(l) => {
                    // SAFETY: the CPU has `isa` (asserted above); src holds k x 32 and
                    // dst n x 32 values (grown to the widest step), W^T k x n and b n.
                    unsafe {
                        match isa {
                            Isa::Avx512 => dense_avx512(src.as_ptr(), k, l.wt.as_ptr(), l.b.as_ptr(), l.n, dst.as_mut_ptr(), l.silu),
                            Isa::Avx2 => dense_avx2(src.as_ptr(), k, l.wt.as_ptr(), l.b.as_ptr(), l.n, dst.as_mut_ptr(), l.silu),
                        }
                    };
                    std::mem::swap(&mut src, &mut dst);
                    k = l.n;
                }
                LaneStep::Norm { gamma, beta, eps } => {
                    // SAFETY: as above; src holds k x 32 values, gamma and beta k.
                    unsafe {
                        match isa {
                            Isa::Avx512 => layer_norm_avx512(src.as_mut_ptr(), k, gamma.as_ptr(), beta.as_ptr(), eps),
                            Isa::Avx2 => layer_norm_avx2(src.as_mut_ptr(), k, gamma.as_ptr(), beta.as_ptr(), eps),
                        }
                    };
                }
            }
        }
        from_lanes(isa, &src[..nout * LANE_ROWS], nout, m, &mut y[r0 * nout..(r0 + m) * nout]);
        r0 += m;
    }
}

/// x [m, k] row-major into xt [k][LANE_ROWS]; the rows m.. of the block are zero.
fn to_lanes(isa: Isa, x: &[f32], k: usize, m: usize, xt: &mut [f32]) {
    assert!(m <= LANE_ROWS && x.len() >= m * k && xt.len() >= k * LANE_ROWS, "lane block sizes");
    match isa {
        // SAFETY: AVX-512F (run_chain_from asserts the ISA); the sizes are checked above.
        Isa::Avx512 => unsafe { to_lanes_avx512(x.as_ptr(), k, m, xt.as_mut_ptr()) },
        // SAFETY: AVX2 (as above); the sizes are checked above.
        Isa::Avx2 => unsafe { to_lanes_avx2(x.as_ptr(), k, m, xt.as_mut_ptr()) },
    }
}

/// The first m rows of yt [n][LANE_ROWS] into y [m, n] row-major.
fn from_lanes(isa: Isa, yt: &[f32], n: usize, m: usize, y: &mut [f32]) {
    assert!(m <= LANE_ROWS && y.len() >= m * n && yt.len() >= n * LANE_ROWS, "lane block sizes");
    match isa {
        // SAFETY: as in to_lanes.
        Isa::Avx512 => unsafe { from_lanes_avx512(yt.as_ptr(), n, m, y.as_mut_ptr()) },
        // SAFETY: as in to_lanes.
        Isa::Avx2 => unsafe { from_lanes_avx2(yt.as_ptr(), n, m, y.as_mut_ptr()) },
    }
}

/// The mask of the first `n` (at most 8) lanes of an AVX2 vector (the sign bit of each lane).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn first8(n: usize) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    _mm256_cmpgt_epi32(_mm256_set1_epi32(n as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7))
}

/// Transposes the 8 x 8 matrix whose rows are the 8 vectors: unpacks and shuffles within the
/// 128-bit halves (4 x 4 blocks), then the halves across vectors.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn transpose8(r: &mut [std::arch::x86_64::__m256; 8]) {
    use std::arch::x86_64::*;
    let mut t = [_mm256_setzero_ps(); 8];
    for p in 0..4 {
        t[2 * p] = _mm256_unpacklo_ps(r[2 * p], r[2 * p + 1]);
        t[2 * p + 1] = _mm256_unpackhi_ps(r[2 * p], r[2 * p + 1]);
    }
    // u[4g + c]: column c of each half, rows 4g..4g+4
    let mut u = [_mm256_setzero_ps(); 8];
    for g in 0..2 {
        let b = 4 * g;
        u[b] = _mm256_shuffle_ps::<0x44>(t[b], t[b + 2]);
        u[b + 1] = _mm256_shuffle_ps::<0xEE>(t[b], t[b + 2]);
        u[b + 2] = _mm256_shuffle_ps::<0x44>(t[b + 1], t[b + 3]);
        u[b + 3] = _mm256_shuffle_ps::<0xEE>(t[b + 1], t[b + 3]);
    }
    for c in 0..4 {
        r[c] = _mm256_permute2f128_ps::<0x20>(u[c], u[4 + c]);
        r[4 + c] = _mm256_permute2f128_ps::<0x31>(u[c], u[4 + c]);
    }
}

/// [`to_lanes`] in tiles of 8 rows by 8 features: masked loads of the rows, a transpose in
/// registers, stores of the feature vectors.
///
/// # Safety
/// AVX2; x holds m x k values and xt k x 32, m <= 32.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn to_lanes_avx2(x: *const f32, k: usize, m: usize, xt: *mut f32) {
    use std::arch::x86_64::*;
    for r0 in (0..LANE_ROWS).step_by(8) {
        for q0 in (0..k).step_by(8) {
            let cols = (k - q0).min(8);
            let mask = first8(cols);
            let mut t = [_mm256_setzero_ps(); 8];
            for (r, v) in t.iter_mut().enumerate() {
                if r0 + r < m {
                    *v = _mm256_maskload_ps(x.add((r0 + r) * k + q0), mask);
                }
            }
            transpose8(&mut t);
            for (c, v) in t.iter().enumerate().take(cols) {
                _mm256_storeu_ps(xt.add((q0 + c) * LANE_ROWS + r0), *v);
            }
        }
    }
}

/// [`from_lanes`] in tiles of 8 features by 8 rows.
///
/// # Safety
/// AVX2; yt holds n x 32 values and y m x n, m <= 32.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn from_lanes_avx2(yt: *const f32, n: usize, m: usize, y: *mut f32) {
    use std::arch::x86_64::*;
    for r0 in (0..m).step_by(8) {
        for c0 in (0..n).step_by(8) {
            let cols = (n - c0).min(8);
            let mut t = [_mm256_setzero_ps(); 8];
            for (c, v) in t.iter_mut().enumerate().take(cols) {
                *v = _mm256_loadu_ps(yt.add((c0 + c) * LANE_ROWS + r0));
            }
            transpose8(&mut t);
            for (r, v) in t.iter().enumerate().take((m - r0).min(8)) {
                let to = y.add((r0 + r) * n + c0);
                if cols == 8 {
                    _mm256_storeu_ps(to, *v);
                } else {
                    // not a masked store, which Zen 2 runs slowly (microcoded)
                    let mut row = [0.0f32; 8];
                    _mm256_storeu_ps(row.as_mut_ptr(), *v);
                    std::ptr::copy_nonoverlapping(row.as_ptr(), to, cols);
                }
            }
        }
    }
}

/// [`edge_inputs_to_lanes`] on AVX2: the rows gathered 8 at a time, added and multiplied as
/// rows, and transposed in registers.
///
/// # Safety
/// As [`edge_inputs_to_lanes`]: the offsets in `idx` are rows of e and v; AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn edge_inputs_avx2(e: *const f32, v: *const f32, h: usize, idx: &[(usize, usize, usize)], xt: *mut f32) {
    use std::arch::x86_64::*;
    let m = idx.len();
    for r0 in (0..LANE_ROWS).step_by(8) {
        for c0 in (0..h).step_by(8) {
            let mask = first8(h - c0);
            let (mut te, mut ts, mut tp) = ([_mm256_setzero_ps(); 8], [_mm256_setzero_ps(); 8], [_mm256_setzero_ps(); 8]);
            for r in 0..8 {
                if r0 + r < m {
                    let (ke, a, b) = idx[r0 + r];
                    te[r] = _mm256_maskload_ps(e.add(ke + c0), mask);
                    let (vi, vj) = (_mm256_maskload_ps(v.add(a + c0), mask), _mm256_maskload_ps(v.add(b + c0), mask));
                    ts[r] = _mm256_add_ps(vi, vj);
                    tp[r] = _mm256_mul_ps(vi, vj);
                }
            }
            for (part, t) in [&mut te, &mut ts, &mut tp].into_iter().enumerate() {
                transpose8(t);
                for (c, x) in t.iter().enumerate().take((h - c0).min(8)) {
                    _mm256_storeu_ps(xt.add((part * h + c0 + c) * LANE_ROWS + r0), *x);
                }
            }
        }
    }
}

/// The mask of the first `n` (at most 16) lanes.
#[inline(always)]
fn first(n: usize) -> u16 {
    if n >= 16 {
        0xffff
    } else {
        (1u16 << n) - 1
    }
}

/// [`to_lanes`] in tiles of 16 rows by 16 features: masked loads of the rows, a transpose in
/// registers, stores of the feature vectors.
///
/// # Safety
/// AVX-512F; x holds m x k values and xt k x 32, m <= 32.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn to_lanes_avx512(x: *const f32, k: usize, m: usize, xt: *mut f32) {
    use std::arch::x86_64::*;
    for half in 0..2 {
        let r0 = half * 16;
        for q0 in (0..k).step_by(16) {
            let mask = first(k - q0);
            let mut t = [_mm512_setzero_ps(); 16];
            for (r, v) in t.iter_mut().enumerate() {
                if r0 + r < m {
                    *v = _mm512_maskz_loadu_ps(mask, x.add((r0 + r) * k + q0));
                }
            }
            transpose16(&mut t);
            for (c, v) in t.iter().enumerate().take((k - q0).min(16)) {
                _mm512_storeu_ps(xt.add((q0 + c) * LANE_ROWS + r0), *v);
            }
        }
    }
}

/// [`from_lanes`] in tiles of 16 features by 16 rows.
///
/// # Safety
/// AVX-512F; yt holds n x 32 values and y m x n, m <= 32.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn from_lanes_avx512(yt: *const f32, n: usize, m: usize, y: *mut f32) {
    use std::arch::x86_64::*;
    for half in 0..2 {
        let r0 = half * 16;
        if r0 >= m {
            break;
        }
        for c0 in (0..n).step_by(16) {
            let cols = (n - c0).min(16);
            let mut t = [_mm512_setzero_ps(); 16];
            for (c, v) in t.iter_mut().enumerate().take(cols) {
                *v = _mm512_loadu_ps(yt.add((c0 + c) * LANE_ROWS + r0));
            }
            transpose16(&mut t);
            for (r, v) in t.iter().enumerate().take((m - r0).min(16)) {
                _mm512_mask_storeu_ps(y.add((r0 + r) * n + c0), first(cols), *v);
            }
        }
    }
}

/// Transposes the 16 x 16 matrix whose rows are the 16 vectors: within 128-bit lanes by
/// unpacks and shuffles (4 x 4 blocks), then the 128-bit lanes across vectors.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn transpose16(r: &mut [std::arch::x86_64::__m512; 16]) {
    use std::arch::x86_64::*;
    let mut t = [_mm512_setzero_ps(); 16];
    for p in 0..8 {
        t[2 * p] = _mm512_unpacklo_ps(r[2 * p], r[2 * p + 1]);
        t[2 * p + 1] = _mm512_unpackhi_ps(r[2 * p], r[2 * p + 1]);
    }
    // u[4g + c]: column c of each 128-bit lane, rows 4g..4g+4
    let mut u = [_mm512_setzero_ps(); 16];
    for g in 0..4 {
        let b = 4 * g;
        u[b] = _mm512_shuffle_ps::<0x44>(t[b], t[b + 2]);
        u[b + 1] = _mm512_shuffle_ps::<0xEE>(t[b], t[b + 2]);
        u[b + 2] = _mm512_shuffle_ps::<0x44>(t[b + 1], t[b + 3]);
        u[b + 3] = _mm512_shuffle_ps::<0xEE>(t[b + 1], t[b + 3]);
    }
    for p in 0..4 {
        let v0 = _mm512_shuffle_f32x4::<0x88>(u[p], u[4 + p]);
        let w0 = _mm512_shuffle_f32x4::<0xDD>(u[p], u[4 + p]);
        let v1 = _mm512_shuffle_f32x4::<0x88>(u[8 + p], u[12 + p]);
        let w1 = _mm512_shuffle_f32x4::<0xDD>(u[8 + p], u[12 + p]);
        r[p] = _mm512_shuffle_f32x4::<0x88>(v0, v1);
        r[8 + p] = _mm512_shuffle_f32x4::<0xDD>(v0, v1);
        r[4 + p] = _mm512_shuffle_f32x4::<0x88>(w0, w1);
        r[12 + p] = _mm512_shuffle_f32x4::<0xDD>(w0, w1);
    }
}

/// The inputs [e, v_i + v_j, v_i * v_j] [3H] of the edges `edges` (m of them, at most 32) of a
/// message-passing step, from the edge latents e [edges, H] and node latents v [nodes, H], into
/// xt [3H][LANE_ROWS] (rows m.. zero): the rows gathered 16 at a time, added and multiplied as
/// rows, and transposed in registers (the numbers of the row-major `network::edge_inputs`).
///
/// On AVX2 the same, 8 rows at a time.
///
/// # Panics
/// If an index is beyond e or v, or the CPU does not have `isa`.
#[allow(clippy::too_many_arguments)]
pub fn edge_inputs_to_lanes(isa: Isa, e: &[f32], v: &[f32], h: usize, ei: &[u32], ej: &[u32], edges: impl Fn(usize) -> usize, m: usize, xt: &mut [f32]) {
    assert!(isa.runs_here() && m <= LANE_ROWS && xt.len() >= 3 * h * LANE_ROWS, "lane block sizes");
    let mut idx = [(0usize, 0usize, 0usize); LANE_ROWS];
    for (r, slot) in idx.iter_mut().enumerate().take(m) {
        let k = edges(r);
        let (a, b) = (ei[k] as usize, ej[k] as usize);
        assert!((k + 1) * h <= e.len() && (a.max(b) + 1) * h <= v.len(), "edge {k} or its nodes beyond the latents");
        *slot = (k * h, a * h, b * h);
    }
    if isa == Isa::Avx2 {
        // SAFETY: AVX2 (asserted); every row read is within e or v (asserted), xt holds 3H x 32.
        return unsafe { edge_inputs_avx2(e.as_ptr(), v.as_ptr(), h, &idx[..m], xt.as_mut_ptr()) };
    }
    // SAFETY: AVX-512F (asserted); every row read is within e or v (asserted), xt holds 3H x 32.
    unsafe { edge_inputs_avx512(e.as_ptr(), v.as_ptr(), h, &idx[..m], xt.as_mut_ptr()) }
}

/// # Safety
/// As [`edge_inputs_to_lanes`]: the offsets in `idx` are rows of e and v.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn edge_inputs_avx512(e: *const f32, v: *const f32, h: usize, idx: &[(usize, usize, usize)], xt: *mut f32) {
    use std::arch::x86_64::*;
    let m = idx.len();
    for half in 0..2 {
        let r0 = half * 16;
        for c0 in (0..h).step_by(16) {
            let mask = first(h - c0);
            let (mut te, mut ts, mut tp) = ([_mm512_setzero_ps(); 16], [_mm512_setzero_ps(); 16], [_mm512_setzero_ps(); 16]);
            for r in 0..16 {
                if r0 + r < m {
                    let (ke, a, b) = idx[r0 + r];
                    te[r] = _mm512_maskz_loadu_ps(mask, e.add(ke + c0));
                    let (vi, vj) = (_mm512_maskz_loadu_ps(mask, v.add(a + c0)), _mm512_maskz_loadu_ps(mask, v.add(b + c0)));
                    ts[r] = _mm512_add_ps(vi, vj);
                    tp[r] = _mm512_mul_ps(vi, vj);
                }
            }
            for (part, t) in [&mut te, &mut ts, &mut tp].into_iter().enumerate() {
                transpose16(t);
                for (c, x) in t.iter().enumerate().take((h - c0).min(16)) {
                    _mm512_storeu_ps(xt.add((part * h + c0 + c) * LANE_ROWS + r0), *x);
                }
            }
        }
    }
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn edge_inputs_avx512(_: *const f32, _: *const f32, _: usize, _: &[(usize, usize, usize)], _: *mut f32) {
    unreachable!("lane kernels without x86-64")
}

/// yt [n][32] = b + xt [k][32] W^T (and SiLU when `silu`), in column blocks of 8 outputs (16
/// accumulators: 8 columns of two vectors) and a narrower last block.
///
/// # Safety
/// AVX-512F and FMA; the pointers hold these blocks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn dense_avx512(xt: *const f32, k: usize, wt: *const f32, b: *const f32, n: usize, yt: *mut f32, silu: bool) {
    let mut c0 = 0;
    while n - c0 >= 8 {
        columns::<8>(xt, k, wt, b, n, c0, yt, silu);
        c0 += 8;
    }
    match n - c0 {
        0 => {}
        1 => columns::<1>(xt, k, wt, b, n, c0, yt, silu),
        2 => columns::<2>(xt, k, wt, b, n, c0, yt, silu),
        3 => columns::<3>(xt, k, wt, b, n, c0, yt, silu),
        4 => columns::<4>(xt, k, wt, b, n, c0, yt, silu),
        5 => columns::<5>(xt, k, wt, b, n, c0, yt, silu),
        6 => columns::<6>(xt, k, wt, b, n, c0, yt, silu),
        _ => columns::<7>(xt, k, wt, b, n, c0, yt, silu),
    }
}

/// The NB outputs c0.. of a block: accumulators from the bias, then per input q one load of the
/// two row vectors and NB broadcasts of W^T[q, c], the FMA x w + acc (the order of the row-major
/// kernel's chain).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn columns<const NB: usize>(xt: *const f32, k: usize, wt: *const f32, b: *const f32, n: usize, c0: usize, yt: *mut f32, silu: bool) {
    use std::arch::x86_64::*;
    let mut lo = [_mm512_setzero_ps(); NB];
    let mut hi = [_mm512_setzero_ps(); NB];
    for j in 0..NB {
        let bj = _mm512_set1_ps(*b.add(c0 + j));
        lo[j] = bj;
        hi[j] = bj;
    }
    for q in 0..k {
        let x0 = _mm512_loadu_ps(xt.add(q * LANE_ROWS));
        let x1 = _mm512_loadu_ps(xt.add(q * LANE_ROWS + 16));
        let w = wt.add(q * n + c0);
        for j in 0..NB {
            let wj = _mm512_set1_ps(*w.add(j));
            lo[j] = _mm512_fmadd_ps(x0, wj, lo[j]);
            hi[j] = _mm512_fmadd_ps(x1, wj, hi[j]);
        }
    }
    for j in 0..NB {
        let (mut a, mut c) = (lo[j], hi[j]);
        if silu {
            a = super::kernels::silu_x16(a);
            c = super::kernels::silu_x16(c);
        }
        let dst = yt.add((c0 + j) * LANE_ROWS);
        _mm512_storeu_ps(dst, a);
        _mm512_storeu_ps(dst.add(16), c);
    }
}

/// LayerNorm of every row (lane) of yt [n][32] in place, as [`super::kernels::layer_norm`]: the
/// mean and the biased variance as 16 partial sums (feature c into sum c mod 16, in order)
/// added pairwise, then (x - mean) / sqrt(var + eps) gamma + beta, without fused operations.
///
/// # Safety
/// AVX-512F; yt holds n x 32 values, gamma and beta n.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn layer_norm_avx512(yt: *mut f32, n: usize, gamma: *const f32, beta: *const f32, eps: f32) {
    use std::arch::x86_64::*;
    const P: usize = 16;
    let nv = _mm512_set1_ps(n as f32);
    for half in 0..2 {
        let base = yt.add(half * 16);
        let mut acc = [_mm512_setzero_ps(); P];
        for c in 0..n {
            acc[c % P] = _mm512_add_ps(acc[c % P], _mm512_loadu_ps(base.add(c * LANE_ROWS)));
        }
        let mean = _mm512_div_ps(pairwise(&mut acc), nv);
        let mut acc = [_mm512_setzero_ps(); P];
        for c in 0..n {
            let d = _mm512_sub_ps(_mm512_loadu_ps(base.add(c * LANE_ROWS)), mean);
            acc[c % P] = _mm512_add_ps(acc[c % P], _mm512_mul_ps(d, d));
        }
        let var = _mm512_div_ps(pairwise(&mut acc), nv);
        let inv = _mm512_div_ps(_mm512_set1_ps(1.0), _mm512_sqrt_ps(_mm512_add_ps(var, _mm512_set1_ps(eps))));
        for c in 0..n {
            let at = base.add(c * LANE_ROWS);
            let v = _mm512_add_ps(_mm512_mul_ps(_mm512_mul_ps(_mm512_sub_ps(_mm512_loadu_ps(at), mean), inv), _mm512_set1_ps(*gamma.add(c))), _mm512_set1_ps(*beta.add(c)));
            _mm512_storeu_ps(at, v);
        }
    }
}

/// The 16 partial sums added pairwise (8 + 8, 4 + 4, 2 + 2, 1 + 1), as `kernels::lane_sum`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pairwise(acc: &mut [std::arch::x86_64::__m512; 16]) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    let mut w = 16;
    while w > 1 {
        w /= 2;
        for l in 0..w {
            acc[l] = _mm512_add_ps(acc[l], acc[l + w]);
        }
    }
    acc[0]
}

/// [`dense_avx512`] on AVX2: each half block of 16 rows (two vectors of 8) in column blocks of
/// 6 outputs (12 accumulators) and a narrower last block; the same FMA chain per output, and
/// SiLU as [`super::kernels::silu_x8`] (that of the row-major AVX2 kernels).
///
/// # Safety
/// AVX2 and FMA; the pointers hold these blocks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dense_avx2(xt: *const f32, k: usize, wt: *const f32, b: *const f32, n: usize, yt: *mut f32, silu: bool) {
    for half in 0..2 {
        let (x, y) = (xt.add(16 * half), yt.add(16 * half));
        let mut c0 = 0;
        while n - c0 >= 6 {
            columns_avx2::<6>(x, k, wt, b, n, c0, y, silu);
            c0 += 6;
        }
        match n - c0 {
            0 => {}
            1 => columns_avx2::<1>(x, k, wt, b, n, c0, y, silu),
            2 => columns_avx2::<2>(x, k, wt, b, n, c0, y, silu),
            3 => columns_avx2::<3>(x, k, wt, b, n, c0, y, silu),
            4 => columns_avx2::<4>(x, k, wt, b, n, c0, y, silu),
            _ => columns_avx2::<5>(x, k, wt, b, n, c0, y, silu),
        }
    }
}

/// The NB outputs c0.. of 16 rows of a block (x and y offset to the first row) on AVX2, as
/// [`columns`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn columns_avx2<const NB: usize>(xt: *const f32, k: usize, wt: *const f32, b: *const f32, n: usize, c0: usize, yt: *mut f32, silu: bool) {
    use std::arch::x86_64::*;
    let mut lo = [_mm256_setzero_ps(); NB];
    let mut hi = [_mm256_setzero_ps(); NB];
    for j in 0..NB {
        let bj = _mm256_set1_ps(*b.add(c0 + j));
        lo[j] = bj;
        hi[j] = bj;
    }
    for q in 0..k {
        let x0 = _mm256_loadu_ps(xt.add(q * LANE_ROWS));
        let x1 = _mm256_loadu_ps(xt.add(q * LANE_ROWS + 8));
        let w = wt.add(q * n + c0);
        for j in 0..NB {
            let wj = _mm256_set1_ps(*w.add(j));
            lo[j] = _mm256_fmadd_ps(x0, wj, lo[j]);
            hi[j] = _mm256_fmadd_ps(x1, wj, hi[j]);
        }
    }
    for j in 0..NB {
        let (mut a, mut c) = (lo[j], hi[j]);
        if silu {
            a = super::kernels::silu_x8(a);
            c = super::kernels::silu_x8(c);
        }
        let dst = yt.add((c0 + j) * LANE_ROWS);
        _mm256_storeu_ps(dst, a);
        _mm256_storeu_ps(dst.add(8), c);
    }
}

/// [`layer_norm_avx512`] on AVX2 (four vectors of 8 lanes a block), the same operations.
///
/// # Safety
/// AVX2; yt holds n x 32 values, gamma and beta n.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn layer_norm_avx2(yt: *mut f32, n: usize, gamma: *const f32, beta: *const f32, eps: f32) {
    use std::arch::x86_64::*;
    const P: usize = 16;
    let nv = _mm256_set1_ps(n as f32);
    for quarter in 0..4 {
        let base = yt.add(quarter * 8);
        let mut acc = [_mm256_setzero_ps(); P];
        for c in 0..n {
            acc[c % P] = _mm256_add_ps(acc[c % P], _mm256_loadu_ps(base.add(c * LANE_ROWS)));
        }
        let mean = _mm256_div_ps(pairwise_avx2(&mut acc), nv);
        let mut acc = [_mm256_setzero_ps(); P];
        for c in 0..n {
            let d = _mm256_sub_ps(_mm256_loadu_ps(base.add(c * LANE_ROWS)), mean);
            acc[c % P] = _mm256_add_ps(acc[c % P], _mm256_mul_ps(d, d));
        }
        let var = _mm256_div_ps(pairwise_avx2(&mut acc), nv);
        let inv = _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_sqrt_ps(_mm256_add_ps(var, _mm256_set1_ps(eps))));
        for c in 0..n {
            let at = base.add(c * LANE_ROWS);
            let v = _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(at), mean), inv), _mm256_set1_ps(*gamma.add(c))), _mm256_set1_ps(*beta.add(c)));
            _mm256_storeu_ps(at, v);
        }
    }
}

/// [`pairwise`] on AVX2 vectors.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pairwise_avx2(acc: &mut [std::arch::x86_64::__m256; 16]) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let mut w = 16;
    while w > 1 {
        w /= 2;
        for l in 0..w {
            acc[l] = _mm256_add_ps(acc[l], acc[l + w]);
        }
    }
    acc[0]
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn dense_avx2(_: *const f32, _: usize, _: *const f32, _: *const f32, _: usize, _: *mut f32, _: bool) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn layer_norm_avx2(_: *mut f32, _: usize, _: *const f32, _: *const f32, _: f32) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn dense_avx512(_: *const f32, _: usize, _: *const f32, _: *const f32, _: usize, _: *mut f32, _: bool) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn layer_norm_avx512(_: *mut f32, _: usize, _: *const f32, _: *const f32, _: f32) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn to_lanes_avx512(_: *const f32, _: usize, _: usize, _: *mut f32) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn from_lanes_avx512(_: *const f32, _: usize, _: usize, _: *mut f32) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn to_lanes_avx2(_: *const f32, _: usize, _: usize, _: *mut f32) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn from_lanes_avx2(_: *const f32, _: usize, _: usize, _: *mut f32) {
    unreachable!("lane kernels without x86-64")
}
#[cfg(not(target_arch = "x86_64"))]
unsafe fn edge_inputs_avx2(_: *const f32, _: *const f32, _: usize, _: &[(usize, usize, usize)], _: *mut f32) {
    unreachable!("lane kernels without x86-64")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row-major definitions, scalar: y = b, then y = x w + y (one fused multiply-add) over
    /// k in order; SiLU of the kernels; LayerNorm with 16 partial sums added pairwise.
    fn reference(isa: Isa, steps: &[LaneStep], nin: usize, x: &[f32], rows: usize) -> Vec<f32> {
        let mut cur: Vec<f32> = x[..rows * nin].to_vec();
        let mut k = nin;
        for s in steps {
            match *s {
                LaneStep::Dense(l) => {
                    let mut y = vec![0f32; rows * l.n];
                    for r in 0..rows {
                        for c in 0..l.n {
                            let mut acc = l.b[c];
                            for q in 0..k {
                                acc = cur[r * k + q].mul_add(l.wt[q * l.n + c], acc);
                            }
                            y[r * l.n + c] = acc;
                        }
                    }
                    if l.silu {
                        // the SiLU of the row-major kernels on this ISA
                        super::super::kernels::silu_f32_on(isa, &mut y)
                    }
                    cur = y;
                    k = l.n;
                }
                LaneStep::Norm { gamma, beta, eps } => {
                    for row in cur.chunks_exact_mut(k) {
                        let psum = |f: &dyn Fn(f32) -> f32| {
                            let mut acc = [0f32; 16];
                            for (c, &v) in row.iter().enumerate() {
                                acc[c % 16] += f(v);
                            }
                            let mut w = 16;
                            while w > 1 {
                                w /= 2;
                                for l in 0..w {
                                    acc[l] += acc[l + w];
                                }
                            }
                            acc[0]
                        };
                        let mean = psum(&|v| v) / k as f32;
                        let var = psum(&|v| (v - mean) * (v - mean)) / k as f32;
                        let inv = 1.0 / (var + eps).sqrt();
                        for (c, v) in row.iter_mut().enumerate() {
                            *v = (*v - mean) * inv * gamma[c] + beta[c];
                        }
                    }
                }
            }
        }
        cur
    }

    fn values(n: usize, seed: usize, scale: f32) -> Vec<f32> {
        (0..n).map(|i| (((i * 7919 + seed * 104_729) % 2003) as f32 / 1001.5 - 1.0) * scale).collect()
    }

    #[test]
    fn a_chain_in_lanes_is_the_row_major_definition_bit_for_bit() {
        let isas: Vec<Isa> = [Isa::Avx512, Isa::Avx2].into_iter().filter(|i| i.runs_here()).collect();
        if isas.is_empty() {
            eprintln!("no AVX-512 or AVX2: the lane kernels do not run here");
            return;
        }
        for isa in isas {
            chain_on(isa);
        }
    }

    /// The transposes into and out of lanes and the edge inputs of a message-passing step, on
    /// every ISA the CPU has, against their scalar definitions at widths around the vector
    /// widths and block sizes up to one full block.
    #[test]
    fn the_lane_transposes_and_edge_inputs_are_their_definitions() {
        for isa in [Isa::Avx512, Isa::Avx2].into_iter().filter(|i| i.runs_here()) {
            for k in [1, 3, 5, 8, 9, 16, 17, 19, 32, 48] {
                for m in [1, 7, 8, 9, 16, 17, 31, 32] {
                    let x = values(m * k, k + m, 1.0);
                    let mut xt = vec![f32::NAN; k * LANE_ROWS];
                    to_lanes(isa, &x, k, m, &mut xt);
                    for q in 0..k {
                        for r in 0..LANE_ROWS {
                            let want = if r < m { x[r * k + q] } else { 0.0 };
                            assert!(xt[q * LANE_ROWS + r].to_bits() == want.to_bits(), "{isa:?} to_lanes k {k} m {m}: feature {q} row {r}");
                        }
                    }
                    let yt = values(k * LANE_ROWS, 3 * k + m, 1.0);
                    let mut y = vec![f32::NAN; m * k + 5];
                    from_lanes(isa, &yt, k, m, &mut y);
                    for r in 0..m {
                        for c in 0..k {
                            assert!(y[r * k + c].to_bits() == yt[c * LANE_ROWS + r].to_bits(), "{isa:?} from_lanes n {k} m {m}: row {r} column {c}");
                        }
                    }
                    assert!(y[m * k..].iter().all(|v| v.is_nan()), "{isa:?} from_lanes n {k} m {m} wrote past the rows");
                    // edges among 11 nodes, edge k of the block taking latent row 2r + 1
                    let h = k;
                    let (e, v) = (values((2 * LANE_ROWS + 2) * h, h, 1.5), values(11 * h, h + 1, 1.5));
                    let ei: Vec<u32> = (0..2 * LANE_ROWS as u32 + 2).map(|r| (r * 7) % 11).collect();
                    let ej: Vec<u32> = (0..2 * LANE_ROWS as u32 + 2).map(|r| (r * 3 + 5) % 11).collect();
                    let mut xt = vec![f32::NAN; 3 * h * LANE_ROWS];
                    edge_inputs_to_lanes(isa, &e, &v, h, &ei, &ej, |r| 2 * r + 1, m, &mut xt);
                    for r in 0..LANE_ROWS {
                        let kk = 2 * r + 1;
                        for c in 0..h {
                            let (vi, vj) = (v[ei[kk] as usize * h + c], v[ej[kk] as usize * h + c]);
                            let want = if r < m { [e[kk * h + c], vi + vj, vi * vj] } else { [0.0; 3] };
                            for (part, w) in want.iter().enumerate() {
                                assert!(xt[(part * h + c) * LANE_ROWS + r].to_bits() == w.to_bits(), "{isa:?} edge inputs h {h} m {m}: part {part} column {c} row {r}");
                            }
                        }
                    }
                }
            }
        }
    }

    fn chain_on(isa: Isa) {
        // widths: 16 and 64 (latents), 3 and 1 (outputs), 19 and 48 (odd and processor-like)
        for (nin, h, nout, depth) in [(6, 16, 3, 1), (6, 16, 3, 2), (7, 32, 3, 1), (48, 16, 16, 1), (96, 32, 32, 2), (6, 64, 3, 2), (5, 19, 1, 3), (3, 48, 2, 1)] {
            let mut w = Vec::new();
            let mut k = nin;
            for d in 0..=depth {
                let n = if d == depth { nout } else { h };
                w.push((values(k * n, d + 1, 0.6 / (k as f32).sqrt() * 2.0), values(n, d + 11, 0.3), k, n));
                k = n;
            }
            let (g, be) = (values(nout.max(h), 31, 0.5).iter().map(|v| 1.0 + v).collect::<Vec<f32>>(), values(nout.max(h), 37, 0.2));
            let mut steps: Vec<LaneStep> = w.iter().enumerate().map(|(d, (wt, b, k, n))| LaneStep::Dense(LaneLayer { wt, b, k: *k, n: *n, silu: d < depth })).collect();
            // a LayerNorm after the chain, and a second chain after it (encoder, then decoder)
            steps.push(LaneStep::Norm { gamma: &g[..nout], beta: &be[..nout], eps: 1e-5 });
            let w2 = (values(nout * 3, 5, 0.4), values(3, 6, 0.1));
            steps.push(LaneStep::Dense(LaneLayer { wt: &w2.0, b: &w2.1, k: nout, n: 3, silu: false }));
            for rows in [1, 5, 31, 32, 33, 100] {
                let x = values(rows * nin, rows, 2.0);
                let want = reference(isa, &steps, nin, &x, rows);
                // stale buffer contents must not leak in
                let mut y = vec![f32::NAN; rows * 3];
                let mut bufs = [vec![f32::NAN; 7], Vec::new()];
                run_chain_on(isa, steps.iter().copied(), nin, &x, rows, &mut y, &mut bufs);
                for (i, (a, b)) in y.iter().zip(&want).enumerate() {
                    assert!(a.to_bits() == b.to_bits(), "{isa:?} ({nin}, {h}, {nout}, depth {depth}), {rows} rows, value {i}: {a} against {b}");
                }
            }
        }
    }
}
