//! The `herd.demo` metadata record of a demo file (docs/demo-format.md).

use std::collections::BTreeMap;
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use sha2::{Digest, Sha256};

use crate::RecordError;

/// Version of the demo format this crate writes and reads (metadata key `format_version`).
pub const FORMAT_VERSION: u32 = 1;

/// Name of the MCAP metadata record that describes the file.
pub const META_RECORD: &str = "herd.demo";
/// Name of the MCAP metadata record written last, holding the totals.
pub const END_RECORD: &str = "herd.demo.end";
/// Prefix of the metadata keys that hold free generator settings.
pub const GENERATOR_PREFIX: &str = "generator.";

/// Whether a file holds demonstrations or recorded (e.g. evaluation) episodes.
///
/// Episodes read from a [`EpisodeKind::Demo`] file come back with `is_demo = true`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EpisodeKind {
    /// Demonstrations (scripted or human), for the demo buffer.
    #[default]
    Demo,
    /// Episodes recorded from any policy, e.g. `eval --record`.
    Recording,
}

impl EpisodeKind {
    /// The name written in the file's metadata (`demo` or `recording`).
    pub fn as_str(self) -> &'static str {
        match self {
            EpisodeKind::Demo => "demo",
            EpisodeKind::Recording => "recording",
        }
    }
}

impl fmt::Display for EpisodeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for EpisodeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "demo" => Ok(EpisodeKind::Demo),
            "recording" => Ok(EpisodeKind::Recording),
            other => Err(format!("expected `demo` or `recording`, found `{other}`")),
        }
    }
}

/// Per-file description, stored as the MCAP metadata record `herd.demo`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DemoMeta {
    /// Demo or recording.
    pub kind: EpisodeKind,
    /// Task name, snake_case (`reach`, `push`, `slide`, `pick_place`, `stack`, ...).
    pub task: String,
    /// Robot description file as given to the simulator (e.g. `robots/arm.urdf`, or
    /// herd-sim's label of its bundled robot); empty for environments without one.
    pub robot: String,
    /// Lowercase hex SHA-256 of the robot file's bytes ([`sha256_file`], [`sha256_hex`]);
    /// empty if none.
    pub robot_sha256: String,
    /// Action mode of the environment (`cartesian` or `joint`; free text for other envs).
    pub action_mode: String,
    /// Seed the whole file was generated from, if any.
    pub seed: Option<u64>,
    /// Length of an observation vector.
    pub observation_dim: usize,
    /// Length of a goal vector (achieved and desired goals alike).
    pub goal_dim: usize,
    /// Length of an action vector.
    pub action_dim: usize,
    /// Simulated duration of one environment step in nanoseconds (0.04 s = 40,000,000 for
    /// the arm tasks). Message log times advance by this much per step.
    pub step_duration_ns: u64,
    /// Free generator settings (noise, fraction of poor episodes, ...), stored as
    /// `generator.<key>` metadata entries.
    pub generator: BTreeMap<String, String>,
    /// The environment settings the episodes were recorded with, as JSON (for the arm,
    /// herd-sim's [`ArmEnvConfig::recorded`](https://docs.rs/herd-sim) of its
    /// `ArmEnvConfig`: everything that moves the arm and the objects), stored as `env_config`;
    /// empty when unknown (files written before herd recorded it, or by other tools).
    pub env_config: String,
}

impl DemoMeta {
    /// A description with the given task and dimensions, a 0.04 s step, no robot file, no
    /// seed and no generator settings.
    pub fn new(task: &str, observation_dim: usize, goal_dim: usize, action_dim: usize) -> Self {
        DemoMeta {
            kind: EpisodeKind::Demo,
            task: task.to_string(),
            robot: String::new(),
            robot_sha256: String::new(),
            action_mode: "cartesian".to_string(),
            seed: None,
            observation_dim,
            goal_dim,
            action_dim,
            step_duration_ns: 40_000_000,
            generator: BTreeMap::new(),
            env_config: String::new(),
        }
    }

    /// The metadata record's key/value map.
    pub(crate) fn to_map(&self) -> BTreeMap<String, String> {
        let mut map = BTreeMap::new();
        map.insert("format_version".into(), FORMAT_VERSION.to_string());
        map.insert("kind".into(), self.kind.to_string());
        map.insert("task".into(), self.task.clone());
        map.insert("robot".into(), self.robot.clone());
        map.insert("robot_sha256".into(), self.robot_sha256.clone());
        map.insert("action_mode".into(), self.action_mode.clone());
        map.insert(
            "seed".into(),
            self.seed.map(|s| s.to_string()).unwrap_or_default(),
        );
        map.insert("observation_dim".into(), self.observation_dim.to_string());
        map.insert("goal_dim".into(), self.goal_dim.to_string());
        map.insert("action_dim".into(), self.action_dim.to_string());
        map.insert("step_duration_ns".into(), self.step_duration_ns.to_string());
        for (key, value) in &self.generator {
            map.insert(format!("{GENERATOR_PREFIX}{key}"), value.clone());
        }
        if !self.env_config.is_empty() {
            map.insert("env_config".into(), self.env_config.clone());
        }
        map
    }

