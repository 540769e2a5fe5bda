//! The encoder-processor-decoder graph network (Battaglia et al. 2018; Sanchez-Gonzalez et al.
//! 2020), native forward pass with `ndarray` + `rayon`. Inputs are normalised features, outputs
//! normalised force coefficients; feature building, normalisation and the force assembly live in
//! `features.rs`, `normalization.rs` and `infer.rs`.
//!
//!   e = enc_e(x_e), v = enc_v(x_v)                                   [E, H], [N, H]
//!   M times: e <- e + phi_e([e, v_i + v_j, v_i * v_j])   (symmetric in i, j)
//!            v <- v + phi_v([v, mean of e over the node's edges])
//!   y = dec(e)                                                       [E, n_out]
//! Every MLP has `depth` hidden layers of width H with SiLU activations and a linear output;
//! all but the decoder end with a LayerNorm (as in Sanchez-Gonzalez et al. 2020), which keeps the
//! residual message passing bounded.
//! M = 0 is a per-contact network. Weights use the PyTorch layout (weight [out, in], bias [out]).

use super::kernels::{self, dense, layer_norm};
use super::lanes::{self, LaneLayer, LaneStep};
use ndarray::{concatenate, s, Array1, Array2, ArrayView2, Axis, LinalgScalar};
use num_traits::Float;
use ndarray::parallel::prelude::*;
use rayon::slice::{ParallelSlice, ParallelSliceMut};

/// Element type of a network (f32 or f64, as the model file says), with its GEMM and SiLU.
pub trait Real: LinalgScalar + Float + std::ops::AddAssign + Send + Sync + std::fmt::Debug + 'static {
    /// C = A B + C for A [m, k], B [k, n], C [m, n] with the given row and column strides, by
    /// matrixmultiply (the GEMM probe of `gnn-train bench`; it allocates, so the network's
    /// layers run [`kernels::gemm_acc`]).
    ///
    /// # Safety
    /// The pointers and strides must describe valid, non-overlapping matrices of these sizes.
    #[allow(clippy::too_many_arguments)]
    unsafe fn gemm(m: usize, k: usize, n: usize, a: *const Self, rsa: isize, csa: isize, b: *const Self, rsb: isize, csb: isize, c: *mut Self, rsc: isize, csc: isize);
    /// SiLU in place.
    fn silu(y: &mut [Self]);
    /// `v` rounded to this type (what `NumCast::from(v)` gives for a float: `v as f32` for f32).
    fn of_f64(v: f64) -> Self;
    /// Whether the lane kernels ([`super::lanes`]) run for this element type on this CPU: the
    /// callers of [`Real::lane_chain`] and [`Real::lane_edge_update`] ask this first.
    fn has_lanes() -> bool {
        false
    }
    /// Runs the MLPs `mlps` one after the other on `rows` rows of x [rows, in] into y [rows,
    /// out] by the lane kernels, with the block buffers `bufs`.
    fn lane_chain(_mlps: &[&Mlp<Self>], _x: &[Self], _rows: usize, _y: &mut [Self], _bufs: &mut [Vec<Self>; 2]) {
        unreachable!("no lane kernels for this element type (Real::has_lanes)")
    }
    /// The edge update `phi_e` of a message-passing step by the lane kernels, on the m edges
    /// row0.. of `rows` (None: of all edges) into y [m, H], its inputs [e, v_i + v_j, v_i * v_j]
    /// built in the lane blocks (no row-major input buffer).
    #[allow(clippy::too_many_arguments)]
    fn lane_edge_update(_phi_e: &Mlp<Self>, _e: &[Self], _v: &[Self], _h: usize, _ei: &[u32], _ej: &[u32], _rows: Option<&[u32]>, _row0: usize, _m: usize, _y: &mut [Self], _bufs: &mut [Vec<Self>; 2]) {
        unreachable!("no lane kernels for this element type (Real::has_lanes)")
    }
}

