//! Reading a demo file: validation against the environment, strict or salvage reads.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use herd_core::{EnvSpec, Episode};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{MAGIC, parse_record};

use crate::messages::{
    EPISODE_CHANNEL_ID, EPISODE_TOPIC, EpisodeMessage, SCENE_CHANNEL_ID, SCENE_TOPIC,
    STEP_CHANNEL_ID, STEP_TOPIC, StepMessage,
};
use crate::meta::{END_RECORD, META_RECORD};
use crate::scene::SceneUpdate;
use crate::{DemoMeta, EpisodeKind, RecordError, SceneFrame, SkipReason};

/// What the environment expects of a file; `None` fields are not checked.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Expect {
    /// The task the file must have been recorded on; `None` accepts any.
    pub task: Option<String>,
    /// The action mode the file must use; `None` accepts any.
    pub action_mode: Option<String>,
    /// The observation length the file must have; `None` accepts any.
    pub observation_dim: Option<usize>,
    /// The goal length the file must have; `None` accepts any.
    pub goal_dim: Option<usize>,
    /// The action length the file must have; `None` accepts any.
    pub action_dim: Option<usize>,
}

impl Expect {
    /// Everything an environment's spec fixes: task name and the three dimensions, plus the
    /// action mode it runs in.
    pub fn from_spec(spec: &EnvSpec, action_mode: &str) -> Self {
        Expect {
            task: Some(spec.name.clone()),
            action_mode: Some(action_mode.to_string()),
            observation_dim: Some(spec.observation_dim),
            goal_dim: Some(spec.goal_dim),
            action_dim: Some(spec.action.slice_len()),
        }
    }

    fn check(&self, path: &Path, meta: &DemoMeta) -> Result<(), RecordError> {
        let mismatch =
            |field: &'static str, expected: String, found: String| RecordError::Mismatch {
                path: path.to_path_buf(),
                field,
                expected,
                found,
            };
        if let Some(task) = &self.task
            && *task != meta.task
        {
            return Err(mismatch("task", task.clone(), meta.task.clone()));
        }
        if let Some(mode) = &self.action_mode
            && *mode != meta.action_mode
        {
            return Err(mismatch(
                "action_mode",
                mode.clone(),
                meta.action_mode.clone(),
            ));
        }
        for (field, expected, found) in [
            (
                "observation_dim",
                self.observation_dim,
                meta.observation_dim,
            ),
            ("goal_dim", self.goal_dim, meta.goal_dim),
            ("action_dim", self.action_dim, meta.action_dim),
        ] {
            if let Some(expected) = expected
                && expected != found
            {
                return Err(mismatch(field, expected.to_string(), found.to_string()));
            }
        }
        Ok(())
    }
}

/// How to treat damage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReadMode {
    /// Any damage (truncation, bad CRC, missing step) is an error.
    #[default]
    Strict,
    /// Return the intact episodes and list what was skipped in [`DemoFile::skipped`].
    Salvage,
}

/// The content of a demo file.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoFile {
    /// The file's metadata record.
    pub meta: DemoMeta,
    /// The intact episodes in file order; `is_demo` is true for a demo file.
    pub episodes: Vec<Episode>,
    /// Index of each returned episode in the file (0, 1, 2, ... unless some were skipped).
    pub episode_indices: Vec<u64>,
    /// Reset seed of each returned episode, if recorded.
    pub seeds: Vec<Option<u64>>,
    /// Scene frames of each returned episode (`T + 1` of them), if the file has a scene channel
    /// and all of the episode's frames are intact.
    pub scenes: Vec<Option<Vec<SceneFrame>>>,
    /// What a salvage read left out; always empty after a strict read.
    pub skipped: Vec<SkipReason>,
}

struct RawMessage {
    channel_id: u16,
    log_time: u64,
    data: Vec<u8>,
}

#[derive(Default)]
struct Scan {
    meta: Option<BTreeMap<String, String>>,
    end: Option<BTreeMap<String, String>>,
    channels: BTreeMap<u16, String>,
    messages: Vec<RawMessage>,
    skipped: Vec<SkipReason>,
}

/// Channel ids the writer assigns; used only when every channel record was lost.
const DEFAULT_CHANNELS: [(u16, &str); 3] = [
    (STEP_CHANNEL_ID, STEP_TOPIC),
    (EPISODE_CHANNEL_ID, EPISODE_TOPIC),
    (SCENE_CHANNEL_ID, SCENE_TOPIC),
];

