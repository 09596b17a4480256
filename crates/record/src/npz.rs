//! Import and export of the reference `.npz` demo format.
//!
//! Two layouts are read. The **numeric** one (shapes with `E` episodes of `T` steps; all
//! episodes in one file share `T`):
//!
//! | key (alias) | shape | dtype | meaning |
//! |---|---|---|---|
//! | `acs` | `[E, T, A]` | float | actions |
//! | `obs` | `[E, T+1, O]` | float | observations, the last one after the final action |
//! | `achieved_goal` (`ag`) | `[E, T+1, G]` | float | achieved goals |
//! | `desired_goal` (`g`) | `[E, T, G]` or `[E, T+1, G]` | float | desired goals (a last row is ignored) |
//! | `info_is_success` (`is_success`) | `[E, T]` | bool, int or float | `info["is_success"]` after each step |
//! | `rewards` (optional) | `[E, T]` | float | rewards; default `is_success - 1` (the sparse Fetch reward) |
//! | `terminated` (optional) | `[E, T]` | bool, int or float | default all false |
//! | `truncated` (optional) | `[E]` | bool, int or float | default all true (time limit) |
//!
//! The **reference** one, what the reference's data-generation script writes with
//! `np.savez(file, acs=actions, obs=observations, info=infos)`: `obs[e][t]` is a dict with
//! `observation`, `achieved_goal` and `desired_goal` (`T_e + 1` per episode), `info[e][t]` a
//! dict with `is_success` (`T_e` per episode), `acs[e][t]` an action; `obs` and `info` are
//! pickled object arrays (of shape `[E, T+1]` / `[E, T]`, or `[E]` of lists when numpy could
//! not stack them), `acs` numeric or an object array of lists. Episodes may differ in
//! length. The pickles are read by the restricted reader of [`crate::pickle`], which never
//! executes them and refuses every class but numpy's arrays, dtypes and scalars.
//!
//! Bounds on hostile archives: an entry is read through a limit, so a small archive whose
//! entry inflates enormously (a zip bomb) is refused after [`MAX_INFLATION`] times the
//! archive's size (plus [`INFLATION_SLACK`]) of decompressed bytes, summed over all entries
//! read, whatever sizes the zip headers claim. An array's data must be exactly as long as its
//! header's shape says (no trailing bytes), and that is checked before anything is allocated
//! for it.
//!
//! Export writes the numeric layout's eight keys under their first names, as float32 / bool,
//! uncompressed, with a fixed 1980-01-01 timestamp so the same episodes give the same bytes.

use std::io::{Read, Write};
use std::path::Path;
use std::rc::Rc;

use herd_core::Episode;
use npyz::zip::write::FileOptions;
use npyz::zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};
use npyz::{DType, NpyFile, Order, TypeChar, WriterBuilder};

use crate::RecordError;
use crate::pickle::{self, ArrayData, Dtype, ElementKind, Value};

/// One numeric array, converted to `f64` (exact for every integer and float type up to
/// 32 bits, and for `f64` itself).
struct Array {
    shape: Vec<usize>,
    values: Vec<f64>,
}

fn npz_error(path: &Path, detail: impl ToString) -> RecordError {
    RecordError::Npz {
        path: path.to_path_buf(),
        detail: detail.to_string(),
    }
}

fn array_error(path: &Path, key: &str, detail: impl ToString) -> RecordError {
    RecordError::NpzArray {
        path: path.to_path_buf(),
        key: key.to_string(),
        detail: detail.to_string(),
    }
}

/// An archive entry may inflate to at most this many times the archive's size on disk
/// (summed over every entry read), plus [`INFLATION_SLACK`]. Demo arrays compress 2-10x
/// with deflate; only a crafted entry (a zip bomb) comes near this.
pub const MAX_INFLATION: u64 = 32;
/// Decompressed bytes allowed on top of [`MAX_INFLATION`] times the archive size, so that
/// tiny archives of constant arrays still read.
pub const INFLATION_SLACK: u64 = 1 << 20;

/// The header dictionary text of a `.npy` entry and the offset of its data, if it parses
/// that far.
fn header_text(bytes: &[u8]) -> Option<(String, usize)> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return None;
    }
    let (length, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize)
    } else {
        if bytes.len() < 12 {
            return None;
        }
        (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )
    };
    let end = start.checked_add(length)?;
    bytes
        .get(start..end)
        .map(|text| (String::from_utf8_lossy(text).into_owned(), end))
}