/// The steps of the MLPs `mlps` one after the other, as the lane kernels read them.
fn lane_steps<'a>(mlps: &'a [&'a Mlp<f32>]) -> impl Iterator<Item = LaneStep<'a>> + Clone + 'a {
    let eps = LAYER_NORM_EPS as f32;
    mlps.iter().flat_map(move |m| {
        let last = m.layers.len() - 1;
        let dense = m.layers.iter().enumerate().map(move |(i, l)| LaneStep::Dense(LaneLayer { wt: &l.wt, b: l.b.as_slice().expect("contiguous"), k: l.w.ncols(), n: l.w.nrows(), silu: i < last }));
        let norm = m.norm.iter().map(move |(g, b)| LaneStep::Norm { gamma: g.as_slice().expect("contiguous"), beta: b.as_slice().expect("contiguous"), eps });
        dense.chain(norm)
    })
}
impl Real for f32 {
    unsafe fn gemm(m: usize, k: usize, n: usize, a: *const f32, rsa: isize, csa: isize, b: *const f32, rsb: isize, csb: isize, c: *mut f32, rsc: isize, csc: isize) {
        matrixmultiply::sgemm(m, k, n, 1.0, a, rsa, csa, b, rsb, csb, 1.0, c, rsc, csc)
    }
    fn silu(y: &mut [f32]) {
        kernels::silu_f32(y)
    }
    #[inline(always)]
    fn of_f64(v: f64) -> f32 {
        v as f32
    }
    fn has_lanes() -> bool {
        lanes::available()
    }
    fn lane_chain(mlps: &[&Mlp<f32>], x: &[f32], rows: usize, y: &mut [f32], bufs: &mut [Vec<f32>; 2]) {
        lanes::run_chain(lane_steps(mlps), mlps[0].n_in(), x, rows, y, bufs);
    }
    fn lane_edge_update(phi_e: &Mlp<f32>, e: &[f32], v: &[f32], h: usize, ei: &[u32], ej: &[u32], rows: Option<&[u32]>, row0: usize, m: usize, y: &mut [f32], bufs: &mut [Vec<f32>; 2]) {
        let edge = |q: usize| rows.map_or(q, |rs| rs[q] as usize);
        let isa = lanes::Isa::detect().expect("the lane kernels need AVX-512F or AVX2, with FMA");
        let fill = |r0: usize, mm: usize, xt: &mut [f32]| lanes::edge_inputs_to_lanes(isa, e, v, h, ei, ej, |r| edge(row0 + r0 + r), mm, xt);
        lanes::run_chain_from(isa, lane_steps(std::slice::from_ref(&phi_e)), 3 * h, m, fill, y, bufs);
    }
}
impl Real for f64 {
    unsafe fn gemm(m: usize, k: usize, n: usize, a: *const f64, rsa: isize, csa: isize, b: *const f64, rsb: isize, csb: isize, c: *mut f64, rsc: isize, csc: isize) {
        matrixmultiply::dgemm(m, k, n, 1.0, a, rsa, csa, b, rsb, csb, 1.0, c, rsc, csc)
    }
    fn silu(y: &mut [f64]) {
        kernels::silu_exact(y)
    }
    #[inline(always)]
    fn of_f64(v: f64) -> f64 {
        v
    }
}

/// Sizes of the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Architecture {
    /// Latent width H.
    pub latent: usize,
    /// Hidden layers per MLP.
    pub depth: usize,
    /// Message-passing steps M.
    pub message_passing: usize,
    pub edge_in: usize,
    pub node_in: usize,
    pub out: usize,
}

impl Architecture {
    /// (name, in, out) of every MLP, in the order of the weight names.
    pub fn mlps(&self) -> Vec<(String, usize, usize)> {
        let h = self.latent;
        let mut v = vec![("edge_enc".to_string(), self.edge_in, h)];
        if self.message_passing > 0 {
            v.push(("node_enc".into(), self.node_in, h));
        }
        for m in 0..self.message_passing {
            v.push((format!("proc.{m}.edge"), 3 * h, h));
            v.push((format!("proc.{m}.node"), 2 * h, h));
        }
        v.push(("dec".into(), h, self.out));
        v
    }

    /// (in, out) of the linear layers of an MLP.
    pub fn layers(&self, input: usize, output: usize) -> Vec<(usize, usize)> {
        let mut v = vec![(input, self.latent)];
        for _ in 1..self.depth {
            v.push((self.latent, self.latent));
        }
        v.push((self.latent, output));
        v
    }

    /// The linear layers of one forward pass as (per edge: true, per node: false; in, out), in
    /// order; the processor's last node update is not run, so it is not listed.
    pub fn pass_layers(&self) -> Vec<(bool, usize, usize)> {
        let (h, m) = (self.latent, self.message_passing);
        let mut v: Vec<(bool, usize, usize)> = self.layers(self.edge_in, h).into_iter().map(|(a, b)| (true, a, b)).collect();
        if m > 0 {
            v.extend(self.layers(self.node_in, h).into_iter().map(|(a, b)| (false, a, b)));
        }
        for step in 0..m {
            v.extend(self.layers(3 * h, h).into_iter().map(|(a, b)| (true, a, b)));
            if step + 1 < m {
                v.extend(self.layers(2 * h, h).into_iter().map(|(a, b)| (false, a, b)));
            }
        }
        v.extend(self.layers(h, self.out).into_iter().map(|(a, b)| (true, a, b)));
        v
    }