fn ns_to_s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// How many bytes of records a file may hold per byte of its size, counting the uncompressed
/// content of its chunks: a chunk whose header claims more than what is left of this budget
/// is refused before anything is decompressed. herd's own files inflate about 5× (JSON numbers
/// in zstd, measured on arm demo files with scenes); the margin admits far more repetitive
/// recordings while a compression bomb stays a clear error, so a reader never holds more than
/// a fixed multiple of the file's size.
pub const MAX_INFLATION: usize = 64;

/// A lower bound on the bytes one episode takes in the uncompressed records: three messages
/// (at least one step, the final state, the summary), each with a 31-byte MCAP message record
/// header (opcode, length, channel, sequence, two times) and a JSON body of at least `{}`.
const MIN_EPISODE_BYTES: u64 = 3 * (31 + 2);

/// The most episodes a file of `len` bytes can hold within [`MAX_INFLATION`]; any larger
/// count or index found in it is a corrupt claim, refused before anything is sized by it.
fn max_episodes(len: usize) -> u64 {
    (len as u64).saturating_mul(MAX_INFLATION as u64 + 1) / MIN_EPISODE_BYTES
}

/// Walks every record of the file; chunks are decompressed one by one so a damaged chunk
/// loses only its own messages in salvage mode.
fn scan(path: &Path, bytes: &[u8], mode: ReadMode) -> Result<Scan, RecordError> {
    let strict = mode == ReadMode::Strict;
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(RecordError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut out = Scan::default();
    let has_end_magic = bytes.len() >= 2 * MAGIC.len() && bytes.ends_with(MAGIC);
    if !has_end_magic {
        let detail = format!(
            "{} bytes without the MCAP footer and end magic",
            bytes.len()
        );
        if strict {
            return Err(RecordError::Truncated {
                path: path.to_path_buf(),
                detail,
            });
        }
        out.skipped.push(SkipReason::Truncated { detail });
    }
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_skip_end_magic(!has_end_magic)
            .with_validate_data_section_crc(strict)
            .with_validate_summary_section_crc(strict)
            .with_record_length_limit(bytes.len()),
    );
    let mut remaining = bytes;
    let mut chunk_ordinal = 0usize;
    // What the chunks may still inflate to: a corrupt or hostile header must not make us
    // allocate by its claim.
    let mut budget = bytes.len().saturating_mul(MAX_INFLATION);
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(event) => event,
            Err(e) => {
                let truncated = matches!(e, mcap::McapError::UnexpectedEof);
                let detail = e.to_string();
                if strict {
                    return Err(if truncated {
                        RecordError::Truncated {
                            path: path.to_path_buf(),
                            detail,
                        }
                    } else {
                        RecordError::Corrupt {
                            path: path.to_path_buf(),
                            detail,
                        }
                    });
                }
                if !truncated || has_end_magic {
                    out.skipped.push(SkipReason::Unreadable { detail });
                }
                break;
            }
        };
        let (opcode, data) = match event {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(remaining.len());
                reader.insert(n).copy_from_slice(&remaining[..n]);
                reader.notify_read(n);
                remaining = &remaining[n..];
                continue;
            }
            LinearReadEvent::Record { opcode, data } => (opcode, data),
        };
        if !USED_OPCODES.contains(&opcode) {
            // Summary, index, schema and other records: herd reads nothing from them (the
            // linear reader has checked the section CRCs), so they are not decoded.
            continue;
        }
        let body = data.to_vec();
        let record = match check_lengths(opcode, &body)
            .and_then(|()| parse_record(opcode, &body).map_err(|e| e.to_string()))
        {
            Ok(record) => record,
            Err(e) => {
                if strict {
                    return Err(RecordError::Corrupt {
                        path: path.to_path_buf(),
                        detail: format!("record with opcode {opcode:#04x}: {e}"),
                    });
                }
                out.skipped.push(SkipReason::Unreadable {
                    detail: format!("record with opcode {opcode:#04x}: {e}"),
                });
                continue;
            }
        };
        match record {
            Record::Chunk { header, data } => {
                let ordinal = chunk_ordinal;
                chunk_ordinal += 1;
                let (start_s, end_s) = (
                    ns_to_s(header.message_start_time),
                    ns_to_s(header.message_end_time),
                );
                let claimed = usize::try_from(header.uncompressed_size).unwrap_or(usize::MAX);
                let plain = if header.compression.is_empty() {
                    check_plain_chunk(&data)
                } else {
                    Ok(())
                };
                let result = if let Err(detail) = plain {
                    Err(detail)
                } else if claimed > budget {
                    Err(format!(
                        "the chunk claims {} bytes uncompressed, more than the {budget} bytes left \
                         of the reader's limit ({MAX_INFLATION} x the file's {} bytes)",
                        header.uncompressed_size,
                        bytes.len()
                    ))
                } else {
                    budget -= claimed;
                    read_chunk(&body, claimed.max(body.len()))
                };
                match result {
                    Ok((channels, messages)) => {
                        out.channels.extend(channels);
                        out.messages.extend(messages);
                    }
                    Err(detail) => {
                        if strict {
                            return Err(RecordError::CorruptChunk {
                                path: path.to_path_buf(),
                                chunk: ordinal,
                                start_s,
                                end_s,
                                detail,
                            });
                        }
                        out.skipped.push(SkipReason::DamagedChunk {
                            chunk: ordinal,
                            start_s,
                            end_s,
                            detail,
                        });
                    }
                }
            }
            Record::Channel(channel) => {
                out.channels.insert(channel.id, channel.topic);
            }
            Record::Message { header, data } => out.messages.push(RawMessage {
                channel_id: header.channel_id,
                log_time: header.log_time,
                data: data.into_owned(),
            }),
            Record::Metadata(metadata) => match metadata.name.as_str() {
                META_RECORD => out.meta = Some(metadata.metadata.clone()),
                END_RECORD => out.end = Some(metadata.metadata.clone()),
                _ => {}
            },
            _ => {}
        }
    }
    Ok(out)
}

