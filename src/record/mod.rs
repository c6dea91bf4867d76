//! rosbag2 bags written by the node itself: a bag directory with `metadata.yaml` and its
//! MCAP files (`<dir name>_0.mcap`, and `_1`, `_2`, ... when split by size or duration as
//! rosbag2 splits), laid out as rosbag2's MCAP storage plugin writes them
//! (jazzy/kilted, metadata version 9), so `ros2 bag info/play`, rosbags and the mcap
//! tools read them.
//!
//! - channels: message encoding `cdr`, metadata `offered_qos_profiles` (YAML) and
//!   `topic_type_hash` (RIHS01);
//! - schemas: `ros2msg` with the nested definitions ([`schemas`]);
//! - a `rosbag2` metadata record with the bag's `serialized_metadata` and `ROS_DISTRO`;
//! - chunks uncompressed and without chunk CRCs, as rosbag2's default preset.
//!
//! A [`BagWriter`] turns every I/O failure into a [`RecordError`] and stays usable as a
//! value: after the first failure it refuses further writes, and `finish` is idempotent,
//! so it can be called from a shutdown path without knowing what happened before.
//!
//! Durability: [`BagWriter::flush`] closes the open chunk and hands the bytes to the OS,
//! so a killed process loses nothing flushed (the node flushes before every JumpResult it
//! publishes). A killed bag has no summary; [`recover`] rewrites it into a finished one.

pub mod read;
pub mod recover;
pub mod schemas;

#[cfg(feature = "ros")]
pub mod cdr;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

/// Metadata version of jazzy and kilted rosbag2.
pub const METADATA_VERSION: u32 = 9;

/// Message serialization of every topic.
pub const SERIALIZATION_FORMAT: &str = "cdr";

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create the bag directory {path}: {source}")]
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the bag directory {0} already holds files; choose a new one")]
    NotEmpty(PathBuf),
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write the MCAP file {path}: {}", mcap_cause(source))]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("no message definition for '{0}'")]
    UnknownType(String),
    #[error("topic {0} is already in the bag")]
    DuplicateTopic(String),
    #[error("no topic with channel id {0}")]
    UnknownChannel(u16),
    #[error("the bag {path} was stopped by an earlier error: {reason}")]
    Failed { path: PathBuf, reason: String },
    #[error("the bag {0} is finished")]
    Finished(PathBuf),
    #[error("cannot serialize a message: {0}")]
    Serialize(String),
}

/// What an MCAP error comes from: the OS's words for an I/O error ("No space left on
/// device (os error 28)"), which the mcap crate's own message leaves out.
pub fn mcap_cause(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

/// QoS history policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    KeepLast(u32),
    KeepAll,
}

/// One offered QoS profile of a topic, in rosbag2's terms. Durations are (sec, nsec);
/// `None` = the RMW default, written as 0/0 ("unspecified") like rclcpp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    pub history: History,
    pub reliable: bool,
    pub transient_local: bool,
    pub deadline: Option<(i64, u32)>,
    pub lifespan: Option<(i64, u32)>,
}

/// rmw's "infinite" duration as rosbag2 writes it.
pub const INFINITE: (i64, u32) = (9_223_372_036, 854_775_807);

impl OfferedQos {
    pub fn reliable_volatile(depth: u32) -> Self {
        OfferedQos {
            history: History::KeepLast(depth),
            reliable: true,
            transient_local: false,
            deadline: None,
            lifespan: None,
        }
    }

    pub fn reliable_transient_local(depth: u32) -> Self {
        OfferedQos {
            transient_local: true,
            ..Self::reliable_volatile(depth)
        }
    }

    fn to_yaml(self) -> QosYaml {
        let d = |v: Option<(i64, u32)>| {
            let (sec, nsec) = v.unwrap_or((0, 0));
            DurationYaml { sec, nsec }
        };
        let (history, depth) = match self.history {
            History::KeepLast(n) => ("keep_last", n),
            History::KeepAll => ("keep_all", 0),
        };
        QosYaml {
            history: history.into(),
            depth,
            reliability: if self.reliable {
                "reliable"
            } else {
                "best_effort"
            }
            .into(),
            durability: if self.transient_local {
                "transient_local"
            } else {
                "volatile"
            }
            .into(),
            deadline: d(self.deadline),
            lifespan: d(self.lifespan),
            liveliness: "automatic".into(),
            liveliness_lease_duration: DurationYaml { sec: 0, nsec: 0 },
            avoid_ros_namespace_conventions: false,
        }
    }
}