fn is_object_dtype(header: &str) -> bool {
    header.contains("'|O'") || header.contains("'O'") || header.contains("\"|O\"")
}

/// A decoded entry: numbers, or the value of a pickled object array.
enum Decoded {
    Numeric(Array),
    Pickled(Value),
}

fn decode(path: &Path, key: &str, bytes: &[u8]) -> Result<Decoded, RecordError> {
    let Some((header, data_start)) = header_text(bytes) else {
        return Err(array_error(path, key, "not a .npy array (no NUMPY header)"));
    };
    if is_object_dtype(&header) {
        let value =
            pickle::unpickle(&bytes[data_start..]).map_err(|e| array_error(path, key, e))?;
        return Ok(Decoded::Pickled(value));
    }
    let file = NpyFile::new(bytes).map_err(|e| array_error(path, key, e))?;
    if file.order() == Order::Fortran && file.shape().len() > 1 {
        return Err(array_error(
            path,
            key,
            "Fortran-ordered arrays are not read; save with C order",
        ));
    }
    let mut shape = Vec::with_capacity(file.shape().len());
    for &d in file.shape() {
        shape.push(usize::try_from(d).map_err(|_| array_error(path, key, "shape overflows"))?);
    }
    let DType::Plain(type_str) = file.dtype() else {
        return Err(array_error(
            path,
            key,
            "structured or nested dtype; expected a plain numeric array",
        ));
    };
    let size = usize::try_from(type_str.size_field())
        .map_err(|_| array_error(path, key, "element size overflows"))?;
    // The data must be exactly what the header's shape says: checked before `into_vec`
    // allocates by the shape, and no trailing bytes.
    let expected = shape
        .iter()
        .try_fold(size, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| array_error(path, key, format!("shape {shape:?} overflows")))?;
    let found = bytes.len() - data_start;
    if found != expected {
        return Err(array_error(
            path,
            key,
            format!(
                "shape {shape:?} of {size}-byte elements needs {expected} data bytes, the entry holds {found}{}",
                if found > expected {
                    " (trailing bytes)"
                } else {
                    " (truncated)"
                }
            ),
        ));
    }
    let read_error = |e: std::io::Error| array_error(path, key, e);
    let values: Vec<f64> = match (type_str.type_char(), size) {
        (TypeChar::Float, 4) => file
            .into_vec::<f32>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Float, 8) => file.into_vec::<f64>().map_err(read_error)?,
        (TypeChar::Bool, _) => file
            .into_vec::<bool>()
            .map_err(read_error)?
            .into_iter()
            .map(|b| if b { 1.0 } else { 0.0 })
            .collect(),
        (TypeChar::Int, 1) => file
            .into_vec::<i8>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 2) => file
            .into_vec::<i16>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 4) => file
            .into_vec::<i32>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Int, 8) => file
            .into_vec::<i64>()
            .map_err(read_error)?
            .into_iter()
            .map(|v| v as f64)
            .collect(),
        (TypeChar::Uint, 1) => file
            .into_vec::<u8>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Uint, 2) => file
            .into_vec::<u16>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Uint, 4) => file
            .into_vec::<u32>()
            .map_err(read_error)?
            .into_iter()
            .map(f64::from)
            .collect(),
        (TypeChar::Uint, 8) => file
            .into_vec::<u64>()
            .map_err(read_error)?
            .into_iter()
            .map(|v| v as f64)
            .collect(),
        _ => {
            return Err(array_error(
                path,
                key,
                format!("dtype `{type_str}` is not a bool, integer or float type"),
            ));
        }
    };
    Ok(Decoded::Numeric(Array { shape, values }))
}

struct Archive<'a, R: Read + std::io::Seek> {
    path: &'a Path,
    zip: ZipArchive<R>,
    /// Decompressed bytes still allowed (see [`MAX_INFLATION`]).
    budget: u64,
}