    /// Multiply-adds of one forward pass per edge and per node, counted from its linear layers
    /// (element-wise work, the gathers and the mean aggregation are not counted): (edge, node).
    pub fn macs(&self) -> (usize, usize) {
        self.pass_layers().iter().fold((0, 0), |(e, n), &(edge, a, b)| if edge { (e + a * b, n) } else { (e, n + a * b) })
    }

    /// Names and shapes of all weight tensors ("dec.2.weight": [out, in], "dec.2.bias": [out],
    /// "edge_enc.norm.weight": [H], ...).
    pub fn weight_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let mut v = Vec::new();
        for (name, i, o) in self.mlps() {
            for (k, (a, b)) in self.layers(i, o).into_iter().enumerate() {
                v.push((format!("{name}.{k}.weight"), vec![b, a]));
                v.push((format!("{name}.{k}.bias"), vec![b]));
            }
            if name != "dec" {
                v.push((format!("{name}.norm.weight"), vec![o]));
                v.push((format!("{name}.norm.bias"), vec![o]));
            }
        }
        v
    }
}

/// One linear layer: y = x W^T + b.
#[derive(Clone, Debug)]
pub struct Linear<T> {
    pub w: Array2<T>,
    pub b: Array1<T>,
    /// W^T [in, out], row-major: the layout the forward pass reads (`kernels::dense`).
    pub wt: Vec<T>,
}

impl<T: Real> Linear<T> {
    /// The layer of weights `w` [out, in] and bias `b` [out].
    pub fn new(w: Array2<T>, b: Array1<T>) -> Linear<T> {
        let wt = w.t().iter().copied().collect();
        Linear { w, b, wt }
    }
}

/// A multi-layer perceptron with SiLU between layers and an optional LayerNorm
/// (gamma, beta; eps 1e-5 as torch) on its output.
#[derive(Clone, Debug)]
pub struct Mlp<T> {
    pub layers: Vec<Linear<T>>,
    pub norm: Option<(Array1<T>, Array1<T>)>,
}

/// LayerNorm epsilon (torch's default).
pub const LAYER_NORM_EPS: f64 = 1e-5;

/// Rows per rayon task (and per pass of the layers, so that a chunk's activations stay in cache).
pub const CHUNK: usize = 1024;

impl<T: Real> Mlp<T> {
    /// Width of the input and of the output.
    pub fn n_in(&self) -> usize {
        self.layers[0].w.ncols()
    }
    pub fn n_out(&self) -> usize {
        self.layers.last().map_or(0, |l| l.w.nrows())
    }

    /// The MLP on `rows` rows of `x` [rows, n_in] into `out` [rows, n_out], with two scratch
    /// buffers for the hidden layers.
    fn forward_chunk(&self, x: &[T], rows: usize, out: &mut [T], tmp: &mut [Vec<T>; 2]) {
        let last = self.layers.len() - 1;
        let mut k = self.n_in();
        for (li, l) in self.layers.iter().enumerate() {
            let n = l.w.nrows();
            let (w, b) = (&l.wt[..], l.b.as_slice().expect("contiguous"));
            if li == last {
                let input = if li == 0 { x } else { &tmp[(li - 1) % 2][..rows * k] };
                dense(input, rows, k, w, b, out, false);
            } else {
                let [t0, t1] = tmp;
                let (src, dst) = if li % 2 == 0 { (&*t1, t0) } else { (&*t0, t1) };
                dst.resize(rows * n, T::zero());
                let input = if li == 0 { x } else { &src[..rows * k] };
                dense(input, rows, k, w, b, dst, true);
            }
            k = n;
        }
        if let Some((g, b)) = &self.norm {
            let n = self.n_out();
            layer_norm(&mut out[..rows * n], n, g.as_slice().expect("contiguous"), b.as_slice().expect("contiguous"), T::from(LAYER_NORM_EPS).unwrap());
        }
    }

    /// Forward pass over the rows of `x` [rows, in] -> [rows, out], in parallel chunks.
    pub fn forward(&self, x: ArrayView2<T>) -> Array2<T> {
        let x = x.as_standard_layout();
        let (rows, nout) = (x.nrows(), self.n_out());
        let mut out = Vec::new();
        self.forward_into(x.as_slice().expect("standard layout"), rows, &mut out, &mut Vec::new(), true);
        Array2::from_shape_vec((rows, nout), out).expect("rows x n_out values")
    }