/// The MCAP records herd decodes; every other record is skipped unread.
const USED_OPCODES: [u8; 4] = [
    mcap::records::op::CHUNK,
    mcap::records::op::CHANNEL,
    mcap::records::op::MESSAGE,
    mcap::records::op::METADATA,
];

/// Walks the length-prefixed fields of a record body.
struct Fields<'a> {
    rest: &'a [u8],
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        match usize::try_from(n) {
            Ok(n) if n <= self.rest.len() => {
                let (head, tail) = self.rest.split_at(n);
                self.rest = tail;
                Ok(head)
            }
            _ => Err(format!(
                "{what} claims {n} bytes, {} are left in the record",
                self.rest.len()
            )),
        }
    }
    fn u32(&mut self, what: &str) -> Result<u64, String> {
        let bytes = self.take(4, what)?;
        Ok(u32::from_le_bytes(bytes.try_into().expect("4 bytes")) as u64)
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let bytes = self.take(8, what)?;
        Ok(u64::from_le_bytes(bytes.try_into().expect("8 bytes")))
    }
    fn string(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        self.take(n, what).map(|_| ())
    }
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        let mut entries = Fields {
            rest: self.take(n, what)?,
        };
        while !entries.rest.is_empty() {
            entries.string(what)?;
            entries.string(what)?;
        }
        Ok(())
    }
}

/// Checks every length prefix of a record herd decodes against the bytes the record really
/// has, before the mcap parser sizes anything by them: its string and map decoding reserves
/// the claimed length first, so a corrupt prefix in a record of a hundred bytes could make it
/// allocate gigabytes. Field layouts from the MCAP specification (<https://mcap.dev/spec>,
/// records Channel, Message, Chunk and Metadata).
fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut fields = Fields { rest: body };
    match opcode {
        mcap::records::op::CHANNEL => {
            fields.take(4, "channel id and schema id")?;
            fields.string("channel topic")?;
            fields.string("channel message encoding")?;
            fields.string_map("channel metadata")?;
        }
        mcap::records::op::MESSAGE => {
            fields.take(22, "message header")?;
        }
        mcap::records::op::CHUNK => {
            fields.take(28, "chunk header")?;
            fields.string("chunk compression")?;
            let n = fields.u64("chunk records")?;
            fields.take(n, "chunk records")?;
        }
        mcap::records::op::METADATA => {
            fields.string("metadata name")?;
            fields.string_map("metadata map")?;
        }
        _ => {}
    }
    Ok(())
}

