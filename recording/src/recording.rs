//! `run.mcap`: a run's records as an MCAP file (chunked, zstd-compressed), in
//! the encodings the field's viewers read. Written on the thread that writes
//! the telemetry, from the same records ([`Tick`]s), never on the loop.
//!
//! The channels and what each carries: [`crate::channels`].
//!
//! Attachments, at the end: the arm and world files, the latency histograms
//! (`*.hgrm`, `*.hlog`) and `summary.json` of the run folder.
use crate::channels::{channel_specs, MessageSink, TickEncoder, Topic};
use crate::ros2;
use crate::setup_files;
use crate::telemetry_file::Tick;
use inchworm_kinematics::{ArmModel, World};
use mcap::records::MessageHeader;
use serde::Serialize;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The recording's name in a run folder.
pub const RECORDING_FILE: &str = "run.mcap";

pub use crate::channels::{STATUS_FIELDS, TF_PERIOD_NS, TOPICS};

#[derive(Debug, Error)]
pub enum RecordingError {
    #[error("cannot create {path}: {source}")]
    Create {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error(transparent)]
    Encode(#[from] ros2::EncodeError),
    #[error("cannot read {path} to attach it: {source}")]
    Attach {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot rename the finished {from} to {to}: {source}")]
    Rename {
        from: PathBuf,
        to: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Where a recording is written until it is finished: `run.mcap.part` beside
/// `run.mcap`, renamed into place by `finish`, so that `run.mcap` is whole or
/// absent at every moment.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    path.with_file_name(name)
}

/// How a tick's CLOCK_MONOTONIC stamp becomes a log time (ns since the epoch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    offset_ns: i128,
}

impl Clock {
    /// For a recording made while the run goes: the offset between the
    /// system clock and CLOCK_MONOTONIC now.
    pub fn live() -> Clock {
        let monotonic = inchworm_protocol::monotonic_ns() as i128;
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as i128)
            .unwrap_or(0);
        Clock {
            offset_ns: now - monotonic,
        }
    }

    /// For a recording made afterwards: the tick stamped `first_wall_ns` was at
    /// `start_epoch_ns`.
    pub fn starting_at(start_epoch_ns: u64, first_wall_ns: u64) -> Clock {
        Clock {
            offset_ns: start_epoch_ns as i128 - first_wall_ns as i128,
        }
    }

    pub fn log_time(&self, wall_ns: u64) -> u64 {
        (wall_ns as i128 + self.offset_ns).clamp(0, u64::MAX as i128) as u64
    }
}

/// A goal's start or end, as the command thread learns it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoalNote {
    pub goal_id: u64,
    /// CLOCK_MONOTONIC ns when it happened.
    #[serde(skip)]
    pub wall_ns: u64,
    /// `accepted`, `succeeded`, `aborted`, `rejected`.
    pub state: String,
    /// What was asked (for example `walk wall ceiling`), or why it ended so.
    pub detail: String,
}

/// What the recording is of.
pub struct RecordingSetup<'a> {
    pub instance: &'a str,
    pub model: &'a ArmModel,
    pub world: &'a World,
    pub rate_hz: f64,
}

/// A recording being written. Every `record` after a failure is counted, not
/// written; `finish` reports the first failure.
pub struct RunRecording {
    /// The finished file's name; written as [`partial_path`] until then.
    path: PathBuf,
    partial: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    file: File,
    /// The MCAP channel id of each topic, by [`Topic::index`].
    channel_ids: [u16; 9],
    sequence: u32,
    clock: Clock,
    encoder: TickEncoder,
    arm_file: String,
    world_file: String,
    /// Ticks recorded, and not recorded (after a failure or past the bound).
    pub recorded: u64,
    pub skipped: u64,
    max_bytes: Option<u64>,
    failure: Option<RecordingError>,
}

/// The recording's channels as a [`MessageSink`]: one message each, numbered.
struct McapSink<'a> {
    writer: &'a mut mcap::Writer<BufWriter<File>>,
    channel_ids: &'a [u16; 9],
    sequence: &'a mut u32,
    path: &'a Path,
}

impl MessageSink for McapSink<'_> {
    type Error = RecordingError;

    fn message(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> Result<(), RecordingError> {
        *self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.channel_ids[topic.index()],
                    sequence: *self.sequence,
                    log_time,
                    publish_time: log_time,
                },
                data,
            )
            .map_err(|source| RecordingError::Write {
                path: self.path.to_path_buf(),
                source,
            })
    }
}

