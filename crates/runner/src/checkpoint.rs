//! Checkpoints: the learner's tensors in a safetensors file, with the run's config and
//! progress in its metadata. Written atomically (temporary file, then rename), so a crash
//! never leaves a half-written checkpoint under the final name.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use herd_learner::{Tensor, TensorData, TensorMap};
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};

use crate::RunError;
use crate::config::TrainConfig;

/// Format tag in the metadata. Format 2 carries the checksum `sha256` in the metadata (see
/// [`content_sha256`]), verified on load; format 1 files predate it and are read unverified.
pub const FORMAT: &str = "herd-checkpoint-2";
const FORMAT_1: &str = "herd-checkpoint-1";

/// The checksum of a checkpoint: SHA-256 over the `herd` metadata JSON, then per tensor in
/// name order its name, dtype tag (0 = F32, 1 = F64), shape (u64 little-endian each) and
/// little-endian data bytes; hex.
pub fn content_sha256<'a>(
    meta_json: &str,
    tensors: impl Iterator<Item = (&'a str, u8, &'a [usize], &'a [u8])>,
) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(meta_json.as_bytes());
    for (name, dtype, shape, data) in tensors {
        h.update((name.len() as u64).to_le_bytes());
        h.update(name.as_bytes());
        h.update([dtype]);
        h.update((shape.len() as u64).to_le_bytes());
        for d in shape {
            h.update((*d as u64).to_le_bytes());
        }
        h.update((data.len() as u64).to_le_bytes());
        h.update(data);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// What a checkpoint says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// The checkpoint format's name and version ([`FORMAT`]; format 1 is still read).
    pub format: String,
    /// The full training config (TOML).
    pub config: String,
    /// Epochs completed when the checkpoint was written.
    pub epoch: usize,
    /// Environment steps taken by then, over all workers.
    pub env_steps: u64,
    /// `None` when the epoch ran no test episode.
    pub test_success: Option<f64>,
    /// The checkpoint's checksum ([`content_sha256`] of this metadata with `sha256` empty
    /// and the tensors); set by [`to_bytes`], empty in format 1 files.
    #[serde(default)]
    pub sha256: String,
}

/// How atomic writes put bytes into their temporary file: the file system (the default), or
/// a function given by a test to inject failures (a full disk, a read-only directory).
#[derive(Clone, Default)]
pub struct FileWriter(Option<std::sync::Arc<WriteFn>>);

/// A replacement for writing `bytes` to a new file at `path`.
pub type WriteFn = dyn Fn(&Path, &[u8]) -> std::io::Result<()> + Send + Sync;

impl std::fmt::Debug for FileWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "FileWriter(custom)"
        } else {
            "FileWriter(files)"
        })
    }
}

impl FileWriter {
    /// Writes through `write` instead of the file system.
    pub fn custom(write: std::sync::Arc<WriteFn>) -> Self {
        FileWriter(Some(write))
    }

    fn write(&self, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
        match &self.0 {
            Some(write) => write(path, bytes),
            None => {
                use std::io::Write;
                let mut f = std::fs::File::create(path)?;
                f.write_all(bytes)?;
                f.sync_all()
            }
        }
    }
}

/// The temporary name of an atomic write of `path` (`latest.safetensors.tmp`).
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes `path` atomically: a temporary file beside it, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    write_atomic_with(path, bytes, &FileWriter::default(), &|| {})
}