/// Checks that the records of an uncompressed chunk tile it exactly (opcode, u64 length,
/// body; MCAP specification, "Chunk"): mcap 0.26's reader subtracts a record's claimed length
/// from what is left of an uncompressed chunk without checking it (an overflow panic in a
/// debug build, garbage in a release build), found by the fuzz test.
fn check_plain_chunk(records: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    while at < records.len() {
        let left = records.len() - at;
        if left < 9 {
            return Err(format!(
                "{left} bytes at the end of the uncompressed chunk are too few for a record"
            ));
        }
        let len = u64::from_le_bytes(records[at + 1..at + 9].try_into().expect("8 bytes"));
        let room = (left - 9) as u64;
        if len > room {
            return Err(format!(
                "a record inside the uncompressed chunk claims {len} bytes, {room} are left in the chunk"
            ));
        }
        at += 9 + len as usize;
    }
    Ok(())
}

/// Decompresses one chunk (the body of a chunk record) with its CRC checked before any record
/// inside is parsed, and returns its channel records and messages.
#[allow(clippy::type_complexity)]
fn read_chunk(body: &[u8], limit: usize) -> Result<(Vec<(u16, String)>, Vec<RawMessage>), String> {
    let mut record = Vec::with_capacity(9 + body.len());
    record.push(mcap::records::op::CHUNK);
    record.extend_from_slice(&(body.len() as u64).to_le_bytes());
    record.extend_from_slice(body);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut remaining = record.as_slice();
    let mut channels = Vec::new();
    let mut messages = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(remaining.len());
                reader.insert(n).copy_from_slice(&remaining[..n]);
                reader.notify_read(n);
                remaining = &remaining[n..];
            }
            LinearReadEvent::Record { opcode, data } if !USED_OPCODES.contains(&opcode) => {
                let _ = data;
            }
            LinearReadEvent::Record { opcode, data } => match check_lengths(opcode, data)
                .and_then(|()| parse_record(opcode, data).map_err(|e| e.to_string()))?
            {
                Record::Channel(channel) => channels.push((channel.id, channel.topic)),
                Record::Message { header, data } => messages.push(RawMessage {
                    channel_id: header.channel_id,
                    log_time: header.log_time,
                    data: data.into_owned(),
                }),
                _ => {}
            },
        }
    }
    Ok((channels, messages))
}

#[derive(Default)]
struct Parts {
    steps: BTreeMap<u64, StepMessage>,
    final_state: Option<StepMessage>,
    summary: Option<EpisodeMessage>,
    start_ns: Option<u64>,
    problem: Option<String>,
}

/// Reads a demo file, checks it against `expect` and assembles its episodes.
///
/// Strict mode fails on the first problem; salvage mode returns every intact episode and
/// lists the rest in [`DemoFile::skipped`]. A mismatch with `expect` or an unreadable
/// `herd.demo` metadata record is an error in both modes.
pub fn read_demo_file(
    path: &Path,
    expect: &Expect,
    mode: ReadMode,
) -> Result<DemoFile, RecordError> {
    let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        action: "read",
        source,
    })?;
    read_demo_bytes(path, &bytes, expect, mode)
}

