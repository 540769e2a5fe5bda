//! One run of a data set (`runs/<name>/run.safetensors`).

use crate::error::{file_err, Result};
use ndarray::{ArrayD, ArrayViewD, IxDyn};
use safetensors::{Dtype, SafeTensors};
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

/// `format` metadata value of a data set file.
pub const FORMAT: &str = "lammps-gnn-dataset";
/// The version of the format this code reads.
pub const FORMAT_VERSION: &str = "1";

/// The run's metadata (the safetensors `__metadata__` map, parsed).
#[derive(Clone, Debug)]
pub struct RunMeta {
    /// 2 or 3: the width of every vector tensor.
    pub dim: usize,
    /// Timestep of the run [s].
    pub dt: f64,
    /// Tangential forces (and rotations) recorded.
    pub friction: bool,
    /// Tangential history recorded (`edge/history`).
    pub history: bool,
    /// LAMMPS units style of every tensor ("si").
    pub units: String,
    /// The sweep parameters of the run.
    pub params: serde_json::Value,
    /// The `pair_coeff` line of the run (the analytic model the data came from).
    pub pair_coeff: String,
    pub lammps_version: String,
    /// Every metadata entry, as stored.
    pub raw: HashMap<String, String>,
}

enum Tensor {
    F64(ArrayD<f64>),
    I64(ArrayD<i64>),
    I32(ArrayD<i32>),
}

/// All tensors of one run, by name (`node/radius`, `edge/fn_vec`, ...).
pub struct RunData {
    pub meta: RunMeta,
    tensors: HashMap<String, Tensor>,
}

fn to_array<T: Copy, const N: usize>(path: &Path, name: &str, shape: &[usize], data: &[u8], conv: fn([u8; N]) -> T) -> Result<ArrayD<T>> {
    let v: Vec<T> = data.chunks_exact(N).map(|c| conv(c.try_into().expect("chunk of N bytes"))).collect();
    match ArrayD::from_shape_vec(IxDyn(shape), v) {
        Ok(a) => Ok(a),
        Err(e) => file_err(path, format!("tensor {name}: {e}")),
    }
}

impl RunData {
    /// Reads a run file; refuses files of another format or version, truncated files, tensors of
    /// unexpected types and non-finite values.
    pub fn open(path: &Path) -> Result<RunData> {
        match std::fs::read(path) {
            Ok(b) => RunData::from_bytes(path, &b),
            Err(e) => file_err(path, format!("cannot read: {e}")),
        }
    }

