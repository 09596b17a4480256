//! Writing a demo file atomically and deterministically (docs/demo-format.md).

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use herd_core::Episode;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use tempfile::NamedTempFile;

use crate::messages::{
    EPISODE_CHANNEL_ID, EPISODE_SCHEMA_NAME, EPISODE_TOPIC, EpisodeMessage, SCENE_CHANNEL_ID,
    SCENE_TOPIC, STEP_CHANNEL_ID, STEP_SCHEMA_NAME, STEP_TOPIC, StepMessage, episode_schema,
    step_schema,
};
use crate::meta::{END_RECORD, META_RECORD};
use crate::scene::{SCENE_SCHEMA_NAME, SceneUpdate, scene_update_schema};
use crate::{DemoMeta, RecordError, SceneFrame};

/// Simulated pause between two episodes in the file's timeline, so they never overlap.
pub const EPISODE_GAP_NS: u64 = 1_000_000_000;

/// Writer options; the defaults suit demo files.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteSettings {
    /// Target uncompressed chunk size in bytes. Default 1 MiB (the mcap default); smaller
    /// chunks lose less to a damaged byte and salvage more.
    pub chunk_size: u64,
    /// zstd level; 0 = zstd's default (3). Default 0.
    pub compression_level: u32,
    /// zstd chunks (default); false stores the chunks uncompressed, for damage and fuzz tests
    /// that must reach the records and the JSON inside them.
    pub compress: bool,
    /// Chunk and section CRCs (default); false writes zeros, which MCAP readers take as "not
    /// computed", again for damage and fuzz tests. herd's commands always write both.
    pub checksums: bool,
}

impl Default for WriteSettings {
    fn default() -> Self {
        WriteSettings {
            chunk_size: 1024 * 1024,
            compression_level: 0,
            compress: true,
            checksums: true,
        }
    }
}

/// What [`DemoWriter::finish`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteReport {
    /// Episodes written.
    pub episodes: u64,
    /// Steps written, over all episodes.
    pub steps: u64,
    /// Size of the finished file, bytes.
    pub bytes: u64,
}

struct Channels {
    step: u16,
    episode: u16,
    scene: Option<u16>,
}

/// Writes episodes into one MCAP demo file (see `docs/demo-format.md`).
///
/// The file is written under a temporary name in the same directory
/// (`.<name>.herd-tmp-<pid>-<random>`, see [`crate::temp`]) and renamed onto `path` by
/// [`DemoWriter::finish`]; a writer dropped without `finish` (an error, a panic) removes its
/// temporary file, and nothing ever leaves a partial file under `path`. A process killed
/// outright cannot: `create` first removes such leftovers of writers of `path` that no
/// longer run, saying so on standard error. `create` refuses a `path` that exists and is
/// not a regular file (a directory, a device node such as `/dev/null`), whose directory
/// entry the rename would replace.
/// The output depends only on the metadata, the episodes, seeds and scenes: no wall-clock
/// time goes into the file, and zstd runs single-threaded.
pub struct DemoWriter {
    path: PathBuf,
    temp_path: PathBuf,
    writer: Option<Writer<BufWriter<NamedTempFile>>>,
    meta: DemoMeta,
    channels: Channels,
    sequence: BTreeMap<u16, u32>,
    next_episode: u64,
    next_start_ns: u64,
    steps: u64,
}

impl DemoWriter {
    /// Starts a file at `path` with default [`WriteSettings`].
    pub fn create(path: &Path, meta: &DemoMeta) -> Result<Self, RecordError> {
        Self::create_with(path, meta, &WriteSettings::default())
    }