/// [`read_demo_file`] on bytes already in memory; `path` only names them in errors.
pub fn read_demo_bytes(
    path: &Path,
    bytes: &[u8],
    expect: &Expect,
    mode: ReadMode,
) -> Result<DemoFile, RecordError> {
    let strict = mode == ReadMode::Strict;
    let path_buf: PathBuf = path.to_path_buf();
    let scan = scan(path, bytes, mode)?;
    let meta_map = scan
        .meta
        .as_ref()
        .ok_or_else(|| RecordError::MissingMetadata {
            path: path_buf.clone(),
        })?;
    let meta = DemoMeta::from_map(path, meta_map)?;
    expect.check(path, &meta)?;
    let mut skipped = scan.skipped;

    let mut channels = scan.channels;
    for (id, topic) in DEFAULT_CHANNELS {
        channels.entry(id).or_insert_with(|| topic.to_string());
    }

    let max_episodes = max_episodes(bytes.len());
    let mut parts: BTreeMap<u64, Parts> = BTreeMap::new();
    let mut scene_messages: Vec<(u64, Vec<u8>)> = Vec::new();
    let bad_message =
        |channel: &'static str, episode: Option<u64>, step: Option<u64>, detail: String| {
            RecordError::BadMessage {
                path: path_buf.clone(),
                channel,
                episode,
                step,
                detail,
            }
        };
    for message in scan.messages {
        let Some(topic) = channels.get(&message.channel_id) else {
            if strict {
                return Err(bad_message(
                    "unknown",
                    None,
                    None,
                    format!("unknown channel id {}", message.channel_id),
                ));
            }
            continue;
        };
        match topic.as_str() {
            STEP_TOPIC => {
                let step: StepMessage = match serde_json::from_slice(&message.data) {
                    Ok(step) => step,
                    Err(e) => {
                        if strict {
                            return Err(bad_message(STEP_TOPIC, None, None, e.to_string()));
                        }
                        skipped.push(SkipReason::Unreadable {
                            detail: format!(
                                "{STEP_TOPIC} message at {:.3} s: {e}",
                                ns_to_s(message.log_time)
                            ),
                        });
                        continue;
                    }
                };
                if let Err(detail) = plausible(step.episode, Some(step.step), max_episodes) {
                    if strict {
                        return Err(bad_message(
                            STEP_TOPIC,
                            Some(step.episode),
                            Some(step.step),
                            detail,
                        ));
                    }
                    skipped.push(SkipReason::Unreadable {
                        detail: format!(
                            "{STEP_TOPIC} message at {:.3} s: {detail}",
                            ns_to_s(message.log_time)
                        ),
                    });
                    continue;
                }
                let entry = parts.entry(step.episode).or_default();
                if step.step == 0 && !step.final_state {
                    entry.start_ns = Some(message.log_time);
                }
                if step.final_state {
                    if entry.final_state.is_some() {
                        entry.problem = Some("final state written twice".into());
                    }
                    entry.final_state = Some(step);
                } else if entry.steps.insert(step.step, step).is_some() {
                    entry.problem = Some("a step was written twice".into());
                }
            }
            EPISODE_TOPIC => {
                let summary: EpisodeMessage = match serde_json::from_slice(&message.data) {
                    Ok(summary) => summary,
                    Err(e) => {
                        if strict {
                            return Err(bad_message(EPISODE_TOPIC, None, None, e.to_string()));
                        }
                        skipped.push(SkipReason::Unreadable {
                            detail: format!(
                                "{EPISODE_TOPIC} message at {:.3} s: {e}",
                                ns_to_s(message.log_time)
                            ),
                        });
                        continue;
                    }
                };
                if let Err(detail) = plausible(summary.episode, Some(summary.length), max_episodes)
                {
                    if strict {
                        return Err(bad_message(
                            EPISODE_TOPIC,
                            Some(summary.episode),
                            None,
                            detail,
                        ));
                    }
                    skipped.push(SkipReason::Unreadable {
                        detail: format!(
                            "{EPISODE_TOPIC} message at {:.3} s: {detail}",
                            ns_to_s(message.log_time)
                        ),
                    });
                    continue;
                }
                let entry = parts.entry(summary.episode).or_default();
                if entry.summary.is_some() {
                    entry.problem = Some("episode summary written twice".into());
                }
                entry.summary = Some(summary);
            }
            SCENE_TOPIC => scene_messages.push((message.log_time, message.data)),
            _ => {}
        }
    }

    // Every index below the recorded total must be present.
    let total = match scan.end.as_ref().and_then(|end| end.get("episodes")) {
        Some(text) => {
            let bad_total = |detail: String| RecordError::BadMetadata {
                path: path_buf.clone(),
                key: format!("{END_RECORD}.episodes"),
                detail,
            };
            let total = text
                .parse::<u64>()
                .map_err(|e| bad_total(format!("`{text}`: {e}")))?;
            if total > max_episodes {
                let detail = format!(
                    "{total} episodes claimed, more than a file of {} bytes can hold (at most {max_episodes})",
                    bytes.len()
                );
                if strict {
                    return Err(bad_total(detail));
                }
                skipped.push(SkipReason::Unreadable {
                    detail: format!("{END_RECORD}.episodes: {detail}; ignored"),
                });
                None
            } else {
                Some(total)
            }
        }
        None => None,
    };
    let expected_count =
        total.unwrap_or_else(|| parts.keys().next_back().map_or(0, |last| last + 1));
    if let Some(total) = total
        && let Some((&index, _)) = parts.range(total..).next()
    {
        let detail = format!("episode index {index} beyond the recorded total of {total}");
        if strict {
            return Err(RecordError::Corrupt {
                path: path_buf,
                detail,
            });
        }
        skipped.push(SkipReason::Unreadable { detail });
    }

    let dt = meta.step_duration_ns;
    let mut file = DemoFile {
        meta,
        episodes: Vec::new(),
        episode_indices: Vec::new(),
        seeds: Vec::new(),
        scenes: Vec::new(),
        skipped: Vec::new(),
    };
    let mut windows = Vec::new(); // (start, length, position in file.episodes)
    // Indices below the expected count of which no message is left are listed as runs, so
    // nothing here is sized by a claimed count.
    let mut next = 0u64;
    let missing = |from: u64, to: u64, skipped: &mut Vec<SkipReason>| {
        if from >= to {
            return Ok(());
        }
        if strict {
            return Err(RecordError::IncompleteEpisode {
                path: path_buf.clone(),
                episode: from,
                detail: "no message of it is in the file".into(),
            });
        }
        skipped.push(SkipReason::MissingEpisodes {
            first: from,
            count: to - from,
        });
        Ok(())
    };
    for (index, part) in parts {
        missing(next, index.min(expected_count), &mut skipped)?;
        next = index + 1;
        match assemble(&file.meta, index, part) {
            Ok((episode, seed, start)) => {
                windows.push((start, episode.len() as u64, file.episodes.len()));
                file.episodes.push(episode);
                file.episode_indices.push(index);
                file.seeds.push(seed);
            }
            Err(detail) => {
                if strict {
                    return Err(RecordError::IncompleteEpisode {
                        path: path_buf,
                        episode: index,
                        detail,
                    });
                }
                skipped.push(SkipReason::Episode {
                    episode: index,
                    detail,
                });
            }
        }
    }

    missing(next, expected_count, &mut skipped)?;

    // Scenes: frame t of an episode sits at its start + t * dt.
    windows.sort_unstable();
    let mut frames: Vec<BTreeMap<u64, SceneFrame>> = vec![BTreeMap::new(); file.episodes.len()];
    for (time, data) in scene_messages {
        let update: SceneUpdate = match serde_json::from_slice(&data) {
            Ok(update) => update,
            Err(e) => {
                if strict {
                    return Err(bad_message(SCENE_TOPIC, None, None, e.to_string()));
                }
                continue;
            }
        };
        // The last window starting at or before `time` (windows sorted by start below).
        let after = windows.partition_point(|&(start, _, _)| start <= time);
        let window = after
            .checked_sub(1)
            .map(|i| windows[i])
            .filter(|&(start, length, _)| time - start <= length.saturating_mul(dt));
        if let Some((start, _, position)) = window
            && dt > 0
            && (time - start) % dt == 0
        {
            frames[position].insert((time - start) / dt, update.to_frame());
        }
    }
    for (position, episode_frames) in frames.into_iter().enumerate() {
        let states = file.episodes[position].len() as u64 + 1;
        let complete =
            episode_frames.len() as u64 == states && episode_frames.keys().copied().eq(0..states);
        if episode_frames.is_empty() {
            file.scenes.push(None);
        } else if complete {
            file.scenes
                .push(Some(episode_frames.into_values().collect()));
        } else {
            let index = file.episode_indices[position];
            let detail = format!("{} of {states} scene frames present", episode_frames.len());
            if strict {
                return Err(RecordError::IncompleteEpisode {
                    path: path_buf,
                    episode: index,
                    detail,
                });
            }
            skipped.push(SkipReason::Episode {
                episode: index,
                detail: format!("scene dropped ({detail}); steps kept"),
            });
            file.scenes.push(None);
        }
    }
    file.skipped = skipped;
    Ok(file)
}