    /// Forward pass over `rows` rows of `x` [rows, in] into `out` [rows, out], in parallel
    /// chunks of [`CHUNK`] rows (on the current rayon pool when `parallel`, else one after the
    /// other on this thread), each with its pair of hidden-layer buffers in `hidden`: once the
    /// buffers have grown to a call's size, a call of that size or smaller allocates nothing.
    pub fn forward_into(&self, x: &[T], rows: usize, out: &mut Vec<T>, hidden: &mut Vec<[Vec<T>; 2]>, parallel: bool) {
        chain_forward_into(std::slice::from_ref(&self), x, rows, out, hidden, parallel)
    }
}

/// The MLPs `mlps` one after the other (each one's output the next one's input) over `rows`
/// rows of `x` [rows, in of the first] into `out` [rows, out of the last], as
/// [`Mlp::forward_into`]. A chain of several runs by the lane kernels only (it needs no buffer
/// between its MLPs there).
fn chain_forward_into<T: Real>(mlps: &[&Mlp<T>], x: &[T], rows: usize, out: &mut Vec<T>, hidden: &mut Vec<[Vec<T>; 2]>, parallel: bool) {
    let (nin, nout) = (mlps[0].n_in(), mlps[mlps.len() - 1].n_out());
    assert!(x.len() >= rows * nin, "{rows} rows of {nin} inputs");
    let lanes = T::has_lanes();
    assert!(mlps.len() == 1 || lanes, "a chain of MLPs needs the lane kernels");
    let chunk = |xi: &[T], m: usize, o: &mut [T], tmp: &mut [Vec<T>; 2]| {
        if lanes {
            T::lane_chain(mlps, xi, m, o, tmp);
        } else {
            mlps[0].forward_chunk(xi, m, o, tmp);
        }
    };
    // every value is written by the output layer (bias, then the product)
    out.resize(rows * nout, T::zero());
    let chunks = rows.div_ceil(CHUNK).max(1);
    if hidden.len() < chunks {
        hidden.resize_with(chunks, Default::default);
    }
    if rows <= CHUNK {
        chunk(&x[..rows * nin], rows, out, &mut hidden[0]);
    } else if !parallel {
        for ((o, xi), tmp) in out.chunks_mut(CHUNK * nout).zip(x[..rows * nin].chunks(CHUNK * nin)).zip(hidden.iter_mut()) {
            chunk(xi, xi.len() / nin, o, tmp);
        }
    } else {
        out.par_chunks_mut(CHUNK * nout).zip(x[..rows * nin].par_chunks(CHUNK * nin)).zip(hidden.par_iter_mut()).for_each(|((o, xi), tmp)| {
            chunk(xi, xi.len() / nin, o, tmp);
        });
    }
}

/// Buffers of a per-contact forward pass ([`Network::forward_edges_into`]), kept from one call
/// to the next.
#[derive(Debug)]
pub struct EdgePassBuffers<T> {
    /// Edge latents [rows, H].
    latent: Vec<T>,
    /// Normalised outputs [rows, out].
    pub out: Vec<T>,
    hidden: Vec<[Vec<T>; 2]>,
}

impl<T> Default for EdgePassBuffers<T> {
    fn default() -> Self {
        EdgePassBuffers { latent: Vec::new(), out: Vec::new(), hidden: Vec::new() }
    }
}

/// Buffers of a message-passing forward pass ([`Network::forward_graph_into`]), kept from one
/// call to the next.
#[derive(Debug)]
pub struct GraphPassBuffers<T> {
    /// Edge latents [edges, H] and node latents [nodes, H].
    e: Vec<T>,
    v: Vec<T>,
    /// Inputs of an edge update [rows, 3H] and of a node update [nodes, 2H], and an update's output.
    inp: Vec<T>,
    upd: Vec<T>,
    /// The decoded edges' latents after the last edge update [decoded, H].
    last: Vec<T>,
    /// Mean of the edge latents at each node [nodes, H] and the node's number of senders.
    agg: Vec<T>,
    deg: Vec<u32>,
    /// Normalised outputs [decoded, out].
    pub out: Vec<T>,
    hidden: Vec<[Vec<T>; 2]>,
    /// Node values in f64 for a [`NodeExchange`] [nodes, H + 1].
    comm: Vec<f64>,
}