impl RunRecording {
    /// Creates the recording that `finish` makes `path` (written as
    /// [`partial_path`] until then), with its schemas and channels. `max_bytes`
    /// bounds the file: past it, ticks are counted as skipped (the statics and
    /// attachments still go in).
    pub fn create(
        path: &Path,
        setup: &RecordingSetup<'_>,
        clock: Clock,
        max_bytes: Option<u64>,
    ) -> Result<RunRecording, RecordingError> {
        let partial = partial_path(path);
        let create_error = |source| RecordingError::Create {
            path: partial.clone(),
            source,
        };
        let file = File::create(&partial).map_err(create_error)?;
        let probe = file.try_clone().map_err(create_error)?;
        let write_error = |source| RecordingError::Write {
            path: partial.clone(),
            source,
        };
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Compress on this thread: zstd's worker threads would compete with the loop.
            .compression_threads(0)
            .library(concat!("inchworm-recording ", env!("CARGO_PKG_VERSION")));
        let mut writer = options.create(BufWriter::new(file)).map_err(write_error)?;
        let mut channel_ids = [0u16; 9];
        for spec in channel_specs() {
            let schema = writer
                .add_schema(spec.schema_name, spec.schema_encoding, &spec.schema)
                .map_err(write_error)?;
            channel_ids[spec.topic.index()] = writer
                .add_channel(
                    schema,
                    spec.topic.name(),
                    spec.message_encoding,
                    &BTreeMap::new(),
                )
                .map_err(write_error)?;
        }
        let metadata = BTreeMap::from([
            ("instance".to_string(), setup.instance.to_string()),
            ("arm".to_string(), setup.model.name.clone()),
            ("world".to_string(), setup.world.name.clone()),
            ("rate_hz".to_string(), setup.rate_hz.to_string()),
        ]);
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "inchworm".to_string(),
                metadata,
            })
            .map_err(write_error)?;
        Ok(RunRecording {
            path: path.to_path_buf(),
            partial: partial.clone(),
            writer: Some(writer),
            file: probe,
            channel_ids,
            sequence: 0,
            clock,
            encoder: TickEncoder::new(setup.model, setup.world),
            arm_file: setup_files::arm_toml(setup.model),
            world_file: setup_files::world_toml(setup.world),
            recorded: 0,
            skipped: 0,
            max_bytes,
            failure: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The first failure, if any (the recording stopped there).
    pub fn failure(&self) -> Option<&RecordingError> {
        self.failure.as_ref()
    }

    fn fail(&mut self, error: RecordingError) {
        if self.failure.is_none() {
            self.failure = Some(error);
        }
        // Nothing more goes into a file that failed once.
        self.writer = None;
    }

    /// Runs `encode` with the encoder and the file's channels (nothing once the file failed).
    fn with_sink(
        &mut self,
        encode: impl FnOnce(&mut TickEncoder, &mut McapSink<'_>) -> Result<(), RecordingError>,
    ) -> Result<(), RecordingError> {
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let mut sink = McapSink {
            writer,
            channel_ids: &self.channel_ids,
            sequence: &mut self.sequence,
            path: &self.partial,
        };
        encode(&mut self.encoder, &mut sink)
    }

    /// Writes one tick. Never fails: a failure is kept for `finish`, and later
    /// ticks are counted as skipped.
    pub fn record(&mut self, tick: &Tick) {
        if self.writer.is_none() || self.over_bound() {
            self.skipped += 1;
            return;
        }
        match self.record_tick(tick) {
            Ok(()) => self.recorded += 1,
            Err(e) => {
                self.skipped += 1;
                self.fail(e);
            }
        }
    }

    /// True once the file has passed its bound (looked at every 1024 ticks).
    fn over_bound(&mut self) -> bool {
        let Some(max) = self.max_bytes else {
            return false;
        };
        if self.skipped > 0 {
            return true;
        }
        if !self.recorded.is_multiple_of(1024) {
            return false;
        }
        self.file.metadata().map(|m| m.len() > max).unwrap_or(false)
    }

    fn record_tick(&mut self, tick: &Tick) -> Result<(), RecordingError> {
        let log_time = self.clock.log_time(tick.wall_ns);
        self.with_sink(|encoder, sink| encoder.tick(tick, log_time, sink))
    }

    /// Writes a goal's start or end.
    pub fn goal(&mut self, note: &GoalNote) {
        let log_time = self.clock.log_time(note.wall_ns);
        if let Err(e) = self.with_sink(|encoder, sink| encoder.goal(note, log_time, sink)) {
            self.fail(e);
        }
    }

    /// Attaches the arm and world files and the run folder's histograms and
    /// `summary.json` (those present), writes the summary, closes the file and
    /// renames it into place (replacing a recording there). A recording that
    /// failed is removed (a file is whole or absent) and its first failure returned.
    pub fn finish(mut self, run_folder: &Path) -> Result<FinishedRecording, RecordingError> {
        if self.encoder.previous().is_none() && self.writer.is_some() {
            // A run without a tick still says what it was of.
            let now = Clock::live().log_time(0);
            if let Err(e) = self.with_sink(|encoder, sink| encoder.statics(now, sink)) {
                self.fail(e);
            }
        }
        let log_time = self
            .encoder
            .previous()
            .map(|t| self.clock.log_time(t.wall_ns))
            .unwrap_or(0);
        let mut attachments = vec![
            (
                "arm.toml".to_string(),
                "application/toml",
                self.arm_file.clone().into_bytes(),
            ),
            (
                "world.toml".to_string(),
                "application/toml",
                self.world_file.clone().into_bytes(),
            ),
        ];
        let mut names: Vec<PathBuf> = std::fs::read_dir(run_folder)
            .map(|entries| entries.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        names.sort();
        for path in names {
            let name = path
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("")
                .to_string();
            let media = match path.extension().and_then(|e| e.to_str()) {
                Some("hgrm" | "hlog") => "text/plain",
                _ if name == "summary.json" => "application/json",
                _ => continue,
            };
            match std::fs::read(&path) {
                Ok(data) => attachments.push((name, media, data)),
                Err(source) => {
                    self.fail(RecordingError::Attach { path, source });
                }
            }
        }
        if let Some(writer) = self.writer.as_mut() {
            let mut result = Ok(());
            for (name, media_type, data) in attachments {
                result = writer.attach(&mcap::Attachment {
                    log_time,
                    create_time: log_time,
                    name,
                    media_type: media_type.to_string(),
                    data: Cow::Owned(data),
                });
                if result.is_err() {
                    break;
                }
            }
            let result = result.and_then(|()| writer.finish().map(|_| ()));
            if let Err(source) = result {
                let path = self.partial.clone();
                self.fail(RecordingError::Write { path, source });
            }
        }
        // Dropping the writer flushes its buffer: the file is complete after this.
        self.writer = None;
        if self.failure.is_none() {
            if let Err(source) = std::fs::rename(&self.partial, &self.path) {
                self.fail(RecordingError::Rename {
                    from: self.partial.clone(),
                    to: self.path.clone(),
                    source,
                });
            }
        }
        match self.failure.take() {
            None => Ok(FinishedRecording {
                path: self.path.clone(),
                recorded: self.recorded,
                skipped: self.skipped,
            }),
            Some(error) => {
                let _ = std::fs::remove_file(&self.partial);
                Err(error)
            }
        }
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinishedRecording {
    pub path: PathBuf,
    pub recorded: u64,
    /// Ticks past the bound (`RunRecording::create`'s `max_bytes`).
    pub skipped: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder and the default arm and world.
    fn fixture() -> (tempfile::TempDir, ArmModel, World) {
        (
            tempfile::tempdir().unwrap(),
            ArmModel::preset("default").unwrap(),
            World::preset("default").unwrap(),
        )
    }

    /// The recording's setup for a test run at 1 kHz.
    fn test_setup<'a>(model: &'a ArmModel, world: &'a World) -> RecordingSetup<'a> {
        RecordingSetup {
            instance: "test",
            model,
            world,
            rate_hz: 1000.0,
        }
    }
    use inchworm_protocol::PhaseCode;

    fn tick(n: u64, phase: PhaseCode) -> Tick {
        Tick {
            q_set: [0.01 * n as f64; 7],
            q_measured: [0.01 * n as f64 - 0.001; 7],
            qd_measured: Some([0.5; 7]),
            effort: Some([0.0; 7]),
            end_position: [[0.0; 3], [0.3, 0.0, 0.4]],
            ..Tick::sample(n, phase)
        }
    }

    /// Writes `n` ticks (idle, then a transfer from tick 10) and one goal into a
    /// recording bounded by `max_bytes`; returns the file and the count per topic.
    fn write(
        n: u64,
        max_bytes: Option<u64>,
    ) -> (
        tempfile::TempDir,
        FinishedRecording,
        BTreeMap<String, usize>,
        Vec<u8>,
    ) {
        let (dir, model, world) = fixture();
        let setup = test_setup(&model, &world);
        std::fs::write(dir.path().join("summary.json"), "{}").unwrap();
        let path = dir.path().join(RECORDING_FILE);
        let mut recording =
            RunRecording::create(&path, &setup, Clock::starting_at(0, 0), max_bytes).unwrap();
        for k in 0..n {
            let phase = if k >= 10 {
                PhaseCode::Transfer
            } else {
                PhaseCode::Idle
            };
            recording.record(&tick(k, phase));
        }
        recording.goal(&GoalNote {
            goal_id: 7,
            wall_ns: 5_000_000,
            state: "accepted".into(),
            detail: "step wall".into(),
        });
        let done = recording.finish(dir.path()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut counts = BTreeMap::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let message = message.unwrap();
            *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
            if message.channel.topic == "/inchworm/status" {
                let status: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
                let mut keys: Vec<&str> = status
                    .as_object()
                    .unwrap()
                    .keys()
                    .map(|k| k.as_str())
                    .collect();
                keys.sort();
                let mut expected = STATUS_FIELDS.to_vec();
                expected.sort();
                assert_eq!(keys, expected);
            }
        }
        (dir, done, counts, bytes)
    }

    #[test]
    fn a_recording_has_every_topic_and_its_attachments() {
        let (_dir, done, counts, bytes) = write(100, None);
        assert_eq!((done.recorded, done.skipped), (100, 0));
        assert_eq!(counts["/joint_states"], 100);
        assert_eq!(counts["/joint_commands"], 100);
        // Every 10 ms of 1 ms ticks.
        assert_eq!(counts["/tf"], 10);
        // Periodic, plus the change to transfer at tick 10 (itself on a period).
        assert_eq!(counts["/inchworm/status"], 10);
        assert_eq!(counts["/inchworm/goals"], 1);
        for once in ["/tf_static", "/robot_description", "/scene"] {
            assert_eq!(counts[once], 1, "{once}");
        }
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let names: Vec<String> = summary
            .attachment_indexes
            .iter()
            .map(|a| a.name.clone())
            .collect();
        assert_eq!(names, ["arm.toml", "world.toml", "summary.json"]);
        assert!(summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd"));
    }

    #[test]
    fn a_recording_is_written_beside_its_name_and_renamed_when_finished() {
        let (dir, model, world) = fixture();
        let setup = test_setup(&model, &world);
        let path = dir.path().join(RECORDING_FILE);
        std::fs::write(&path, b"an older recording").unwrap();
        let mut recording =
            RunRecording::create(&path, &setup, Clock::starting_at(0, 0), None).unwrap();
        for k in 0..3000 {
            recording.record(&tick(k, PhaseCode::Idle));
        }
        let partial = partial_path(&path);
        assert_eq!(partial.file_name().unwrap(), "run.mcap.part");
        assert!(partial.exists());
        assert_eq!(std::fs::read(&path).unwrap(), b"an older recording");
        recording.finish(dir.path()).unwrap();
        assert!(!partial.exists());
        let bytes = std::fs::read(&path).unwrap();
        let magic = b"\x89MCAP0\r\n";
        assert!(bytes.starts_with(magic) && bytes.ends_with(magic));
    }

    #[test]
    fn past_its_bound_a_recording_counts_ticks_and_still_finishes_whole() {
        let (_dir, unbounded, _, whole) = write(5000, None);
        let bound = whole.len() as u64 / 4;
        let (_dir, done, counts, bytes) = write(5000, Some(bound));
        assert_eq!(unbounded.skipped, 0);
        assert!(done.skipped > 0 && done.recorded < 5000, "{done:?}");
        assert_eq!(done.recorded + done.skipped, 5000);
        assert_eq!(counts["/joint_states"] as u64, done.recorded);
        // Checked every 1024 ticks: at most that many past the bound.
        assert!(
            bytes.len() < whole.len(),
            "{} of {}",
            bytes.len(),
            whole.len()
        );
        assert_eq!(counts["/robot_description"], 1);
        assert!(
            mcap::Summary::read(&bytes).unwrap().is_some(),
            "finished with its summary"
        );
    }
}