    /// Parses the metadata record's map; unknown keys outside `generator.` are ignored.
    pub(crate) fn from_map(
        path: &Path,
        map: &BTreeMap<String, String>,
    ) -> Result<Self, RecordError> {
        let get = |key: &str| -> Result<&String, RecordError> {
            map.get(key).ok_or_else(|| RecordError::BadMetadata {
                path: path.to_path_buf(),
                key: key.to_string(),
                detail: "missing".into(),
            })
        };
        fn parse<T: FromStr>(path: &Path, key: &str, value: &str) -> Result<T, RecordError>
        where
            T::Err: fmt::Display,
        {
            value.parse::<T>().map_err(|e| RecordError::BadMetadata {
                path: path.to_path_buf(),
                key: key.to_string(),
                detail: format!("`{}`: {e}", shorten(value)),
            })
        }
        let version: u32 = parse(path, "format_version", get("format_version")?)?;
        if version != FORMAT_VERSION {
            return Err(RecordError::UnsupportedVersion {
                path: path.to_path_buf(),
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        let seed_text = get("seed")?;
        let seed = if seed_text.is_empty() {
            None
        } else {
            Some(parse(path, "seed", seed_text)?)
        };
        let robot_sha256 = get("robot_sha256")?;
        if !(robot_sha256.is_empty()
            || (robot_sha256.len() == 64
                && robot_sha256
                    .bytes()
                    .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))))
        {
            return Err(RecordError::BadMetadata {
                path: path.to_path_buf(),
                key: "robot_sha256".into(),
                detail: format!(
                    "`{}`: expected 64 lowercase hex digits or nothing",
                    shorten(robot_sha256)
                ),
            });
        }
        let generator = map
            .iter()
            .filter_map(|(k, v)| {
                k.strip_prefix(GENERATOR_PREFIX)
                    .map(|k| (k.to_string(), v.clone()))
            })
            .collect();
        Ok(DemoMeta {
            kind: parse(path, "kind", get("kind")?)?,
            task: get("task")?.clone(),
            robot: get("robot")?.clone(),
            robot_sha256: robot_sha256.clone(),
            action_mode: get("action_mode")?.clone(),
            seed,
            observation_dim: parse(path, "observation_dim", get("observation_dim")?)?,
            goal_dim: parse(path, "goal_dim", get("goal_dim")?)?,
            action_dim: parse(path, "action_dim", get("action_dim")?)?,
            step_duration_ns: parse(path, "step_duration_ns", get("step_duration_ns")?)?,
            generator,
            env_config: map.get("env_config").cloned().unwrap_or_default(),
        })
    }
}

/// A value quoted in an error message: at most 80 characters of it.
fn shorten(value: &str) -> String {
    match value.char_indices().nth(80) {
        None => value.to_string(),
        Some((end, _)) => format!("{}...", &value[..end]),
    }
}

/// Lowercase hex SHA-256 of a file's bytes (for [`DemoMeta::robot_sha256`]).
pub fn sha256_file(path: &Path) -> Result<String, RecordError> {
    let io_error = |source| RecordError::Io {
        path: PathBuf::from(path),
        action: "hash",
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io_error)?;
    let mut hasher = Sha256::new();
    let mut buffer = [0u8; 64 * 1024];
    loop {
        let n = file.read(&mut buffer).map_err(io_error)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// Lowercase hex SHA-256 of `bytes` (for [`DemoMeta::robot_sha256`] of a robot description
/// held in memory, such as herd-sim's bundled one).
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_map_round_trips() {
        let mut meta = DemoMeta::new("pick_place", 25, 3, 4);
        meta.seed = Some(7);
        meta.robot = "configs/robots/panda.urdf".into();
        meta.generator.insert("noise".into(), "0.1".into());
        let map = meta.to_map();
        assert_eq!(map["generator.noise"], "0.1");
        let back = DemoMeta::from_map(Path::new("x.mcap"), &map).unwrap();
        assert_eq!(back, meta);
    }

    #[test]
    fn sha256_of_bytes_and_of_a_file_agree() {
        // FIPS 180-2, appendix B.1: SHA-256("abc").
        let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        assert_eq!(sha256_hex(b"abc"), abc);
        let path = std::env::temp_dir().join(format!("herd-record-sha-{}.txt", std::process::id()));
        std::fs::write(&path, b"abc").unwrap();
        let from_file = sha256_file(&path);
        std::fs::remove_file(&path).unwrap();
        assert_eq!(from_file.unwrap(), abc);
    }

    #[test]
    fn newer_version_is_refused() {
        let mut map = DemoMeta::new("reach", 10, 3, 4).to_map();
        map.insert("format_version".into(), "99".into());
        let err = DemoMeta::from_map(Path::new("x.mcap"), &map).unwrap_err();
        assert!(
            matches!(err, RecordError::UnsupportedVersion { found: 99, .. }),
            "{err}"
        );
    }

    #[test]
    fn sha256_of_known_bytes() {
        let dir = std::env::temp_dir().join(format!("herd-record-sha-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("abc.txt");
        std::fs::write(&file, b"abc").unwrap();
        // SHA-256("abc") from FIPS 180-2, appendix B.1.
        assert_eq!(
            sha256_file(&file).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