/// What a graph pass on one MPI rank of several needs between its steps, so that every node
/// (atom) ends each step with the values of the whole graph: the contributions that contacts on
/// this rank made to ghost atoms summed into their owners (LAMMPS's reverse communication), and the
/// owners' values copied to their ghosts (forward communication). Nodes are the rank's atoms,
/// owned then ghost; `data` holds `width` values per node.
pub trait NodeExchange {
    /// Adds each ghost's `width` values into its owner's (the ghosts' values are left partial).
    fn reverse_sum(&self, data: &mut [f64], width: usize);
    /// Copies each owner's `width` values to its ghosts.
    fn forward(&self, data: &mut [f64], width: usize);
    /// Whether a contact is listed on one rank only (newton on), so that ghosts' contributions
    /// must be summed into their owners; with newton off each owner lists all its contacts.
    fn sum_ghosts(&self) -> bool;
    /// Sums `values` over the ranks, in place (the implicit step's dot products; the message
    /// passing does not call it).
    fn sum_over_ranks(&self, _values: &mut [f64]) {
        unimplemented!("this exchange has no sum over the ranks")
    }
}

impl<T> Default for GraphPassBuffers<T> {
    fn default() -> Self {
        GraphPassBuffers { e: Vec::new(), v: Vec::new(), inp: Vec::new(), upd: Vec::new(), last: Vec::new(), agg: Vec::new(), deg: Vec::new(), out: Vec::new(), hidden: Vec::new(), comm: Vec::new() }
    }
}

/// Grows `v` to hold `n` values without allocating (its contents stay).
pub fn grow<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve(n - v.len());
    }
}

impl<T> GraphPassBuffers<T> {
    /// Grows every buffer to hold a pass of `arch` over `ne` edges and `nn` nodes, so that a
    /// pass over as many or fewer allocates nothing (the receptive field of a call varies in
    /// size from one call to the next; the whole graph bounds it).
    pub fn reserve(&mut self, arch: &Architecture, ne: usize, nn: usize) {
        let h = arch.latent;
        grow(&mut self.e, ne * h);
        grow(&mut self.v, nn * h);
        grow(&mut self.inp, (ne * 3 * h).max(nn * 2 * h));
        grow(&mut self.upd, ne.max(nn) * h);
        grow(&mut self.last, ne * h);
        grow(&mut self.agg, nn * h);
        grow(&mut self.deg, nn);
        grow(&mut self.out, ne * arch.out);
        let rows = ne.max(nn);
        let chunks = rows.div_ceil(CHUNK).max(1);
        if self.hidden.len() < chunks {
            self.hidden.resize_with(chunks, Default::default);
        }
        for pair in &mut self.hidden[..chunks] {
            for b in pair {
                grow(b, rows.min(CHUNK) * h);
            }
        }
    }
}

/// Fills `inp` [rows, 3H] with [e, v_i + v_j, v_i * v_j] for the edges `rows` (None: all of
/// `ne`), in parallel chunks when `parallel`.
#[allow(clippy::too_many_arguments)]
fn edge_inputs<T: Real>(inp: &mut Vec<T>, e: &[T], v: &[T], h: usize, ei: &[u32], ej: &[u32], rows: Option<&[u32]>, ne: usize, parallel: bool) {
    let n = rows.map_or(ne, |r| r.len());
    inp.resize(n * 3 * h, T::zero());
    let fill = |r: usize, row: &mut [T]| {
        let k = rows.map_or(r, |rs| rs[r] as usize);
        let (a, b) = (ei[k] as usize * h, ej[k] as usize * h);
        let (vi, vj) = (&v[a..a + h], &v[b..b + h]);
        row[..h].copy_from_slice(&e[k * h..(k + 1) * h]);
        for c in 0..h {
            row[h + c] = vi[c] + vj[c];
            row[2 * h + c] = vi[c] * vj[c];
        }
    };
    if parallel && n > CHUNK {
        inp[..n * 3 * h].par_chunks_mut(3 * h).enumerate().for_each(|(r, row)| fill(r, row));
    } else {
        for (r, row) in inp[..n * 3 * h].chunks_exact_mut(3 * h).enumerate() {
            fill(r, row);
        }
    }
}