// ---- metadata.yaml, field for field as rosbag2 (version 9) writes it ----

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DurationYaml {
    pub sec: i64,
    pub nsec: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QosYaml {
    pub history: String,
    pub depth: u32,
    pub reliability: String,
    pub durability: String,
    pub deadline: DurationYaml,
    pub lifespan: DurationYaml,
    pub liveliness: String,
    pub liveliness_lease_duration: DurationYaml,
    pub avoid_ros_namespace_conventions: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nanoseconds {
    pub nanoseconds: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NanosecondsSinceEpoch {
    pub nanoseconds_since_epoch: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    pub offered_qos_profiles: Vec<QosYaml>,
    pub type_description_hash: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithCount {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInformation {
    pub path: String,
    pub starting_time: NanosecondsSinceEpoch,
    pub duration: Nanoseconds,
    pub message_count: u64,
}

/// `rosbag2_bagfile_information`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagInformation {
    pub version: u32,
    pub storage_identifier: String,
    pub duration: Nanoseconds,
    pub starting_time: NanosecondsSinceEpoch,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicWithCount>,
    pub compression_format: String,
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    pub files: Vec<FileInformation>,
    #[serde(default)]
    pub custom_data: Option<BTreeMap<String, String>>,
    #[serde(default)]
    pub ros_distro: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataFile {
    pub rosbag2_bagfile_information: BagInformation,
}

/// How a bag is written.
#[derive(Debug, Clone)]
pub struct BagOptions {
    /// `ros_distro` in the metadata.
    pub ros_distro: String,
    /// Idle streams: finish the open chunk, flush and rewrite metadata.yaml at least this
    /// often while messages arrive, so a crash loses at most about this much of them. The
    /// node also flushes at every JumpResult ([`BagWriter::flush`]). Each flush ends a
    /// chunk, and the MCAP writer keeps an index entry per chunk (about 0.2 kB) in memory
    /// until the file closes; `max_bag_size` / `max_bag_duration` bound that.
    pub flush_interval: Duration,
    /// Target uncompressed chunk size (bytes).
    pub chunk_size: u64,
    /// Free-form `custom_data` entries.
    pub custom_data: BTreeMap<String, String>,
    /// Split the bag into a new file once the current one reaches this many bytes
    /// (rosbag2's `max_bagfile_size`); 0 = never.
    pub max_bag_size: u64,
    /// Split the bag into a new file once a message comes this long after the current
    /// file's first (rosbag2's `max_bagfile_duration`); zero = never.
    pub max_bag_duration: Duration,
    /// fsync the file and metadata.yaml at every flush (power loss), not only at the end.
    pub sync: bool,
}

impl Default for BagOptions {
    fn default() -> Self {
        BagOptions {
            ros_distro: std::env::var("ROS_DISTRO").unwrap_or_else(|_| "kilted".into()),
            flush_interval: Duration::from_secs(2),
            chunk_size: 768 * 1024,
            custom_data: BTreeMap::new(),
            max_bag_size: 0,
            max_bag_duration: Duration::ZERO,
            sync: false,
        }
    }
}

/// The MCAP writer options of every file (also of a recovered one).
fn mcap_write_options(chunk_size: u64) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .profile("ros2")
        .library(format!(
            "hopper_actuator-{} mcap-rs",
            env!("CARGO_PKG_VERSION")
        ))
        .compression(None)
        .chunk_size(Some(chunk_size))
        .calculate_chunk_crcs(false)
}

struct Topic {
    name: String,
    type_name: String,
    qos: Vec<OfferedQos>,
    type_hash: String,
    channel: u16,
    schema: u16,
    metadata: BTreeMap<String, String>,
    count: u64,
    sequence: u32,
}

/// A `BufWriter<File>` that knows its position without asking the file: the MCAP writer
/// asks for it at every chunk, and `BufWriter`'s own answer flushes the buffer.
pub(crate) struct Counted {
    inner: BufWriter<File>,
    pos: u64,
    /// The position for the bag (the file's size between the MCAP writer's calls).
    shared: Arc<AtomicU64>,
}

impl Counted {
    pub(crate) fn new(file: File) -> Self {
        Counted {
            inner: BufWriter::with_capacity(256 * 1024, file),
            pos: 0,
            shared: Arc::new(AtomicU64::new(0)),
        }
    }

    pub(crate) fn into_file(self) -> Result<File, std::io::Error> {
        self.inner.into_inner().map_err(|e| e.into_error())
    }
}

impl Write for Counted {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.shared.store(self.pos, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for Counted {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        self.shared.store(self.pos, Ordering::Relaxed);
        Ok(self.pos)
    }

    fn stream_position(&mut self) -> std::io::Result<u64> {
        Ok(self.pos)
    }
}

type Sink = mcap::Writer<Counted>;

/// The MCAP file being written.
struct OpenFile {
    name: String,
    path: PathBuf,
    writer: Sink,
    /// The same file, for fsync (the MCAP writer owns the buffered one).
    file: File,
    first_ns: Option<u64>,
    last_ns: u64,
    count: u64,
    /// Bytes handed to the file so far.
    size: Arc<AtomicU64>,
}

impl OpenFile {
    fn information(&self) -> FileInformation {
        file_information(&self.name, self.first_ns, self.last_ns, self.count)
    }
}

fn file_information(name: &str, first: Option<u64>, last: u64, count: u64) -> FileInformation {
    FileInformation {
        path: name.to_string(),
        starting_time: NanosecondsSinceEpoch {
            nanoseconds_since_epoch: first.unwrap_or(0),
        },
        duration: Nanoseconds {
            nanoseconds: first.map_or(0, |f| last - f),
        },
        message_count: count,
    }
}

/// Writes one rosbag2 bag directory: `<name>_0.mcap`, and with `max_bag_size` or
/// `max_bag_duration` `<name>_1.mcap`, ... (rosbag2's split files), all in one
/// metadata.yaml.
pub struct BagWriter {
    dir: PathBuf,
    base: String,
    /// Files finished so far (split).
    done: Vec<FileInformation>,
    /// Name of the current (or last) file.
    file_name: String,
    mcap_path: PathBuf,
    current: Option<OpenFile>,
    options: BagOptions,
    topics: Vec<Topic>,
    /// Schema id and text by type name (written again into every split file).
    schemas: BTreeMap<String, (u16, String)>,
    first_ns: Option<u64>,
    last_ns: u64,
    count: u64,
    last_flush: Instant,
    failed: Option<String>,
    finished: bool,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("dir", &self.dir)
            .field("count", &self.count)
            .field(
                "files",
                &(self.done.len() + self.current.is_some() as usize),
            )
            .field("failed", &self.failed)
            .field("finished", &self.finished)
            .finish()
    }
}

/// The base name of a bag's files: the directory's own name, as rosbag2 names them.
pub fn bag_base_name(dir: &Path) -> String {
    dir.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty() && n != "." && n != "..")
        .unwrap_or_else(|| "rosbag2".into())
}

impl BagWriter {
    /// Creates the bag directory `dir` (and its parents; an existing one must be empty)
    /// and starts `<dir name>_0.mcap` in it.
    pub fn create(dir: &Path, options: BagOptions) -> Result<Self, RecordError> {
        std::fs::create_dir_all(dir).map_err(|source| RecordError::CreateDir {
            path: dir.to_path_buf(),
            source,
        })?;
        let non_empty = std::fs::read_dir(dir)
            .map_err(|source| RecordError::CreateDir {
                path: dir.to_path_buf(),
                source,
            })?
            .next()
            .is_some();
        if non_empty {
            return Err(RecordError::NotEmpty(dir.to_path_buf()));
        }
        let base = bag_base_name(dir);
        let file_name = format!("{base}_0.mcap");
        let file = create_new(&dir.join(&file_name))?;
        Self::with_file(dir, file_name, file, options)
    }

    /// The writer over an already open MCAP file (tests point it at /dev/full).
    fn with_file(
        dir: &Path,
        file_name: String,
        file: File,
        options: BagOptions,
    ) -> Result<Self, RecordError> {
        let mcap_path = dir.join(&file_name);
        let mut bag = BagWriter {
            dir: dir.to_path_buf(),
            base: bag_base_name(dir),
            done: Vec::new(),
            file_name: file_name.clone(),
            mcap_path: mcap_path.clone(),
            current: None,
            options,
            topics: Vec::new(),
            schemas: BTreeMap::new(),
            first_ns: None,
            last_ns: 0,
            count: 0,
            last_flush: Instant::now(),
            failed: None,
            finished: false,
        };
        let open = bag.open_file(file_name, mcap_path, file)?;
        bag.current = Some(open);
        // A metadata.yaml from the start: a crashed bag still says what it is.
        bag.write_metadata_file(false)?;
        Ok(bag)
    }

    /// Starts the MCAP writer on `file`, with every schema and channel so far.
    fn open_file(
        &mut self,
        name: String,
        path: PathBuf,
        file: File,
    ) -> Result<OpenFile, RecordError> {
        let err = |source| RecordError::Mcap {
            path: path.clone(),
            source,
        };
        let sync = file.try_clone().map_err(|source| RecordError::Io {
            path: path.clone(),
            source,
        })?;
        let sink = Counted::new(file);
        let size = Arc::clone(&sink.shared);
        let mut writer = mcap_write_options(self.options.chunk_size)
            .create(sink)
            .map_err(err)?;
        for (type_name, (id, text)) in &self.schemas {
            writer
                .add_schema_with_id(*id, type_name, "ros2msg", text.as_bytes())
                .map_err(err)?;
        }
        for t in &self.topics {
            writer
                .add_channel_with_id(
                    t.channel,
                    t.schema,
                    &t.name,
                    SERIALIZATION_FORMAT,
                    &t.metadata,
                )
                .map_err(err)?;
        }
        Ok(OpenFile {
            name,
            path,
            writer,
            file: sync,
            first_ns: None,
            last_ns: 0,
            count: 0,
            size,
        })
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The MCAP file being written (the last one once finished).
    pub fn mcap_path(&self) -> &Path {
        &self.mcap_path
    }

    /// The bag's MCAP files so far, in order (names relative to the directory).
    pub fn file_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.done.iter().map(|f| f.path.clone()).collect();
        if self.current.is_some() {
            v.push(self.file_name.clone());
        }
        v
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.count
    }

    /// Whether an error has stopped the bag.
    pub fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    /// Changes the split limits and fsync of an open bag (they apply from the next
    /// message).
    pub fn set_limits(&mut self, max_bag_size: u64, max_bag_duration: Duration, sync: bool) {
        self.options.max_bag_size = max_bag_size;
        self.options.max_bag_duration = max_bag_duration;
        self.options.sync = sync;
    }

    fn usable(&mut self) -> Result<&mut OpenFile, RecordError> {
        if let Some(reason) = &self.failed {
            return Err(RecordError::Failed {
                path: self.dir.clone(),
                reason: reason.clone(),
            });
        }
        if self.finished {
            return Err(RecordError::Finished(self.dir.clone()));
        }
        self.current
            .as_mut()
            .ok_or_else(|| RecordError::Finished(self.dir.clone()))
    }

    /// Remembers the first failure and drops the MCAP writer without finishing it.
    fn fail(&mut self, e: RecordError) -> RecordError {
        if self.failed.is_none() {
            self.failed = Some(e.to_string());
        }
        if let Some(f) = self.current.take() {
            // into_inner skips the summary: nothing more goes to a broken file.
            let _ = f.writer.into_inner();
        }
        e
    }

    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.mcap_path.clone(),
            source,
        }
    }

    /// Adds a topic of `type_name` (`pkg/msg/Type`), returns its channel id.
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: &str,
        qos: &[OfferedQos],
    ) -> Result<u16, RecordError> {
        self.usable()?;
        if self.topics.iter().any(|t| t.name == name) {
            return Err(RecordError::DuplicateTopic(name.to_string()));
        }
        let type_name = schemas::normalize(type_name);
        let schema_id = match self.schemas.get(&type_name) {
            Some(&(id, _)) => id,
            None => {
                let text =
                    schemas::full_text(&type_name).map_err(|e| RecordError::UnknownType(e.0))?;
                let r = self
                    .usable()?
                    .writer
                    .add_schema(&type_name, "ros2msg", text.as_bytes());
                let id = r.map_err(|e| {
                    let e = self.mcap_err(e);
                    self.fail(e)
                })?;
                self.schemas.insert(type_name.clone(), (id, text));
                id
            }
        };
        let type_hash = schemas::type_hash(&type_name).unwrap_or_default();
        let qos_text = qos_channel_yaml(qos);
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), qos_text);
        meta.insert("topic_type_hash".to_string(), type_hash.clone());
        let r = self
            .usable()?
            .writer
            .add_channel(schema_id, name, SERIALIZATION_FORMAT, &meta);
        let channel = r.map_err(|e| {
            let e = self.mcap_err(e);
            self.fail(e)
        })?;
        self.topics.push(Topic {
            name: name.to_string(),
            type_name,
            qos: qos.to_vec(),
            type_hash,
            channel,
            schema: schema_id,
            metadata: meta,
            count: 0,
            sequence: 0,
        });
        Ok(channel)
    }

    /// Whether a message at `time_ns` goes into a new file (rosbag2's rule: the file has
    /// reached `max_bag_size`, or the message is more than `max_bag_duration` after the
    /// file's first).
    fn split_due(&self, time_ns: u64) -> bool {
        let Some(f) = &self.current else {
            return false;
        };
        if f.count == 0 {
            return false;
        }
        let size = self.options.max_bag_size;
        let duration = self.options.max_bag_duration.as_nanos() as u64;
        (size > 0 && f.size.load(Ordering::Relaxed) >= size)
            || (duration > 0
                && f.first_ns
                    .is_some_and(|t0| time_ns.saturating_sub(t0) > duration))
    }

    /// Finishes the current file and starts `<name>_<n+1>.mcap`.
    fn split(&mut self) -> Result<(), RecordError> {
        self.close_file()?;
        let name = format!("{}_{}.mcap", self.base, self.done.len());
        let path = self.dir.join(&name);
        let file = create_new(&path).map_err(|e| self.fail(e))?;
        let open = self
            .open_file(name.clone(), path.clone(), file)
            .map_err(|e| self.fail(e))?;
        self.file_name = name;
        self.mcap_path = path;
        self.current = Some(open);
        self.write_metadata_file(self.options.sync)
    }

    /// Writes the rosbag2 metadata record, the summary and footer of the current file,
    /// and syncs it.
    fn close_file(&mut self) -> Result<(), RecordError> {
        let info = self.information();
        let serialized =
            serde_yaml_ng::to_string(&info).map_err(|e| RecordError::Serialize(e.to_string()))?;
        let mut record = BTreeMap::new();
        record.insert("serialized_metadata".to_string(), serialized);
        record.insert("ROS_DISTRO".to_string(), self.options.ros_distro.clone());
        let metadata = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: record,
        };
        let Some(mut f) = self.current.take() else {
            return Err(RecordError::Finished(self.dir.clone()));
        };
        let done = f.information();
        let r = f
            .writer
            .write_metadata(&metadata)
            .and_then(|_| f.writer.finish().map(|_| ()));
        let sink = f.writer.into_inner();
        let path = f.path.clone();
        let r = r.map_err(|e| self.mcap_err(e)).and_then(|_| {
            let file = sink.into_file().map_err(|source| RecordError::Io {
                path: path.clone(),
                source,
            })?;
            file.sync_data()
                .map_err(|source| RecordError::Io { path, source })
        });
        if let Err(e) = r {
            return Err(self.fail(e));
        }
        self.done.push(done);
        Ok(())
    }

    /// Writes one serialized message (CDR with its 4-byte encapsulation header) received
    /// or published at `time_ns` (ns since the epoch).
    pub fn write(&mut self, channel: u16, time_ns: u64, cdr: &[u8]) -> Result<(), RecordError> {
        self.usable()?;
        let Some(k) = self.topics.iter().position(|t| t.channel == channel) else {
            return Err(RecordError::UnknownChannel(channel));
        };
        if self.split_due(time_ns) {
            self.split()?;
        }
        let topic = &mut self.topics[k];
        topic.sequence = topic.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: topic.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        let f = self.usable()?;
        let r = f.writer.write_to_known_channel(&header, cdr);
        if let Err(e) = r {
            let e = self.mcap_err(e);
            return Err(self.fail(e));
        }
        f.count += 1;
        f.first_ns = Some(f.first_ns.map_or(time_ns, |t| t.min(time_ns)));
        f.last_ns = f.last_ns.max(time_ns);
        self.topics[k].count += 1;
        self.count += 1;
        self.first_ns = Some(self.first_ns.map_or(time_ns, |f| f.min(time_ns)));
        self.last_ns = self.last_ns.max(time_ns);
        self.flush_if_due()
    }

    /// [`BagWriter::flush`] if the last one is `flush_interval` old.
    pub fn flush_if_due(&mut self) -> Result<(), RecordError> {
        if self.last_flush.elapsed() >= self.options.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and hands the file everything written (a process crash
    /// keeps it; with `sync` also fsyncs, for power loss), and rewrites metadata.yaml with
    /// the counts so far.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.last_flush = Instant::now();
        let sync = self.options.sync;
        let f = self.usable()?;
        let r = f.writer.flush().map_err(Err).and_then(|_| {
            if sync {
                f.file.sync_data().map_err(Ok)
            } else {
                Ok(())
            }
        });
        match r {
            Ok(()) => {}
            Err(Err(e)) => {
                let e = self.mcap_err(e);
                return Err(self.fail(e));
            }
            Err(Ok(source)) => {
                let path = self.mcap_path.clone();
                return Err(self.fail(RecordError::Io { path, source }));
            }
        }
        self.write_metadata_file(sync)
    }

    /// Writes the `rosbag2` metadata record, the MCAP summary and footer, and the final
    /// metadata.yaml with exact counts. Idempotent: later calls return Ok without writing;
    /// after a failure it returns that failure (and leaves the files as they are).
    pub fn finish(&mut self) -> Result<BagInformation, RecordError> {
        if self.finished {
            return Ok(self.information());
        }
        if let Some(reason) = &self.failed {
            return Err(RecordError::Failed {
                path: self.dir.clone(),
                reason: reason.clone(),
            });
        }
        self.close_file()?;
        self.finished = true;
        self.write_metadata_file(true)?;
        Ok(self.information())
    }

    /// The bag's metadata as it stands.
    pub fn information(&self) -> BagInformation {
        let mut files = self.done.clone();
        if let Some(f) = &self.current {
            files.push(f.information());
        }
        let start = self.first_ns.unwrap_or(0);
        let duration = self.first_ns.map_or(0, |f| self.last_ns - f);
        BagInformation {
            version: METADATA_VERSION,
            storage_identifier: "mcap".into(),
            duration: Nanoseconds {
                nanoseconds: duration,
            },
            starting_time: NanosecondsSinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: self.count,
            topics_with_message_count: self
                .topics
                .iter()
                .map(|t| TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name: t.name.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: SERIALIZATION_FORMAT.into(),
                        offered_qos_profiles: t.qos.iter().map(|q| q.to_yaml()).collect(),
                        type_description_hash: t.type_hash.clone(),
                    },
                    message_count: t.count,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
            files,
            custom_data: (!self.options.custom_data.is_empty())
                .then(|| self.options.custom_data.clone()),
            ros_distro: self.options.ros_distro.clone(),
        }
    }

    /// metadata.yaml, replaced atomically; `durable` also waits for the disk (at finish,
    /// and at every flush with `sync`).
    fn write_metadata_file(&mut self, durable: bool) -> Result<(), RecordError> {
        let info = self.information();
        if let Err(e) = write_metadata(&self.dir, &info, durable) {
            return Err(self.fail(e));
        }
        Ok(())
    }
}

