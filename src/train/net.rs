//! The network of `crate::model::network` in tch, for training. Same layers, same names (so the
//! weights go straight into the model file), same forward pass.

use crate::model::network::Architecture;
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

pub struct TchMlp {
    layers: Vec<nn::Linear>,
    norm: Option<nn::LayerNorm>,
}

impl TchMlp {
    fn new(p: nn::Path, arch: &Architecture, input: usize, output: usize, norm: bool) -> TchMlp {
        let layers = arch
            .layers(input, output)
            .into_iter()
            .enumerate()
            .map(|(k, (a, b))| nn::linear(&p / k.to_string(), a as i64, b as i64, Default::default()))
            .collect();
        let cfg = nn::LayerNormConfig { eps: crate::model::network::LAYER_NORM_EPS, ..Default::default() };
        let norm = norm.then(|| nn::layer_norm(&p / "norm", vec![output as i64], cfg));
        TchMlp { layers, norm }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let last = self.layers.len() - 1;
        let mut h = x.shallow_clone();
        for (k, l) in self.layers.iter().enumerate() {
            h = l.forward(&h);
            if k < last {
                h = h.silu();
            }
        }
        match &self.norm {
            Some(n) => n.forward(&h),
            None => h,
        }
    }
}

/// The trainable network; its variables live in the `VarStore` it was made from.
pub struct TchNet {
    pub arch: Architecture,
    mlps: Vec<TchMlp>,
}

impl TchNet {
    pub fn new(root: &nn::Path, arch: Architecture) -> TchNet {
        let mut mlps = Vec::new();
        for (name, i, o) in arch.mlps() {
            let mut parts = name.split('.');
            let mut p = root / parts.next().expect("non-empty name");
            for part in parts {
                p = &p / part;
            }
            mlps.push(TchMlp::new(p, &arch, i, o, name != "dec"));
        }
        TchNet { arch, mlps }
    }

    /// Normalised edge features [E, F], node features [N, 2], edge node indices (int64 [E]).
    pub fn forward(&self, ex: &Tensor, nx: &Tensor, ei: &Tensor, ej: &Tensor) -> Tensor {
        let m = self.arch.message_passing;
        let mut it = self.mlps.iter();
        let mut e = it.next().expect("edge encoder").forward(ex);
        if m > 0 {
            let mut v = it.next().expect("node encoder").forward(nx);
            let n = v.size()[0];
            let h = self.arch.latent as i64;
            for _ in 0..m {
                let (phi_e, phi_v) = (it.next().expect("edge update"), it.next().expect("node update"));
                let (vi, vj) = (v.index_select(0, ei), v.index_select(0, ej));
                let inp = Tensor::cat(&[&e, &(&vi + &vj), &(&vi * &vj)], 1);
                e = &e + phi_e.forward(&inp);
                let agg = Tensor::zeros([n, h], (e.kind(), e.device())).index_add(0, ei, &e).index_add(0, ej, &e);
                let ones = Tensor::ones([ei.size()[0], 1], (e.kind(), e.device()));
                let deg = Tensor::zeros([n, 1], (e.kind(), e.device())).index_add(0, ei, &ones).index_add(0, ej, &ones).clamp_min(1.0);
                let agg = agg / deg;
                v = &v + phi_v.forward(&Tensor::cat(&[&v, &agg], 1));
            }
        }
        it.next().expect("decoder").forward(&e)
    }
}

/// A float tensor [rows, cols] from an ndarray (row-major copy).
pub fn tensor2(a: &ndarray::Array2<f64>, kind: Kind) -> Tensor {
    let (r, c) = a.dim();
    let v: Vec<f64> = a.iter().copied().collect();
    Tensor::from_slice(&v).view([r as i64, c as i64]).to_kind(kind)
}

pub fn tensor1(a: &[f64], kind: Kind) -> Tensor {
    Tensor::from_slice(a).to_kind(kind)
}

pub fn index_tensor(a: &[u32]) -> Tensor {
    let v: Vec<i64> = a.iter().map(|&x| x as i64).collect();
    Tensor::from_slice(&v)
}