impl<R: Read + std::io::Seek> Archive<'_, R> {
    /// The first of `keys` present in the archive, decoded.
    fn get_any(&mut self, keys: &[&str]) -> Result<Option<(String, Decoded)>, RecordError> {
        for key in keys {
            let entry = match self.zip.by_name(&format!("{key}.npy")) {
                Ok(entry) => Some(entry),
                Err(npyz::zip::result::ZipError::FileNotFound) => None,
                Err(e) => return Err(array_error(self.path, key, e)),
            };
            if let Some(entry) = entry {
                let limit = self.budget;
                let mut bytes = Vec::new();
                entry
                    .take(limit.saturating_add(1))
                    .read_to_end(&mut bytes)
                    .map_err(|e| array_error(self.path, key, e))?;
                if bytes.len() as u64 > limit {
                    return Err(array_error(
                        self.path,
                        key,
                        format!(
                            "inflates to more than {limit} bytes: refused (an archive's entries may \
                             inflate to at most {MAX_INFLATION} times its size plus {INFLATION_SLACK} bytes)"
                        ),
                    ));
                }
                self.budget -= bytes.len() as u64;
                let decoded = decode(self.path, key, &bytes)?;
                return Ok(Some((key.to_string(), decoded)));
            }
        }
        Ok(None)
    }

    /// The first of `keys` present, which must be a numeric array.
    fn get(&mut self, keys: &[&str]) -> Result<Option<(String, Array)>, RecordError> {
        match self.get_any(keys)? {
            None => Ok(None),
            Some((key, Decoded::Numeric(array))) => Ok(Some((key, array))),
            Some((key, Decoded::Pickled(_))) => Err(RecordError::PickledArray {
                path: self.path.to_path_buf(),
                key,
            }),
        }
    }

    fn missing(&self, keys: &[&str]) -> RecordError {
        array_error(
            self.path,
            keys[0],
            format!(
                "missing (looked for {})",
                keys.iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    }

    fn require(&mut self, keys: &[&str]) -> Result<(String, Array), RecordError> {
        self.get(keys)?.ok_or_else(|| self.missing(keys))
    }

    fn require_any(&mut self, keys: &[&str]) -> Result<(String, Decoded), RecordError> {
        self.get_any(keys)?.ok_or_else(|| self.missing(keys))
    }
}

fn check_shape(
    path: &Path,
    key: &str,
    array: &Array,
    expected: &[usize],
) -> Result<(), RecordError> {
    if array.shape != expected {
        return Err(array_error(
            path,
            key,
            format!("shape {:?}, expected {:?}", array.shape, expected),
        ));
    }
    Ok(())
}

fn check_rank(path: &Path, key: &str, array: &Array, rank: usize) -> Result<(), RecordError> {
    if array.shape.len() != rank {
        return Err(array_error(
            path,
            key,
            format!(
                "shape {:?} has rank {}, expected rank {rank}",
                array.shape,
                array.shape.len()
            ),
        ));
    }
    Ok(())
}

/// Reads episodes from an `.npz` file in either layout of the module documentation. The
/// episodes have `is_demo = true`.
pub fn import_npz(path: &Path) -> Result<Vec<Episode>, RecordError> {
    let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        action: "read",
        source,
    })?;
    import_npz_bytes(path, &bytes)
}