/// The edge update `phi_e` of a message-passing step on the edges `rows` (None: all `ne`) into
/// `upd` [rows, H]: by the lane kernels with the inputs built in their blocks, else through the
/// row-major inputs `inp` ([`edge_inputs`]); in parallel chunks when `parallel`.
#[allow(clippy::too_many_arguments)]
fn edge_update_into<T: Real>(phi_e: &Mlp<T>, e: &[T], v: &[T], h: usize, ei: &[u32], ej: &[u32], rows: Option<&[u32]>, ne: usize, inp: &mut Vec<T>, upd: &mut Vec<T>, hidden: &mut Vec<[Vec<T>; 2]>, parallel: bool) {
    let n = rows.map_or(ne, |r| r.len());
    if !T::has_lanes() {
        edge_inputs(inp, e, v, h, ei, ej, rows, ne, parallel);
        phi_e.forward_into(inp, n, upd, hidden, parallel);
        return;
    }
    upd.resize(n * h, T::zero());
    let chunks = n.div_ceil(CHUNK).max(1);
    if hidden.len() < chunks {
        hidden.resize_with(chunks, Default::default);
    }
    let run = |c: usize, y: &mut [T], tmp: &mut [Vec<T>; 2]| T::lane_edge_update(phi_e, e, v, h, ei, ej, rows, c * CHUNK, y.len() / h, y, tmp);
    if parallel && n > CHUNK {
        upd[..n * h].par_chunks_mut(CHUNK * h).zip(hidden.par_iter_mut()).enumerate().for_each(|(c, (y, tmp))| run(c, y, tmp));
    } else {
        for (c, (y, tmp)) in upd[..n * h].chunks_mut(CHUNK * h).zip(hidden.iter_mut()).enumerate() {
            run(c, y, tmp);
        }
    }
}

/// The network with its weights.
#[derive(Clone, Debug)]
pub struct Network<T> {
    pub arch: Architecture,
    pub mlps: Vec<Mlp<T>>,
}

impl<T> Network<T> {
    /// The bytes of its weights, biases and LayerNorm parameters (what every row reads).
    pub fn weight_bytes(&self) -> usize {
        let layers: usize = self.mlps.iter().flat_map(|m| &m.layers).map(|l| l.wt.len() + l.b.len()).sum();
        let norms: usize = self.mlps.iter().filter_map(|m| m.norm.as_ref()).map(|(g, b)| g.len() + b.len()).sum();
        (layers + norms) * std::mem::size_of::<T>()
    }
}

impl Network<f32> {
    /// A per-contact pass (M = 0) on the lane kernels over one block of m <= [`lanes::LANE_ROWS`]
    /// rows, whose normalised inputs `fill(0, m, xt)` writes in the lanes' layout (xt
    /// [edge_in][LANE_ROWS], the rows m.. zero), into y [m, out]: the numbers of
    /// [`Network::forward_edges_into`] on the same rows (a row's values do not depend on the
    /// others'), without a row-major input.
    ///
    /// # Panics
    /// If the network passes messages, or the CPU has no lane kernels ([`Real::has_lanes`]).
    pub fn forward_edge_lanes(&self, m: usize, fill: impl FnMut(usize, usize, &mut [f32]), y: &mut [f32], bufs: &mut [Vec<f32>; 2]) {
        assert_eq!(self.arch.message_passing, 0, "a per-contact pass needs a network without message passing");
        assert!(m <= lanes::LANE_ROWS, "one lane block of rows");
        let isa = lanes::Isa::detect().expect("the lane kernels need AVX-512F or AVX2, with FMA");
        let mlps = [&self.mlps[0], &self.mlps[1]];
        lanes::run_chain_from(isa, lane_steps(&mlps), self.mlps[0].n_in(), m, fill, y, bufs);
    }
}

impl<T: Real> Network<T> {
    /// Assembles the network from named weights (see [`Architecture::weight_shapes`]).
    pub fn from_weights(arch: Architecture, get: &dyn Fn(&str, &[usize]) -> Option<Vec<T>>) -> Result<Network<T>, String> {
        let mut mlps = Vec::new();
        for (name, i, o) in arch.mlps() {
            let mut layers = Vec::new();
            for (k, (a, b)) in arch.layers(i, o).into_iter().enumerate() {
                let wn = format!("{name}.{k}.weight");
                let bn = format!("{name}.{k}.bias");
                let w = get(&wn, &[b, a]).ok_or_else(|| format!("missing or misshapen weight {wn} [{b}, {a}]"))?;
                let bias = get(&bn, &[b]).ok_or_else(|| format!("missing or misshapen weight {bn} [{b}]"))?;
                layers.push(Linear::new(Array2::from_shape_vec((b, a), w).map_err(|e| e.to_string())?, Array1::from_vec(bias)));
            }
            let norm = if name != "dec" {
                let g = get(&format!("{name}.norm.weight"), &[o]).ok_or_else(|| format!("missing or misshapen weight {name}.norm.weight [{o}]"))?;
                let b = get(&format!("{name}.norm.bias"), &[o]).ok_or_else(|| format!("missing or misshapen weight {name}.norm.bias [{o}]"))?;
                Some((Array1::from_vec(g), Array1::from_vec(b)))
            } else {
                None
            };
            mlps.push(Mlp { layers, norm });
        }
        Ok(Network { arch, mlps })
    }