/// Creates a new file (never overwrites one).
fn create_new(path: &Path) -> Result<File, RecordError> {
    File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// Writes `dir/metadata.yaml` atomically (a temporary file renamed over it); `durable`
/// fsyncs the file and the directory.
pub(crate) fn write_metadata(
    dir: &Path,
    info: &BagInformation,
    durable: bool,
) -> Result<(), RecordError> {
    let text = serde_yaml_ng::to_string(&MetadataFile {
        rosbag2_bagfile_information: info.clone(),
    })
    .map_err(|e| RecordError::Serialize(e.to_string()))?;
    let path = dir.join("metadata.yaml");
    let tmp = dir.join(".metadata.yaml.tmp");
    let r = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(text.as_bytes())?;
            if durable {
                f.sync_data()?;
            }
            Ok(())
        })
        .and_then(|_| std::fs::rename(&tmp, &path))
        .and_then(|_| {
            if durable {
                // The rename itself survives a power loss once the directory is synced.
                File::open(dir)?.sync_all()?;
            }
            Ok(())
        });
    if let Err(source) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(RecordError::Io { path, source });
    }
    Ok(())
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

/// `offered_qos_profiles` of an MCAP channel: the same list as in metadata.yaml, as a
/// YAML string (rosbag2's `serialize_rclcpp_qos_vector`).
fn qos_channel_yaml(qos: &[OfferedQos]) -> String {
    if qos.is_empty() {
        return String::new();
    }
    let list: Vec<QosYaml> = qos.iter().map(|q| q.to_yaml()).collect();
    serde_yaml_ng::to_string(&list)
        .unwrap_or_default()
        .trim_end()
        .to_string()
}

/// Nanoseconds since the epoch, now.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests;
