//! Named tensors: how learners export and import their state (weights, optimiser moments,
//! normaliser sums) without knowing any file format. The runner stores them as safetensors.

use std::collections::BTreeMap;

use crate::LearnerError;

/// Tensor payload.
#[derive(Debug, Clone, PartialEq)]
pub enum TensorData {
    /// Single-precision values (weights, moments).
    F32(Vec<f32>),
    /// Double-precision values (normaliser sums, counters).
    F64(Vec<f64>),
}

/// One named tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    /// Dimensions, outermost first; the product is the data's length.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: TensorData,
}

/// A learner's whole state, by name (sorted, so exports are deterministic).
pub type TensorMap = BTreeMap<String, Tensor>;

pub(crate) fn put_f32(map: &mut TensorMap, name: String, shape: Vec<usize>, data: &[f32]) {
    map.insert(
        name,
        Tensor {
            shape,
            data: TensorData::F32(data.to_vec()),
        },
    );
}

pub(crate) fn put_f64(map: &mut TensorMap, name: String, shape: Vec<usize>, data: &[f64]) {
    map.insert(
        name,
        Tensor {
            shape,
            data: TensorData::F64(data.to_vec()),
        },
    );
}

fn get<'a>(
    map: &'a TensorMap,
    name: &str,
    shape: &[usize],
) -> Result<&'a TensorData, LearnerError> {
    let t = map.get(name).ok_or_else(|| LearnerError::MissingTensor {
        name: name.to_string(),
    })?;
    if t.shape != shape {
        return Err(LearnerError::TensorShape {
            name: name.to_string(),
            expected: shape.to_vec(),
            found: t.shape.clone(),
        });
    }
    Ok(&t.data)
}

pub(crate) fn get_f32<'a>(
    map: &'a TensorMap,
    name: &str,
    shape: &[usize],
) -> Result<&'a [f32], LearnerError> {
    match get(map, name, shape)? {
        TensorData::F32(v) => Ok(v),
        TensorData::F64(_) => Err(LearnerError::TensorShape {
            name: format!("{name} (dtype F64, expected F32)"),
            expected: shape.to_vec(),
            found: shape.to_vec(),
        }),
    }
}

pub(crate) fn get_f64<'a>(
    map: &'a TensorMap,
    name: &str,
    shape: &[usize],
) -> Result<&'a [f64], LearnerError> {
    match get(map, name, shape)? {
        TensorData::F64(v) => Ok(v),
        TensorData::F32(_) => Err(LearnerError::TensorShape {
            name: format!("{name} (dtype F32, expected F64)"),
            expected: shape.to_vec(),
            found: shape.to_vec(),
        }),
    }
}

use crate::{Adam, Mlp, Normalizer, NormalizerStats};

/// Exports an MLP's layers as `{prefix}.l{i}.weight` (`[in, out]`) and `{prefix}.l{i}.bias`.
pub(crate) fn export_mlp(map: &mut TensorMap, prefix: &str, net: &Mlp) {
    for l in 0..net.n_layers() {
        let (w, b) = net.layer_ranges(l);
        let (i, o) = (net.sizes()[l], net.sizes()[l + 1]);
        put_f32(
            map,
            format!("{prefix}.l{l}.weight"),
            vec![i, o],
            &net.params()[w],
        );
        put_f32(
            map,
            format!("{prefix}.l{l}.bias"),
            vec![o],
            &net.params()[b],
        );
    }
}

pub(crate) fn import_mlp(map: &TensorMap, prefix: &str, net: &mut Mlp) -> Result<(), LearnerError> {
    let mut params = vec![0.0f32; net.n_params()];
    for l in 0..net.n_layers() {
        let (w, b) = net.layer_ranges(l);
        let (i, o) = (net.sizes()[l], net.sizes()[l + 1]);
        params[w].copy_from_slice(get_f32(map, &format!("{prefix}.l{l}.weight"), &[i, o])?);
        params[b].copy_from_slice(get_f32(map, &format!("{prefix}.l{l}.bias"), &[o])?);
    }
    net.set_params(&params).expect("lengths checked per layer");
    Ok(())
}

pub(crate) fn export_adam(map: &mut TensorMap, prefix: &str, adam: &Adam) {
    let (m, v, t) = adam.state();
    put_f32(map, format!("{prefix}.m"), vec![m.len()], m);
    put_f32(map, format!("{prefix}.v"), vec![v.len()], v);
    put_f64(map, format!("{prefix}.t"), vec![1], &[t as f64]);
}

pub(crate) fn import_adam(
    map: &TensorMap,
    prefix: &str,
    adam: &mut Adam,
) -> Result<(), LearnerError> {
    let n = adam.state().0.len();
    let m = get_f32(map, &format!("{prefix}.m"), &[n])?.to_vec();
    let v = get_f32(map, &format!("{prefix}.v"), &[n])?.to_vec();
    let t = get_f64(map, &format!("{prefix}.t"), &[1])?[0] as u64;
    adam.set_state(&m, &v, t).expect("lengths checked");
    Ok(())
}

pub(crate) fn export_norm(map: &mut TensorMap, prefix: &str, norm: &Normalizer) {
    let s = norm.stats();
    put_f64(map, format!("{prefix}.sum"), vec![s.sum.len()], &s.sum);
    put_f64(
        map,
        format!("{prefix}.sumsq"),
        vec![s.sumsq.len()],
        &s.sumsq,
    );
    put_f64(map, format!("{prefix}.count"), vec![1], &[s.count]);
}

pub(crate) fn import_norm(
    map: &TensorMap,
    prefix: &str,
    norm: &mut Normalizer,
) -> Result<(), LearnerError> {
    let n = norm.size();
    let stats = NormalizerStats {
        sum: get_f64(map, &format!("{prefix}.sum"), &[n])?.to_vec(),
        sumsq: get_f64(map, &format!("{prefix}.sumsq"), &[n])?.to_vec(),
        count: get_f64(map, &format!("{prefix}.count"), &[1])?[0],
    };
    norm.set_stats(stats).expect("lengths checked");
    Ok(())
}