/// [`import_npz`] on bytes already in memory; `path` only names them in errors.
pub fn import_npz_bytes(path: &Path, bytes: &[u8]) -> Result<Vec<Episode>, RecordError> {
    let zip = ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| npz_error(path, e))?;
    let budget = (bytes.len() as u64)
        .saturating_mul(MAX_INFLATION)
        .saturating_add(INFLATION_SLACK);
    let mut archive = Archive { path, zip, budget };

    let (observations_key, observations) = match archive.require_any(&["obs"])? {
        (_, Decoded::Pickled(obs)) => return import_reference(&mut archive, &obs),
        (key, Decoded::Numeric(array)) => (key, array),
    };
    let (actions_key, actions) = archive.require(&["acs"])?;
    check_rank(path, &actions_key, &actions, 3)?;
    let (n_episodes, length, action_dim) = (actions.shape[0], actions.shape[1], actions.shape[2]);
    if length == 0 {
        return Err(array_error(path, &actions_key, "episodes have 0 steps"));
    }
    check_rank(path, &observations_key, &observations, 3)?;
    let observation_dim = observations.shape[2];
    check_shape(
        path,
        &observations_key,
        &observations,
        &[n_episodes, length + 1, observation_dim],
    )?;
    let (achieved_key, achieved) = archive.require(&["achieved_goal", "ag"])?;
    check_rank(path, &achieved_key, &achieved, 3)?;
    let goal_dim = achieved.shape[2];
    check_shape(
        path,
        &achieved_key,
        &achieved,
        &[n_episodes, length + 1, goal_dim],
    )?;
    let (desired_key, desired) = archive.require(&["desired_goal", "g"])?;
    check_rank(path, &desired_key, &desired, 3)?;
    let desired_rows = desired.shape[1];
    if desired_rows != length && desired_rows != length + 1 {
        return Err(array_error(
            path,
            &desired_key,
            format!(
                "shape {:?}, expected [{n_episodes}, {length} or {}, {goal_dim}]",
                desired.shape,
                length + 1
            ),
        ));
    }
    check_shape(
        path,
        &desired_key,
        &desired,
        &[n_episodes, desired_rows, goal_dim],
    )?;
    let (success_key, success) = archive.require(&["info_is_success", "is_success"])?;
    check_shape(path, &success_key, &success, &[n_episodes, length])?;
    let rewards = archive.get(&["rewards"])?;
    if let Some((key, array)) = &rewards {
        check_shape(path, key, array, &[n_episodes, length])?;
    }
    let terminated = archive.get(&["terminated"])?;
    if let Some((key, array)) = &terminated {
        check_shape(path, key, array, &[n_episodes, length])?;
    }
    let truncated = archive.get(&["truncated"])?;
    if let Some((key, array)) = &truncated {
        check_shape(path, key, array, &[n_episodes])?;
    }

    let to_f32 = |values: &[f64]| values.iter().map(|&v| v as f32).collect::<Vec<f32>>();
    let mut episodes = Vec::with_capacity(n_episodes);
    for e in 0..n_episodes {
        let rows = |array: &Array, rows: usize, width: usize| {
            let start = e * array.shape[1] * width;
            to_f32(&array.values[start..start + rows * width])
        };
        let flags = |array: &Array| -> Vec<bool> {
            array.values[e * length..(e + 1) * length]
                .iter()
                .map(|&v| v != 0.0)
                .collect()
        };
        let is_success = flags(&success);
        let episode = Episode {
            observation_dim,
            goal_dim,
            action_dim,
            observations: rows(&observations, length + 1, observation_dim),
            achieved_goals: rows(&achieved, length + 1, goal_dim),
            desired_goals: rows(&desired, length, goal_dim),
            actions: rows(&actions, length, action_dim),
            rewards: match &rewards {
                Some((_, array)) => rows(array, length, 1),
                None => is_success
                    .iter()
                    .map(|&s| if s { 0.0 } else { -1.0 })
                    .collect(),
            },
            terminated: match &terminated {
                Some((_, array)) => flags(array),
                None => vec![false; length],
            },
            is_success,
            truncated: match &truncated {
                Some((_, array)) => array.values[e] != 0.0,
                None => true,
            },
            is_demo: true,
        };
        episode
            .validate()
            .map_err(|err| RecordError::InvalidEpisode {
                path: path.to_path_buf(),
                episode: e as u64,
                detail: err.to_string(),
            })?;
        episodes.push(episode);
    }
    Ok(episodes)
}

/// The items along the first axis of a list, a tuple or an array (sub-arrays for an array
/// of rank 2 or more, elements for rank 1).
fn items(value: &Value) -> Option<Vec<Value>> {
    match value {
        Value::List(items) | Value::Tuple(items) => Some(items.clone()),
        Value::Array(array) => {
            let (&first, rest) = array.shape.split_first()?;
            let width: usize = rest.iter().product();
            if rest.is_empty() {
                return Some(match &array.data {
                    ArrayData::Numeric(values) => values.iter().map(|&v| Value::Float(v)).collect(),
                    ArrayData::Object(values) => values.clone(),
                });
            }
            let sub = |data: ArrayData| {
                Value::Array(Rc::new(pickle::Array {
                    shape: rest.to_vec(),
                    dtype: array.dtype,
                    data,
                }))
            };
            Some(match &array.data {
                ArrayData::Numeric(values) if width > 0 => values
                    .chunks_exact(width)
                    .map(|c| sub(ArrayData::Numeric(c.to_vec())))
                    .collect(),
                ArrayData::Object(values) if width > 0 => values
                    .chunks_exact(width)
                    .map(|c| sub(ArrayData::Object(c.to_vec())))
                    .collect(),
                ArrayData::Numeric(_) => (0..first)
                    .map(|_| sub(ArrayData::Numeric(Vec::new())))
                    .collect(),
                ArrayData::Object(_) => (0..first)
                    .map(|_| sub(ArrayData::Object(Vec::new())))
                    .collect(),
            })
        }
        _ => None,
    }
}