/// Refuses an episode index (and a step index or length) that no file of this size can
/// reach, before any bookkeeping is sized by it.
fn plausible(episode: u64, step: Option<u64>, max_episodes: u64) -> Result<(), String> {
    if episode >= max_episodes {
        return Err(format!(
            "episode index {episode} is beyond the {max_episodes} episodes the file's size allows"
        ));
    }
    // A step takes at least one message of MIN_EPISODE_BYTES / 3 bytes.
    let max_steps = max_episodes.saturating_mul(3);
    if let Some(step) = step
        && step > max_steps
    {
        return Err(format!(
            "step index or length {step} is beyond the {max_steps} steps the file's size allows"
        ));
    }
    Ok(())
}

/// Builds one episode from its messages, or says what is missing.
fn assemble(
    meta: &DemoMeta,
    index: u64,
    part: Parts,
) -> Result<(Episode, Option<u64>, u64), String> {
    if let Some(problem) = part.problem {
        return Err(problem);
    }
    let summary = part.summary.ok_or("episode summary missing")?;
    let length = summary.length;
    if length == 0 {
        return Err("episode summary says 0 steps".into());
    }
    let present = part.steps.len() as u64;
    if present != length || part.steps.keys().copied().ne(0..length) {
        let missing: Vec<u64> = (0..length)
            .filter(|t| !part.steps.contains_key(t))
            .take(5)
            .collect();
        return Err(format!(
            "{present} of {length} steps present (first missing: {missing:?})"
        ));
    }
    let final_state = part.final_state.ok_or("final state (step = T) missing")?;
    if final_state.step != length {
        return Err(format!(
            "final state has step {}, expected {length}",
            final_state.step
        ));
    }
    let mut episode = Episode {
        observation_dim: meta.observation_dim,
        goal_dim: meta.goal_dim,
        action_dim: meta.action_dim,
        is_demo: meta.kind == EpisodeKind::Demo,
        ..Default::default()
    };
    let check = |t: u64, what: &str, expected: usize, found: usize| {
        if expected == found {
            Ok(())
        } else {
            Err(format!(
                "step {t}: {what} has length {found}, expected {expected}"
            ))
        }
    };
    // JSON has no NaN, but a number beyond f32's range decodes as infinite.
    let finite =
        |t: u64, what: &str, values: &[f32]| match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(format!(
                "step {t}: {what}[{i}] is not finite ({})",
                values[i]
            )),
        };
    for (t, step) in &part.steps {
        check(
            *t,
            "observation",
            meta.observation_dim,
            step.observation.len(),
        )?;
        check(*t, "achieved_goal", meta.goal_dim, step.achieved_goal.len())?;
        check(*t, "desired_goal", meta.goal_dim, step.desired_goal.len())?;
        let action = step
            .action
            .as_ref()
            .ok_or(format!("step {t}: action missing"))?;
        check(*t, "action", meta.action_dim, action.len())?;
        finite(*t, "observation", &step.observation)?;
        finite(*t, "achieved_goal", &step.achieved_goal)?;
        finite(*t, "desired_goal", &step.desired_goal)?;
        finite(*t, "action", action)?;
        if let Some(reward) = step.reward {
            finite(*t, "reward", &[reward])?;
        }
        episode.observations.extend_from_slice(&step.observation);
        episode
            .achieved_goals
            .extend_from_slice(&step.achieved_goal);
        episode.desired_goals.extend_from_slice(&step.desired_goal);
        episode.actions.extend_from_slice(action);
        episode
            .rewards
            .push(step.reward.ok_or(format!("step {t}: reward missing"))?);
        episode.is_success.push(
            step.is_success
                .ok_or(format!("step {t}: is_success missing"))?,
        );
        episode.terminated.push(
            step.terminated
                .ok_or(format!("step {t}: terminated missing"))?,
        );
        episode.truncated = step
            .truncated
            .ok_or(format!("step {t}: truncated missing"))?;
    }
    check(
        length,
        "observation",
        meta.observation_dim,
        final_state.observation.len(),
    )?;
    check(
        length,
        "achieved_goal",
        meta.goal_dim,
        final_state.achieved_goal.len(),
    )?;
    finite(length, "observation", &final_state.observation)?;
    finite(length, "achieved_goal", &final_state.achieved_goal)?;
    episode
        .observations
        .extend_from_slice(&final_state.observation);
    episode
        .achieved_goals
        .extend_from_slice(&final_state.achieved_goal);
    if episode.truncated != summary.truncated {
        return Err("truncated flag of the last step disagrees with the episode summary".into());
    }
    episode.validate().map_err(|e| e.to_string())?;
    let start = part.start_ns.ok_or("step 0 missing")?;
    let _ = index;
    Ok((episode, summary.seed, start))
}