    /// The per-contact network (M = 0: the edge encoder, then the decoder) on `rows` rows of
    /// normalised edge features `x` [rows, edge_in]; the normalised outputs [rows, out] are left
    /// in `buf.out`. The same numbers as [`Network::forward`], without allocating once `buf` has
    /// grown to the size of a call. `parallel`: as [`Mlp::forward_into`].
    pub fn forward_edges_into(&self, x: &[T], rows: usize, buf: &mut EdgePassBuffers<T>, parallel: bool) {
        assert_eq!(self.arch.message_passing, 0, "a per-contact pass needs a network without message passing");
        let (enc, dec) = (&self.mlps[0], &self.mlps[1]);
        if T::has_lanes() {
            // the lane kernels run the encoder and the decoder as one chain, block by block
            chain_forward_into(&[enc, dec], x, rows, &mut buf.out, &mut buf.hidden, parallel);
        } else {
            enc.forward_into(x, rows, &mut buf.latent, &mut buf.hidden, parallel);
            dec.forward_into(&buf.latent, rows, &mut buf.out, &mut buf.hidden, parallel);
        }
    }

    /// Forward pass of a message-passing network (M > 0), the numbers of [`Network::forward`]
    /// without allocating once `buf` has grown to the size of a call: normalised edge features
    /// `edge_x` [ne, edge_in], node features `node_x` [nn, node_in], the edges' nodes and which
    /// edges send messages (`senders`, one flag per edge). Only the edges `decode` (ascending
    /// indices; None: all) go through the last edge update and the decoder, and no work is done
    /// whose result nothing reads (the last step's aggregation and node update); their
    /// normalised outputs [decoded, out] are left in `buf.out`. `parallel`: as
    /// [`Mlp::forward_into`]. On one rank of several, `exchange` completes each step's
    /// aggregation and node update across ranks (see [`NodeExchange`]); the node features must
    /// then already be those of the whole graph on every node.
    #[allow(clippy::too_many_arguments)]
    pub fn forward_graph_into(
        &self,
        edge_x: &[T],
        ne: usize,
        node_x: &[T],
        nn: usize,
        ei: &[u32],
        ej: &[u32],
        senders: &[bool],
        decode: Option<&[u32]>,
        buf: &mut GraphPassBuffers<T>,
        parallel: bool,
        exchange: Option<&dyn NodeExchange>,
    ) {
        let m = self.arch.message_passing;
        assert!(m > 0, "a graph pass needs message passing");
        assert!(ei.len() >= ne && ej.len() >= ne && senders.len() >= ne, "one node pair and sender flag per edge");
        let h = self.arch.latent;
        let GraphPassBuffers { e, v, inp, upd, last, agg, deg, out, hidden, comm } = buf;
        let mut it = self.mlps.iter();
        it.next().expect("edge encoder").forward_into(edge_x, ne, e, hidden, parallel);
        it.next().expect("node encoder").forward_into(node_x, nn, v, hidden, parallel);
        for step in 0..m {
            let (phi_e, phi_v) = (it.next().expect("edge update"), it.next().expect("node update"));
            if step + 1 == m {
                // the last edge update feeds only the decoder: on the decoded edges alone
                let nd = decode.map_or(ne, |d| d.len());
                edge_update_into(phi_e, e, v, h, ei, ej, decode, ne, inp, upd, hidden, parallel);
                last.resize(nd * h, T::zero());
                for (r, (row, u)) in last[..nd * h].chunks_exact_mut(h).zip(upd[..nd * h].chunks_exact(h)).enumerate() {
                    let k = decode.map_or(r, |d| d[r] as usize);
                    for ((d, &a), &b) in row.iter_mut().zip(&e[k * h..(k + 1) * h]).zip(u) {
                        *d = a + b;
                    }
                }
                break;
            }
            edge_update_into(phi_e, e, v, h, ei, ej, None, ne, inp, upd, hidden, parallel);
            for (x, &u) in e[..ne * h].iter_mut().zip(&upd[..ne * h]) {
                *x = *x + u;
            }
            agg.clear();
            agg.resize(nn * h, T::zero());
            deg.clear();
            deg.resize(nn, 0);
            for k in 0..ne {
                if !senders[k] {
                    continue;
                }
                let row = &e[k * h..(k + 1) * h];
                for a in [ei[k] as usize, ej[k] as usize] {
                    deg[a] += 1;
                    for (d, &x) in agg[a * h..(a + 1) * h].iter_mut().zip(row) {
                        *d = *d + x;
                    }
                }
            }
            // contacts on other ranks: their sums and counts from there (newton on)
            if let Some(x) = exchange.filter(|x| x.sum_ghosts()) {
                comm.clear();
                for a in 0..nn {
                    comm.extend(agg[a * h..(a + 1) * h].iter().map(|t| t.to_f64().expect("a float converts")));
                    comm.push(deg[a] as f64);
                }
                x.reverse_sum(comm, h + 1);
                for a in 0..nn {
                    for c in 0..h {
                        agg[a * h + c] = T::from(comm[a * (h + 1) + c]).expect("a float converts");
                    }
                    deg[a] = comm[a * (h + 1) + h] as u32;
                }
            }
            for (a, row) in agg.chunks_exact_mut(h).enumerate() {
                if deg[a] > 1 {
                    let inv = T::one() / T::from(deg[a]).unwrap();
                    for x in row {
                        *x = *x * inv;
                    }
                }
            }
            inp.resize(nn * 2 * h, T::zero());
            for (a, row) in inp[..nn * 2 * h].chunks_exact_mut(2 * h).enumerate() {
                row[..h].copy_from_slice(&v[a * h..(a + 1) * h]);
                row[h..].copy_from_slice(&agg[a * h..(a + 1) * h]);
            }
            phi_v.forward_into(inp, nn, upd, hidden, parallel);
            for (x, &u) in v[..nn * h].iter_mut().zip(&upd[..nn * h]) {
                *x = *x + u;
            }
            // a ghost's node takes its owner's update (its own saw only this rank's contacts)
            if let Some(x) = exchange {
                comm.clear();
                comm.extend(v[..nn * h].iter().map(|t| t.to_f64().expect("a float converts")));
                x.forward(comm, h);
                for (d, &c) in v[..nn * h].iter_mut().zip(comm.iter()) {
                    *d = T::from(c).expect("a float converts");
                }
            }
        }
        let nd = decode.map_or(ne, |d| d.len());
        it.next().expect("decoder").forward_into(last, nd, out, hidden, parallel);
    }