/// A vector of numbers: a 1-D numeric array, or a list / tuple / 1-D object array of numbers.
fn vector(value: &Value) -> Option<Vec<f64>> {
    match value {
        Value::Array(array) if array.shape.len() == 1 => match &array.data {
            ArrayData::Numeric(values) => Some(values.clone()),
            ArrayData::Object(values) => values.iter().map(Value::as_f64).collect(),
        },
        Value::List(values) | Value::Tuple(values) => values.iter().map(Value::as_f64).collect(),
        _ => None,
    }
}

/// Reads the reference layout: `obs` (already unpickled), `acs` and `info`.
fn import_reference<R: Read + std::io::Seek>(
    archive: &mut Archive<'_, R>,
    obs: &Value,
) -> Result<Vec<Episode>, RecordError> {
    let path = archive.path;
    let (_, acs) = archive.require_any(&["acs"])?;
    let acs = match acs {
        Decoded::Pickled(value) => value,
        Decoded::Numeric(array) => Value::Array(Rc::new(pickle::Array {
            shape: array.shape,
            dtype: Dtype {
                kind: ElementKind::Float,
                size: 8,
                big_endian: false,
            },
            data: ArrayData::Numeric(array.values),
        })),
    };
    let info = match archive.require_any(&["info"])? {
        (_, Decoded::Pickled(value)) => value,
        (key, Decoded::Numeric(_)) => {
            return Err(array_error(
                path,
                &key,
                "a numeric array; the reference layout stores a dict per step here",
            ));
        }
    };
    let err = |key: &str, detail: String| array_error(path, key, detail);
    let episodes_of = |key: &str, value: &Value| {
        items(value).ok_or_else(|| {
            err(
                key,
                format!("a {}, expected one entry per episode", value.type_name()),
            )
        })
    };
    let obs_episodes = episodes_of("obs", obs)?;
    let acs_episodes = episodes_of("acs", &acs)?;
    let info_episodes = episodes_of("info", &info)?;
    let n = obs_episodes.len();
    if acs_episodes.len() != n || info_episodes.len() != n {
        return Err(err(
            "acs",
            format!(
                "{} episodes of actions and {} of infos for {n} episodes of observations",
                acs_episodes.len(),
                info_episodes.len()
            ),
        ));
    }
    let mut episodes = Vec::with_capacity(n);
    for e in 0..n {
        let steps = |key: &str, value: &Value| {
            items(value).ok_or_else(|| {
                err(
                    key,
                    format!(
                        "episode {e}: a {}, expected a list of steps",
                        value.type_name()
                    ),
                )
            })
        };
        let obs_steps = steps("obs", &obs_episodes[e])?;
        let acs_steps = steps("acs", &acs_episodes[e])?;
        let info_steps = steps("info", &info_episodes[e])?;
        let length = acs_steps.len();
        if length == 0 {
            return Err(err("acs", format!("episode {e} has 0 steps")));
        }
        if obs_steps.len() != length + 1 || info_steps.len() != length {
            return Err(err(
                "obs",
                format!(
                    "episode {e}: {length} actions need {} observations and {length} infos, found {} and {}",
                    length + 1,
                    obs_steps.len(),
                    info_steps.len()
                ),
            ));
        }
        let mut observations = Vec::new();
        let mut achieved_goals = Vec::new();
        let mut desired_goals = Vec::new();
        let mut dims: Option<(usize, usize)> = None;
        for (t, step) in obs_steps.iter().enumerate() {
            let field = |name: &str| -> Result<Vec<f64>, RecordError> {
                let value = step.get(name).ok_or_else(|| {
                    err(
                        "obs",
                        format!(
                            "episode {e} step {t}: a {} without a `{name}` key",
                            step.type_name()
                        ),
                    )
                })?;
                vector(value).ok_or_else(|| {
                    err(
                        "obs",
                        format!(
                            "episode {e} step {t} `{name}`: a {}, expected a vector of numbers",
                            value.type_name()
                        ),
                    )
                })
            };
            let (o, ag, dg) = (
                field("observation")?,
                field("achieved_goal")?,
                field("desired_goal")?,
            );
            let (obs_dim, goal_dim) = *dims.get_or_insert((o.len(), ag.len()));
            if o.len() != obs_dim || ag.len() != goal_dim || dg.len() != goal_dim {
                return Err(err(
                    "obs",
                    format!(
                        "episode {e} step {t}: observation / achieved_goal / desired_goal of {} / {} / {} values, \
                         step 0 has {obs_dim} / {goal_dim} / {goal_dim}",
                        o.len(),
                        ag.len(),
                        dg.len()
                    ),
                ));
            }
            observations.extend(o.iter().map(|&v| v as f32));
            achieved_goals.extend(ag.iter().map(|&v| v as f32));
            if t < length {
                desired_goals.extend(dg.iter().map(|&v| v as f32));
            }
        }
        let (observation_dim, goal_dim) = dims.unwrap_or((0, 0));
        let mut actions = Vec::new();
        let mut action_dim = None;
        for (t, step) in acs_steps.iter().enumerate() {
            let a = vector(step).ok_or_else(|| {
                err(
                    "acs",
                    format!(
                        "episode {e} step {t}: a {}, expected a vector of numbers",
                        step.type_name()
                    ),
                )
            })?;
            let dim = *action_dim.get_or_insert(a.len());
            if a.len() != dim {
                return Err(err(
                    "acs",
                    format!("episode {e} step {t}: {} values, step 0 has {dim}", a.len()),
                ));
            }
            actions.extend(a.iter().map(|&v| v as f32));
        }
        let mut is_success = Vec::with_capacity(length);
        for (t, step) in info_steps.iter().enumerate() {
            let success = step
                .get("is_success")
                .and_then(Value::as_f64)
                .ok_or_else(|| {
                    err(
                        "info",
                        format!(
                            "episode {e} step {t}: a {} without a numeric `is_success`",
                            step.type_name()
                        ),
                    )
                })?;
            is_success.push(success != 0.0);
        }
        let episode = Episode {
            observation_dim,
            goal_dim,
            action_dim: action_dim.unwrap_or(0),
            observations,
            achieved_goals,
            desired_goals,
            actions,
            rewards: is_success
                .iter()
                .map(|&s| if s { 0.0 } else { -1.0 })
                .collect(),
            terminated: vec![false; length],
            is_success,
            truncated: true,
            is_demo: true,
        };
        episode
            .validate()
            .map_err(|error| RecordError::InvalidEpisode {
                path: path.to_path_buf(),
                episode: e as u64,
                detail: error.to_string(),
            })?;
        if let Some(first) = episodes.first() {
            let first: &Episode = first;
            let found = (
                episode.observation_dim,
                episode.goal_dim,
                episode.action_dim,
            );
            let expected = (first.observation_dim, first.goal_dim, first.action_dim);
            if found != expected {
                return Err(RecordError::InvalidEpisode {
                    path: path.to_path_buf(),
                    episode: e as u64,
                    detail: format!(
                        "(observation_dim, goal_dim, action_dim) = {found:?}, episode 0 has {expected:?}"
                    ),
                });
            }
        }
        episodes.push(episode);
    }
    Ok(episodes)
}