    /// Starts a file at `path`.
    pub fn create_with(
        path: &Path,
        meta: &DemoMeta,
        settings: &WriteSettings,
    ) -> Result<Self, RecordError> {
        if path.file_name().is_none() {
            return Err(RecordError::Io {
                path: path.to_path_buf(),
                action: "create",
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "path has no file name",
                ),
            });
        }
        if let Ok(existing) = std::fs::metadata(path)
            && !existing.is_file()
        {
            return Err(RecordError::Io {
                path: path.to_path_buf(),
                action: "create",
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "exists and is not a regular file; refusing to replace it",
                ),
            });
        }
        crate::temp::remove_stale_and_say(path);
        let file = crate::temp::create_beside(path).map_err(|source| RecordError::Io {
            path: crate::temp::pattern(path),
            action: "create",
            source,
        })?;
        let temp_path = file.path().to_path_buf();
        let mcap_error = |e: mcap::McapError| RecordError::McapWrite {
            path: path.to_path_buf(),
            detail: e.to_string(),
        };
        let mut writer = WriteOptions::new()
            .compression(settings.compress.then_some(Compression::Zstd))
            .calculate_chunk_crcs(settings.checksums)
            .calculate_data_section_crc(settings.checksums)
            .calculate_summary_section_crc(settings.checksums)
            .compression_level(settings.compression_level)
            // Single-threaded zstd: deterministic bytes and no extra threads on a 2-core box.
            .compression_threads(0)
            .chunk_size(Some(settings.chunk_size))
            .profile("")
            .library(concat!("herd-record/", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_error)?;
        writer
            .write_metadata(&Metadata {
                name: META_RECORD.to_string(),
                metadata: meta.to_map(),
            })
            .map_err(mcap_error)?;
        let no_metadata = BTreeMap::new();
        let step_schema_id = writer
            .add_schema(
                STEP_SCHEMA_NAME,
                "jsonschema",
                step_schema().to_string().as_bytes(),
            )
            .map_err(mcap_error)?;
        let episode_schema_id = writer
            .add_schema(
                EPISODE_SCHEMA_NAME,
                "jsonschema",
                episode_schema().to_string().as_bytes(),
            )
            .map_err(mcap_error)?;
        let step = writer
            .add_channel_with_id(
                STEP_CHANNEL_ID,
                step_schema_id,
                STEP_TOPIC,
                "json",
                &no_metadata,
            )
            .map_err(mcap_error)?;
        let episode = writer
            .add_channel_with_id(
                EPISODE_CHANNEL_ID,
                episode_schema_id,
                EPISODE_TOPIC,
                "json",
                &no_metadata,
            )
            .map_err(mcap_error)?;
        Ok(DemoWriter {
            path: path.to_path_buf(),
            temp_path,
            writer: Some(writer),
            meta: meta.clone(),
            channels: Channels {
                step,
                episode,
                scene: None,
            },
            sequence: BTreeMap::new(),
            next_episode: 0,
            next_start_ns: 0,
            steps: 0,
        })
    }

    /// The final path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Episodes written so far.
    pub fn episodes(&self) -> u64 {
        self.next_episode
    }

    fn mcap_error(&self, e: mcap::McapError) -> RecordError {
        RecordError::McapWrite {
            path: self.path.clone(),
            detail: e.to_string(),
        }
    }

    fn write_message(
        &mut self,
        channel: u16,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let sequence = self.sequence.entry(channel).or_insert(0);
        let header = MessageHeader {
            channel_id: channel,
            sequence: *sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        *sequence += 1;
        let writer = self
            .writer
            .as_mut()
            .expect("writer is present until finish");
        writer
            .write_to_known_channel(&header, data)
            .map_err(|e| RecordError::McapWrite {
                path: self.path.clone(),
                detail: e.to_string(),
            })
    }

    fn invalid(&self, detail: String) -> RecordError {
        RecordError::InvalidEpisode {
            path: self.path.clone(),
            episode: self.next_episode,
            detail,
        }
    }

    /// Appends one episode; `seed` is the seed its environment was reset with, `scenes` (if
    /// given) one [`SceneFrame`] per state, `T + 1` in all.
    pub fn write_episode(
        &mut self,
        episode: &Episode,
        seed: Option<u64>,
        scenes: Option<&[SceneFrame]>,
    ) -> Result<(), RecordError> {
        episode
            .validate()
            .map_err(|e| self.invalid(e.to_string()))?;
        for (what, expected, found) in [
            (
                "observation_dim",
                self.meta.observation_dim,
                episode.observation_dim,
            ),
            ("goal_dim", self.meta.goal_dim, episode.goal_dim),
            ("action_dim", self.meta.action_dim, episode.action_dim),
        ] {
            if expected != found {
                return Err(self.invalid(format!(
                    "{what}: expected {expected} (file metadata), found {found}"
                )));
            }
        }
        let length = episode.len();
        if let Some(frames) = scenes {
            if frames.len() != length + 1 {
                return Err(RecordError::SceneCount {
                    path: self.path.clone(),
                    episode: self.next_episode,
                    expected: length + 1,
                    found: frames.len(),
                });
            }
            if self.channels.scene.is_none() {
                let writer = self
                    .writer
                    .as_mut()
                    .expect("writer is present until finish");
                let schema = writer
                    .add_schema(
                        SCENE_SCHEMA_NAME,
                        "jsonschema",
                        scene_update_schema().to_string().as_bytes(),
                    )
                    .map_err(|e| RecordError::McapWrite {
                        path: self.path.clone(),
                        detail: e.to_string(),
                    })?;
                let channel = writer
                    .add_channel_with_id(
                        SCENE_CHANNEL_ID,
                        schema,
                        SCENE_TOPIC,
                        "json",
                        &BTreeMap::new(),
                    )
                    .map_err(|e| RecordError::McapWrite {
                        path: self.path.clone(),
                        detail: e.to_string(),
                    })?;
                self.channels.scene = Some(channel);
            }
        }
        let index = self.next_episode;
        let start = self.next_start_ns;
        let dt = self.meta.step_duration_ns;
        let last_goal = episode.desired_goal(length - 1).to_vec();
        for t in 0..=length {
            let time = start + t as u64 * dt;
            if let (Some(frames), Some(channel)) = (scenes, self.channels.scene) {
                let update = SceneUpdate::from_frame(&frames[t], time, t == 0);
                let data = serde_json::to_vec(&update).expect("scene updates serialise");
                self.write_message(channel, time, &data)?;
            }
            let is_step = t < length;
            let message = StepMessage {
                episode: index,
                step: t as u64,
                final_state: !is_step,
                observation: episode.observation(t).to_vec(),
                achieved_goal: episode.achieved_goal(t).to_vec(),
                desired_goal: if is_step {
                    episode.desired_goal(t).to_vec()
                } else {
                    last_goal.clone()
                },
                action: is_step.then(|| episode.action(t).to_vec()),
                reward: is_step.then(|| episode.rewards[t]),
                is_success: is_step.then(|| episode.is_success[t]),
                terminated: is_step.then(|| episode.terminated[t]),
                truncated: is_step.then(|| t + 1 == length && episode.truncated),
            };
            let data = serde_json::to_vec(&message).expect("step messages serialise");
            self.write_message(self.channels.step, time, &data)?;
        }
        let end = start + length as u64 * dt;
        let summary = EpisodeMessage {
            episode: index,
            length: length as u64,
            episode_return: episode.episode_return(),
            success: episode.success(),
            seed,
            truncated: episode.truncated,
        };
        let data = serde_json::to_vec(&summary).expect("episode summaries serialise");
        self.write_message(self.channels.episode, end, &data)?;
        self.next_episode += 1;
        self.next_start_ns = end + EPISODE_GAP_NS;
        self.steps += length as u64;
        Ok(())
    }

    /// Writes the totals, the summary section and the footer, syncs the file and renames it
    /// onto its final path.
    pub fn finish(mut self) -> Result<WriteReport, RecordError> {
        let writer = self.writer.take().expect("writer is present until finish");
        self.finish_inner(writer)
    }

    fn finish_inner(
        &self,
        mut writer: Writer<BufWriter<NamedTempFile>>,
    ) -> Result<WriteReport, RecordError> {
        let mut end = BTreeMap::new();
        end.insert("episodes".to_string(), self.next_episode.to_string());
        end.insert("steps".to_string(), self.steps.to_string());
        writer
            .write_metadata(&Metadata {
                name: END_RECORD.to_string(),
                metadata: end,
            })
            .map_err(|e| self.mcap_error(e))?;
        writer.finish().map_err(|e| self.mcap_error(e))?;
        let buffered = writer.into_inner();
        let file = buffered.into_inner().map_err(|e| RecordError::Io {
            path: self.temp_path.clone(),
            action: "flush",
            source: e.into_error(),
        })?;
        file.as_file()
            .sync_all()
            .map_err(|source| RecordError::Io {
                path: self.temp_path.clone(),
                action: "sync",
                source,
            })?;
        let bytes = file
            .as_file()
            .metadata()
            .map_err(|source| RecordError::Io {
                path: self.temp_path.clone(),
                action: "stat",
                source,
            })?
            .len();
        // On failure the returned temporary file is dropped, which removes it.
        file.persist(&self.path).map_err(|e| RecordError::Io {
            path: self.path.clone(),
            action: "rename temporary file onto",
            source: e.error,
        })?;
        Ok(WriteReport {
            episodes: self.next_episode,
            steps: self.steps,
            bytes,
        })
    }
}

impl Drop for DemoWriter {
    fn drop(&mut self) {
        // Not finished: dropping the stream drops its temporary file, which removes it.
        drop(self.writer.take());
    }
}