    /// As [`RunData::open`], from the bytes of the file at `path` (read once, for example to
    /// check them against a manifest first).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<RunData> {
        let st = match SafeTensors::deserialize(bytes) {
            Ok(s) => s,
            Err(e) => return file_err(path, format!("not a valid safetensors file: {e}")),
        };
        let raw: HashMap<String, String> = match SafeTensors::read_metadata(bytes) {
            Ok((_, m)) => m.metadata().clone().unwrap_or_default(),
            Err(e) => return file_err(path, format!("unreadable metadata: {e}")),
        };
        let get = |k: &str| -> Result<&String> {
            match raw.get(k) {
                Some(v) => Ok(v),
                None => file_err(path, format!("metadata has no '{k}'")),
            }
        };
        if get("format")? != FORMAT {
            return file_err(path, format!("format '{}' is not a {FORMAT} file", get("format")?));
        }
        if get("format_version")? != FORMAT_VERSION {
            return file_err(path, format!("data set format version {} (this build reads {FORMAT_VERSION})", get("format_version")?));
        }
        let dim: usize = get("dim")?.parse().unwrap_or(0);
        if dim != 2 && dim != 3 {
            return file_err(path, format!("dim '{}' is not 2 or 3", get("dim")?));
        }
        let dt: f64 = match get("dt")?.parse() {
            Ok(v) if v > 0.0 => v,
            _ => return file_err(path, format!("dt '{}' is not a positive number", get("dt")?)),
        };
        let params = serde_json::from_str(get("params")?).unwrap_or(serde_json::Value::Null);
        let meta = RunMeta {
            dim,
            dt,
            friction: get("friction")? == "yes",
            history: get("history")? == "yes",
            units: get("units")?.clone(),
            params,
            pair_coeff: get("pair_coeff")?.clone(),
            lammps_version: get("lammps_version")?.clone(),
            raw: raw.clone(),
        };
        let mut tensors = HashMap::new();
        for (name, view) in st.tensors() {
            let t = match view.dtype() {
                Dtype::F64 => Tensor::F64(to_array(path, &name, view.shape(), view.data(), f64::from_le_bytes)?),
                Dtype::I64 => Tensor::I64(to_array(path, &name, view.shape(), view.data(), i64::from_le_bytes)?),
                Dtype::I32 => Tensor::I32(to_array(path, &name, view.shape(), view.data(), i32::from_le_bytes)?),
                d => return file_err(path, format!("tensor {name} has unsupported type {d:?}")),
            };
            tensors.insert(name, t);
        }
        let run = RunData { meta, tensors };
        run.check(path)?;
        Ok(run)
    }

    fn check(&self, path: &Path) -> Result<()> {
        for k in ["node/radius", "node/mass", "snap/pos", "snap/force", "edge/fn_vec", "edge/branch"] {
            if !self.tensors.contains_key(k) {
                return file_err(path, format!("no tensor {k}"));
            }
        }
        let off: Vec<i64> = self.i64("edge/offset")?.iter().copied().collect();
        let ne = self.f64("edge/fn")?.len() as i64;
        if off.len() != self.snapshots() + 1 || off[0] != 0 || off[off.len() - 1] != ne || off.windows(2).any(|w| w[1] < w[0]) {
            return file_err(path, "edge/offset is inconsistent with the snapshots and edges");
        }
        let n = self.atoms() as i64;
        if self.i64("edge/index")?.iter().any(|&i| i < 0 || i >= n) {
            return file_err(path, "edge/index refers to atoms outside the run");
        }
        // a NaN or an infinity would train a NaN loss: refused with the tensor and the index
        for name in self.names() {
            if let Some(Tensor::F64(a)) = self.tensors.get(name) {
                if let Some((k, v)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
                    return file_err(path, format!("tensor {name} holds a non-finite value {v} at index {:?}", ndarray::Dimension::slice(&k)));
                }
            }
        }
        Ok(())
    }

    /// A float64 tensor by name.
    pub fn f64(&self, name: &str) -> Result<ArrayViewD<'_, f64>> {
        match self.tensors.get(name) {
            Some(Tensor::F64(a)) => Ok(a.view()),
            Some(_) => Err(crate::GnnError::File { path: name.into(), msg: "not a float64 tensor".into() }),
            None => Err(crate::GnnError::File { path: name.into(), msg: "no such tensor".into() }),
        }
    }

    /// An int64 tensor by name.
    pub fn i64(&self, name: &str) -> Result<ArrayViewD<'_, i64>> {
        match self.tensors.get(name) {
            Some(Tensor::I64(a)) => Ok(a.view()),
            Some(_) => Err(crate::GnnError::File { path: name.into(), msg: "not an int64 tensor".into() }),
            None => Err(crate::GnnError::File { path: name.into(), msg: "no such tensor".into() }),
        }
    }

    /// An int32 tensor by name.
    pub fn i32(&self, name: &str) -> Result<ArrayViewD<'_, i32>> {
        match self.tensors.get(name) {
            Some(Tensor::I32(a)) => Ok(a.view()),
            Some(_) => Err(crate::GnnError::File { path: name.into(), msg: "not an int32 tensor".into() }),
            None => Err(crate::GnnError::File { path: name.into(), msg: "no such tensor".into() }),
        }
    }

    /// Whether a tensor is present (`edge/ft` only with friction, `win/*` only with a window).
    pub fn has(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }

    /// Tensor names, sorted.
    pub fn names(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.tensors.keys().map(|s| s.as_str()).collect();
        v.sort();
        v
    }

    pub fn atoms(&self) -> usize {
        self.f64("node/radius").map(|a| a.len()).unwrap_or(0)
    }

    pub fn snapshots(&self) -> usize {
        self.f64("snap/pos").map(|a| a.shape()[0]).unwrap_or(0)
    }

    /// The edges (contacts) of snapshot `s`, as a range of rows of the `edge/*` tensors.
    pub fn edges(&self, s: usize) -> Range<usize> {
        let off = self.i64("edge/offset").expect("checked at open");
        off[s] as usize..off[s + 1] as usize
    }
}