fn npy_bytes<T: npyz::AutoSerialize + Copy>(
    shape: &[u64],
    values: &[T],
) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(&mut bytes)
        .begin_nd()?;
    writer.extend(values.iter().copied())?;
    writer.finish()?;
    Ok(bytes)
}

/// Writes episodes (all of the same length and dimensions) as an `.npz` file with the keys
/// listed in the module documentation; written to a temporary file and renamed.
pub fn export_npz(path: &Path, episodes: &[Episode]) -> Result<(), RecordError> {
    let first = episodes
        .first()
        .ok_or_else(|| npz_error(path, "no episodes to export"))?;
    let (length, observation_dim, goal_dim, action_dim) = (
        first.len(),
        first.observation_dim,
        first.goal_dim,
        first.action_dim,
    );
    for (e, episode) in episodes.iter().enumerate() {
        let invalid = |detail: String| RecordError::InvalidEpisode {
            path: path.to_path_buf(),
            episode: e as u64,
            detail,
        };
        episode.validate().map_err(|err| invalid(err.to_string()))?;
        let found = (
            episode.len(),
            episode.observation_dim,
            episode.goal_dim,
            episode.action_dim,
        );
        if found != (length, observation_dim, goal_dim, action_dim) {
            return Err(invalid(format!(
                "(steps, observation_dim, goal_dim, action_dim) = {found:?}, but episode 0 has {:?}; \
                 npz arrays need equal lengths and dimensions",
                (length, observation_dim, goal_dim, action_dim)
            )));
        }
    }
    let n = episodes.len() as u64;
    let (t, o, g, a) = (
        length as u64,
        observation_dim as u64,
        goal_dim as u64,
        action_dim as u64,
    );
    let concat = |f: &dyn Fn(&Episode) -> &[f32]| {
        episodes
            .iter()
            .flat_map(|e| f(e).iter().copied())
            .collect::<Vec<f32>>()
    };
    let concat_flags = |f: &dyn Fn(&Episode) -> &[bool]| {
        episodes
            .iter()
            .flat_map(|e| f(e).iter().copied())
            .collect::<Vec<bool>>()
    };
    let io = |e: std::io::Error| npz_error(path, e);
    let arrays: Vec<(&str, Vec<u8>)> = vec![
        (
            "acs",
            npy_bytes(&[n, t, a], &concat(&|e| &e.actions)).map_err(io)?,
        ),
        (
            "obs",
            npy_bytes(&[n, t + 1, o], &concat(&|e| &e.observations)).map_err(io)?,
        ),
        (
            "achieved_goal",
            npy_bytes(&[n, t + 1, g], &concat(&|e| &e.achieved_goals)).map_err(io)?,
        ),
        (
            "desired_goal",
            npy_bytes(&[n, t, g], &concat(&|e| &e.desired_goals)).map_err(io)?,
        ),
        (
            "info_is_success",
            npy_bytes(&[n, t], &concat_flags(&|e| &e.is_success)).map_err(io)?,
        ),
        (
            "rewards",
            npy_bytes(&[n, t], &concat(&|e| &e.rewards)).map_err(io)?,
        ),
        (
            "terminated",
            npy_bytes(&[n, t], &concat_flags(&|e| &e.terminated)).map_err(io)?,
        ),
        (
            "truncated",
            npy_bytes(
                &[n],
                &episodes.iter().map(|e| e.truncated).collect::<Vec<bool>>(),
            )
            .map_err(io)?,
        ),
    ];

    crate::temp::remove_stale_and_say(path);
    let (file, temp_path) = crate::temp::create_beside(path)
        .and_then(|f| f.keep().map_err(|e| e.error))
        .map_err(|source| RecordError::Io {
            path: crate::temp::pattern(path),
            action: "create",
            source,
        })?;
    let result = (|| -> Result<(), RecordError> {
        let mut zip = ZipWriter::new(std::io::BufWriter::new(file));
        let options = FileOptions::default()
            .compression_method(CompressionMethod::Stored)
            .last_modified_time(DateTime::default());
        for (key, bytes) in &arrays {
            zip.start_file(format!("{key}.npy"), options)
                .map_err(|e| npz_error(path, e))?;
            zip.write_all(bytes).map_err(|e| npz_error(path, e))?;
        }
        let buffered = zip.finish().map_err(|e| npz_error(path, e))?;
        let file = buffered
            .into_inner()
            .map_err(|e| npz_error(path, e.into_error()))?;
        file.sync_all().map_err(|source| RecordError::Io {
            path: temp_path.clone(),
            action: "sync",
            source,
        })?;
        std::fs::rename(&temp_path, path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            action: "rename temporary file onto",
            source,
        })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp_path);
    }
    result
}
