//! The summary of a demo or recording file (`cargo xtask inspect`).

use std::fmt;
use std::path::{Path, PathBuf};

use crate::{EpisodeKind, Expect, ReadMode, RecordError, read_demo_file};

/// What `cargo xtask inspect <file>` prints.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The file summarised.
    pub path: PathBuf,
    /// Whether the episodes are demonstrations or recorded rollouts.
    pub kind: EpisodeKind,
    /// The task the episodes were recorded on.
    pub task: String,
    /// The robot description file as the metadata names it (see [`crate::DemoMeta::robot`]).
    pub robot: String,
    /// Lowercase hex SHA-256 of the robot file (see [`crate::DemoMeta::robot_sha256`]).
    pub robot_sha256: String,
    /// The action mode of the recorded actions (e.g. `cartesian`).
    pub action_mode: String,
    /// The base seed of the generating run, if the file records one.
    pub seed: Option<u64>,
    /// Number of complete episodes read.
    pub episodes: usize,
    /// Total number of steps (actions) over all episodes.
    pub steps: usize,
    /// Fraction of episodes whose last step `is_success`; 0 (and shown as no data) when the
    /// file holds no episode, as `mean_return` and `mean_length`.
    pub success_rate: f64,
    /// Mean undiscounted return per episode.
    pub mean_return: f64,
    /// Mean episode length, steps.
    pub mean_length: f64,
    /// Length of an observation vector.
    pub observation_dim: usize,
    /// Length of a goal vector (achieved and desired goals alike).
    pub goal_dim: usize,
    /// Length of an action vector.
    pub action_dim: usize,
    /// Whether a `foxglove.SceneUpdate` channel with frames is present.
    pub has_scene: bool,
    /// File size.
    pub bytes: u64,
    /// Generator settings, sorted by key.
    pub generator: Vec<(String, String)>,
    /// The recorded environment settings (the `env_config` metadata, see
    /// [`crate::DemoMeta::env_config`]) flattened to dotted keys, sorted, each
    /// value as JSON; empty when the file records none.
    pub env: Vec<(String, String)>,
}

/// Reads `path` strictly (any damage is an error) and summarises it.
pub fn inspect(path: &Path) -> Result<Summary, RecordError> {
    let file = read_demo_file(path, &Expect::default(), ReadMode::Strict)?;
    let bytes = std::fs::metadata(path)
        .map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            action: "stat",
            source,
        })?
        .len();
    let episodes = file.episodes.len();
    let steps: usize = file.episodes.iter().map(|e| e.len()).sum();
    let successes = file.episodes.iter().filter(|e| e.success()).count();
    let total_return: f64 = file
        .episodes
        .iter()
        .map(|e| e.episode_return() as f64)
        .sum();
    let per = |x: f64| {
        if episodes == 0 {
            0.0
        } else {
            x / episodes as f64
        }
    };
    let meta = file.meta;
    let env = env_settings(&meta.env_config).map_err(|detail| RecordError::BadMetadata {
        path: path.to_path_buf(),
        key: "env_config".into(),
        detail,
    })?;
    Ok(Summary {
        path: path.to_path_buf(),
        kind: meta.kind,
        task: meta.task,
        robot: meta.robot,
        robot_sha256: meta.robot_sha256,
        action_mode: meta.action_mode,
        seed: meta.seed,
        episodes,
        steps,
        success_rate: per(successes as f64),
        mean_return: per(total_return),
        mean_length: per(steps as f64),
        observation_dim: meta.observation_dim,
        goal_dim: meta.goal_dim,
        action_dim: meta.action_dim,
        has_scene: file.scenes.iter().any(Option::is_some),
        bytes,
        generator: meta.generator.into_iter().collect(),
        env,
    })
}

/// `env_config`'s settings as `(dotted key, JSON value)` pairs: nested objects are followed,
/// arrays and other values are leaves.
fn env_settings(json: &str) -> Result<Vec<(String, String)>, String> {
    fn walk(prefix: &str, value: &serde_json::Value, out: &mut Vec<(String, String)>) {
        match value {
            serde_json::Value::Object(map) => {
                for (key, value) in map {
                    let key = if prefix.is_empty() {
                        key.clone()
                    } else {
                        format!("{prefix}.{key}")
                    };
                    walk(&key, value, out);
                }
            }
            leaf => out.push((prefix.to_string(), leaf.to_string())),
        }
    }
    if json.is_empty() {
        return Ok(Vec::new());
    }
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| format!("not JSON: {e}"))?;
    if !value.is_object() {
        return Err("not a JSON object".into());
    }
    let mut out = Vec::new();
    walk("", &value, &mut out);
    Ok(out)
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file          {}", self.path.display())?;
        writeln!(f, "kind          {}", self.kind)?;
        writeln!(f, "task          {}", self.task)?;
        let robot = if self.robot.is_empty() {
            "-"
        } else {
            &self.robot
        };
        let hash = if self.robot_sha256.is_empty() {
            "-"
        } else {
            &self.robot_sha256
        };
        writeln!(f, "robot         {robot} (sha256 {hash})")?;
        writeln!(f, "action mode   {}", self.action_mode)?;
        match self.seed {
            Some(seed) => writeln!(f, "seed          {seed}")?,
            None => writeln!(f, "seed          -")?,
        }
        writeln!(
            f,
            "dimensions    observation {}, goal {}, action {}",
            self.observation_dim, self.goal_dim, self.action_dim
        )?;
        writeln!(f, "episodes      {}", self.episodes)?;
        if self.episodes == 0 {
            // Rates and means over no episode are no data, not 0.
            writeln!(f, "steps         0")?;
            writeln!(f, "success rate  - (no data: no episode)")?;
            writeln!(f, "mean return   - (no data: no episode)")?;
        } else {
            writeln!(
                f,
                "steps         {} (mean length {:.1})",
                self.steps, self.mean_length
            )?;
            writeln!(f, "success rate  {:.3}", self.success_rate)?;
            writeln!(f, "mean return   {:.3}", self.mean_return)?;
        }
        writeln!(
            f,
            "scene         {}",
            if self.has_scene {
                "yes (/herd/scene)"
            } else {
                "no"
            }
        )?;
        write!(f, "bytes         {}", self.bytes)?;
        for (key, value) in &self.generator {
            write!(f, "\ngenerator     {key} = {value}")?;
        }
        for (key, value) in &self.env {
            write!(f, "\nenv           {key} = {value}")?;
        }
        Ok(())
    }
}