/// [`write_atomic`] through `writer`, calling `before_rename` between the complete temporary
/// file and the rename. On a failure the temporary file is removed and `path` is left as it
/// was; the error names `path`.
pub fn write_atomic_with(
    path: &Path,
    bytes: &[u8],
    writer: &FileWriter,
    before_rename: &dyn Fn(),
) -> Result<(), RunError> {
    let io = |e: std::io::Error| RunError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let tmp = temporary_path(path);
    if let Err(e) = writer.write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    before_rename();
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

/// Serialises tensors and metadata (deterministic bytes: sorted names, one metadata key).
pub fn to_bytes(tensors: &TensorMap, meta: &CheckpointMeta) -> Result<Vec<u8>, String> {
    let raw: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(name, t)| {
            let (dtype, bytes) = match &t.data {
                TensorData::F32(v) => {
                    (Dtype::F32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
                }
                TensorData::F64(v) => {
                    (Dtype::F64, v.iter().flat_map(|x| x.to_le_bytes()).collect())
                }
            };
            (name.clone(), dtype, t.shape.clone(), bytes)
        })
        .collect();
    let views = raw
        .iter()
        .map(|(name, dtype, shape, bytes)| {
            TensorView::new(*dtype, shape.clone(), bytes)
                .map(|v| (name.clone(), v))
                .map_err(|e| e.to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    let unsummed = CheckpointMeta {
        sha256: String::new(),
        ..meta.clone()
    };
    let meta_json = serde_json::to_string(&unsummed).map_err(|e| e.to_string())?;
    let sum = content_sha256(
        &meta_json,
        raw.iter().map(|(name, dtype, shape, bytes)| {
            (
                name.as_str(),
                (*dtype == Dtype::F64) as u8,
                shape.as_slice(),
                bytes.as_slice(),
            )
        }),
    );
    let summed = CheckpointMeta {
        sha256: sum,
        ..unsummed
    };
    // One metadata key: safetensors writes the map in its iteration order.
    let mut info = HashMap::new();
    info.insert(
        "herd".to_string(),
        serde_json::to_string(&summed).map_err(|e| e.to_string())?,
    );
    safetensors::serialize(views, Some(info)).map_err(|e| e.to_string())
}

/// Writes a checkpoint atomically.
pub fn save(path: &Path, tensors: &TensorMap, meta: &CheckpointMeta) -> Result<(), RunError> {
    save_with(path, tensors, meta, &FileWriter::default())
}

/// [`save`] through `writer`.
pub fn save_with(
    path: &Path,
    tensors: &TensorMap,
    meta: &CheckpointMeta,
    writer: &FileWriter,
) -> Result<(), RunError> {
    let bytes = to_bytes(tensors, meta).map_err(|message| RunError::Checkpoint {
        file: path.to_path_buf(),
        message,
    })?;
    write_atomic_with(path, &bytes, writer, &|| {})
}

/// Refuses `--init-from` a checkpoint trained for another environment or network: the
/// fields that decide what the weights mean must be equal — all of `env` (task, dimensions,
/// robot and its settings) and `algo.kind`, `algo.hidden`, `algo.td3`, `algo.normalize`.
pub fn check_init_from(checkpoint: &Checkpoint, config: &TrainConfig) -> Result<(), RunError> {
    let value = |c: &TrainConfig| toml::Value::try_from(c).expect("configs serialise");
    let (old, new) = (value(&checkpoint.config), value(config));
    let fields = [
        "env",
        "algo.kind",
        "algo.hidden",
        "algo.td3",
        "algo.normalize",
    ];
    for field in fields {
        let get = |v: &toml::Value| {
            field
                .split('.')
                .try_fold(v.clone(), |v, key| v.get(key).cloned())
                .map(|v| v.to_string())
                .unwrap_or_else(|| "absent".into())
        };
        let (was, now) = (get(&old), get(&new));
        if was != now {
            return Err(RunError::Checkpoint {
                file: checkpoint.path.clone(),
                message: format!(
                    "field `{field}` is {was} in the checkpoint's config and {now} in this run's; `--init-from` needs equal {}",
                    fields.join(", ")
                ),
            });
        }
    }
    Ok(())
}

/// A loaded checkpoint.
pub struct Checkpoint {
    /// The file read.
    pub path: PathBuf,
    /// Its metadata.
    pub meta: CheckpointMeta,
    /// The run's resolved configuration.
    pub config: TrainConfig,
    /// The learner's state.
    pub tensors: TensorMap,
}

/// Reads a checkpoint, with errors naming the file and what is wrong.
pub fn load(path: &Path) -> Result<Checkpoint, RunError> {
    let err = |message: String| RunError::Checkpoint {
        file: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| RunError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes)
        .map_err(|e| err(format!("not a safetensors file: {e}")))?;
    let meta_json = header
        .metadata()
        .as_ref()
        .and_then(|m| m.get("herd"))
        .ok_or_else(|| err("metadata key `herd` is missing (not a herd checkpoint)".into()))?;
    let meta: CheckpointMeta =
        serde_json::from_str(meta_json).map_err(|e| err(format!("metadata `herd`: {e}")))?;
    if meta.format != FORMAT && meta.format != FORMAT_1 {
        return Err(err(format!(
            "format `{}`, expected `{FORMAT}`",
            meta.format
        )));
    }

    let config = TrainConfig::from_toml(&meta.config, &path.join("<metadata config>"))?;
    if let crate::config::EnvConfig::Arm(arm) = &config.env
        && let Some(urdf) = &arm.robot.urdf
        && !urdf.exists()
    {
        let hint = if urdf.is_relative() {
            format!(
                " (a relative path, resolved against the current directory {}; run from the directory the run was trained in, usually the repository root)",
                std::env::current_dir()
                    .map(|d| d.display().to_string())
                    .unwrap_or_else(|_| "?".into())
            )
        } else {
            String::new()
        };
        return Err(err(format!(
            "the robot URDF `{}` named by the checkpoint's stored config (env.robot.urdf) does not exist{hint}",
            urdf.display()
        )));
    }
    let st = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| err(e.to_string()))?;
    if meta.format == FORMAT {
        let mut views = st.tensors();
        views.sort_by(|a, b| a.0.cmp(&b.0));
        let unsummed = CheckpointMeta {
            sha256: String::new(),
            ..meta.clone()
        };
        let unsummed_json = serde_json::to_string(&unsummed).map_err(|e| err(e.to_string()))?;
        let sum = content_sha256(
            &unsummed_json,
            views.iter().map(|(name, v)| {
                (
                    name.as_str(),
                    (v.dtype() == Dtype::F64) as u8,
                    v.shape(),
                    v.data(),
                )
            }),
        );
        if meta.sha256.is_empty() {
            return Err(err("the metadata has no checksum (`sha256`)".into()));
        }
        if meta.sha256 != sum {
            return Err(err(
                "checksum mismatch: the file was altered or damaged after it was written".into(),
            ));
        }
    }
    let mut tensors = TensorMap::new();
    for (name, view) in st.tensors() {
        let data = match view.dtype() {
            Dtype::F32 => TensorData::F32(
                view.data()
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
            ),
            Dtype::F64 => TensorData::F64(
                view.data()
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
            ),
            other => {
                return Err(err(format!(
                    "tensor `{name}` has dtype {other:?}, expected F32 or F64"
                )));
            }
        };
        let finite = match &data {
            TensorData::F32(v) => v.iter().all(|x| x.is_finite()),
            TensorData::F64(v) => v.iter().all(|x| x.is_finite()),
        };
        if !finite {
            return Err(err(format!(
                "tensor `{name}` holds a NaN or infinite value"
            )));
        }
        tensors.insert(
            name,
            Tensor {
                shape: view.shape().to_vec(),
                data,
            },
        );
    }
    Ok(Checkpoint {
        path: path.to_path_buf(),
        meta,
        config,
        tensors,
    })
}