    /// Forward pass: normalised edge features [E, edge_in], node features [N, node_in] and the
    /// edges' node indices -> normalised outputs [E, out]. `senders` (None: all) says which edges
    /// send messages to their nodes.
    pub fn forward(&self, edge_x: ArrayView2<T>, node_x: ArrayView2<T>, ei: &[u32], ej: &[u32], senders: Option<&[bool]>) -> Array2<T> {
        let m = self.arch.message_passing;
        let mut it = self.mlps.iter();
        let mut e = it.next().expect("edge encoder").forward(edge_x);
        if m > 0 {
            let mut v = it.next().expect("node encoder").forward(node_x);
            let h = self.arch.latent;
            for step in 0..m {
                let (phi_e, phi_v) = (it.next().expect("edge update"), it.next().expect("node update"));
                let ne = e.nrows();
                let mut inp = Array2::zeros((ne, 3 * h));
                inp.slice_mut(s![.., ..h]).assign(&e);
                inp.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each(|(k, mut row)| {
                    let (vi, vj) = (v.row(ei[k] as usize), v.row(ej[k] as usize));
                    for c in 0..h {
                        row[h + c] = vi[c] + vj[c];
                        row[2 * h + c] = vi[c] * vj[c];
                    }
                });
                e = e + phi_e.forward(inp.view());
                let mut agg = Array2::<T>::zeros((v.nrows(), h));
                let mut deg = vec![0usize; v.nrows()];
                for k in 0..ne {
                    if senders.is_some_and(|a| !a[k]) {
                        continue;
                    }
                    let row = e.row(k);
                    for &a in &[ei[k] as usize, ej[k] as usize] {
                        deg[a] += 1;
                        let mut dst = agg.row_mut(a);
                        dst.zip_mut_with(&row, |d, &x| *d = *d + x);
                    }
                }
                for (a, mut row) in agg.rows_mut().into_iter().enumerate() {
                    if deg[a] > 1 {
                        let inv = T::one() / T::from(deg[a]).unwrap();
                        row.mapv_inplace(|x| x * inv);
                    }
                }
                // the decoder reads only the edges: the last node update would feed nothing
                if step + 1 < m {
                    let inp = concatenate(Axis(1), &[v.view(), agg.view()]).expect("same rows");
                    v = v + phi_v.forward(inp.view());
                }
            }
        }
        it.next().expect("decoder").forward(e.view())
    }
}
