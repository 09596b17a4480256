//! Import and export of the numeric subset of the reference `.npz` demo format.
//!
//! Arrays read (shapes with `E` episodes of `T` steps; all episodes in one file share `T`):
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
//! Export writes all eight keys under their first names, as float32 / bool, uncompressed,
//! with a fixed 1980-01-01 timestamp so the same episodes give the same bytes. Pickled object
//! arrays (dtype `O`, what `np.savez` makes of lists of dicts) are refused with
//! [`RecordError::PickledArray`].

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use herd_core::Episode;
use npyz::zip::write::FileOptions;
use npyz::zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};
use npyz::{DType, NpyFile, Order, TypeChar, WriterBuilder};

use crate::RecordError;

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

/// The header dictionary text of a `.npy` entry, if it parses that far.
fn header_text(bytes: &[u8]) -> Option<String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return None;
    }
    let (length, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        if bytes.len() < 12 {
            return None;
        }
        (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )
    };
    bytes
        .get(start..start + length)
        .map(|text| String::from_utf8_lossy(text).into_owned())
}

fn is_object_dtype(header: &str) -> bool {
    header.contains("'|O'") || header.contains("'O'") || header.contains("\"|O\"")
}

fn decode(path: &Path, key: &str, bytes: &[u8]) -> Result<Array, RecordError> {
    if header_text(bytes).is_some_and(|h| is_object_dtype(&h)) {
        return Err(RecordError::PickledArray {
            path: path.to_path_buf(),
            key: key.to_string(),
        });
    }
    let file = NpyFile::new(bytes).map_err(|e| array_error(path, key, e))?;
    if file.order() == Order::Fortran && file.shape().len() > 1 {
        return Err(array_error(
            path,
            key,
            "Fortran-ordered arrays are not read; save with C order",
        ));
    }
    let shape: Vec<usize> = file.shape().iter().map(|&d| d as usize).collect();
    let DType::Plain(type_str) = file.dtype() else {
        return Err(array_error(
            path,
            key,
            "structured or nested dtype; expected a plain numeric array",
        ));
    };
    let size = type_str.size_field();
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
    Ok(Array { shape, values })
}

struct Archive<'a> {
    path: &'a Path,
    zip: ZipArchive<std::io::BufReader<std::fs::File>>,
}

impl Archive<'_> {
    /// The first of `keys` present in the archive, decoded.
    fn get(&mut self, keys: &[&str]) -> Result<Option<(String, Array)>, RecordError> {
        for key in keys {
            let entry = match self.zip.by_name(&format!("{key}.npy")) {
                Ok(entry) => Some(entry),
                Err(npyz::zip::result::ZipError::FileNotFound) => None,
                Err(e) => return Err(array_error(self.path, key, e)),
            };
            if let Some(mut entry) = entry {
                let mut bytes = Vec::new();
                entry
                    .read_to_end(&mut bytes)
                    .map_err(|e| array_error(self.path, key, e))?;
                return Ok(Some((key.to_string(), decode(self.path, key, &bytes)?)));
            }
        }
        Ok(None)
    }

    fn require(&mut self, keys: &[&str]) -> Result<(String, Array), RecordError> {
        self.get(keys)?.ok_or_else(|| {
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
        })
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

/// Reads episodes from an `.npz` file holding the numeric arrays listed in the module
/// documentation. The episodes have `is_demo = true`.
pub fn import_npz(path: &Path) -> Result<Vec<Episode>, RecordError> {
    let file = std::fs::File::open(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        action: "open",
        source,
    })?;
    let zip = ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| npz_error(path, e))?;
    let mut archive = Archive { path, zip };

    let (actions_key, actions) = archive.require(&["acs"])?;
    check_rank(path, &actions_key, &actions, 3)?;
    let (n_episodes, length, action_dim) = (actions.shape[0], actions.shape[1], actions.shape[2]);
    if length == 0 {
        return Err(array_error(path, &actions_key, "episodes have 0 steps"));
    }
    let (observations_key, observations) = archive.require(&["obs"])?;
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

    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp_path: PathBuf =
        path.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
    let result = (|| -> Result<(), RecordError> {
        let file = std::fs::File::create(&temp_path).map_err(|source| RecordError::Io {
            path: temp_path.clone(),
            action: "create",
            source,
        })?;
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
