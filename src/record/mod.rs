//! rosbag2 bags written by the node itself: a bag directory with `metadata.yaml` and one
//! MCAP file (`<dir name>_0.mcap`), laid out as rosbag2's MCAP storage plugin writes them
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

pub mod read;
pub mod schemas;

#[cfg(feature = "ros")]
pub mod cdr;
#[cfg(feature = "ros")]
pub mod jumps;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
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
    #[error("cannot write the MCAP file {path}: {source}")]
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
    /// Finish the open chunk, flush and rewrite metadata.yaml at least this often while
    /// messages arrive, so a crash loses at most about this much. Each flush ends a chunk,
    /// and the MCAP summary keeps an index entry per chunk (about 0.2 kB) in memory until
    /// the bag closes: at 2 s that is at most 0.4 MiB per hour of recording.
    pub flush_interval: Duration,
    /// Target uncompressed chunk size (bytes).
    pub chunk_size: u64,
    /// Free-form `custom_data` entries.
    pub custom_data: BTreeMap<String, String>,
}

impl Default for BagOptions {
    fn default() -> Self {
        BagOptions {
            ros_distro: std::env::var("ROS_DISTRO").unwrap_or_else(|_| "kilted".into()),
            flush_interval: Duration::from_secs(2),
            chunk_size: 768 * 1024,
            custom_data: BTreeMap::new(),
        }
    }
}

struct Topic {
    name: String,
    type_name: String,
    qos: Vec<OfferedQos>,
    type_hash: String,
    channel: u16,
    count: u64,
    sequence: u32,
}

type Sink = mcap::Writer<BufWriter<File>>;

/// Writes one rosbag2 bag directory.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap_path: PathBuf,
    writer: Option<Sink>,
    options: BagOptions,
    topics: Vec<Topic>,
    schemas: BTreeMap<String, u16>,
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
            .field("failed", &self.failed)
            .field("finished", &self.finished)
            .finish()
    }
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
        let base = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty() && n != "." && n != "..")
            .unwrap_or_else(|| "rosbag2".into());
        let file_name = format!("{base}_0.mcap");
        let mcap_path = dir.join(&file_name);
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&mcap_path)
            .map_err(|source| RecordError::Io {
                path: mcap_path.clone(),
                source,
            })?;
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
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!(
                "hopper_actuator-{} mcap-rs",
                env!("CARGO_PKG_VERSION")
            ))
            .compression(None)
            .chunk_size(Some(options.chunk_size))
            .calculate_chunk_crcs(false);
        let writer = opts
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|source| RecordError::Mcap {
                path: mcap_path.clone(),
                source,
            })?;
        let mut bag = BagWriter {
            dir: dir.to_path_buf(),
            file_name,
            mcap_path,
            writer: Some(writer),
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
        // A metadata.yaml from the start: a crashed bag still says what it is.
        bag.write_metadata_file(false)?;
        Ok(bag)
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The MCAP file.
    pub fn mcap_path(&self) -> &Path {
        &self.mcap_path
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.count
    }

    /// Whether an error has stopped the bag.
    pub fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    fn usable(&mut self) -> Result<&mut Sink, RecordError> {
        if let Some(reason) = &self.failed {
            return Err(RecordError::Failed {
                path: self.dir.clone(),
                reason: reason.clone(),
            });
        }
        if self.finished {
            return Err(RecordError::Finished(self.dir.clone()));
        }
        self.writer
            .as_mut()
            .ok_or_else(|| RecordError::Finished(self.dir.clone()))
    }

    /// Remembers the first failure and drops the MCAP writer without finishing it.
    fn fail(&mut self, e: RecordError) -> RecordError {
        if self.failed.is_none() {
            self.failed = Some(e.to_string());
        }
        if let Some(w) = self.writer.take() {
            // into_inner skips the summary: nothing more goes to a broken file.
            let _ = w.into_inner();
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
            Some(&id) => id,
            None => {
                let text =
                    schemas::full_text(&type_name).map_err(|e| RecordError::UnknownType(e.0))?;
                let r = self
                    .usable()?
                    .add_schema(&type_name, "ros2msg", text.as_bytes());
                let id = r.map_err(|e| {
                    let e = self.mcap_err(e);
                    self.fail(e)
                })?;
                self.schemas.insert(type_name.clone(), id);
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
            count: 0,
            sequence: 0,
        });
        Ok(channel)
    }

    /// Writes one serialized message (CDR with its 4-byte encapsulation header) received
    /// or published at `time_ns` (ns since the epoch).
    pub fn write(&mut self, channel: u16, time_ns: u64, cdr: &[u8]) -> Result<(), RecordError> {
        self.usable()?;
        let Some(k) = self.topics.iter().position(|t| t.channel == channel) else {
            return Err(RecordError::UnknownChannel(channel));
        };
        let topic = &mut self.topics[k];
        topic.sequence = topic.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: topic.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        let r = self.usable()?.write_to_known_channel(&header, cdr);
        if let Err(e) = r {
            let e = self.mcap_err(e);
            return Err(self.fail(e));
        }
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

    /// Closes the open chunk, flushes the file and rewrites metadata.yaml with the counts
    /// so far.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.last_flush = Instant::now();
        if let Err(e) = self.usable()?.flush() {
            let e = self.mcap_err(e);
            return Err(self.fail(e));
        }
        self.write_metadata_file(false)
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
        let Some(mut writer) = self.writer.take() else {
            return Err(RecordError::Finished(self.dir.clone()));
        };
        let r = writer
            .write_metadata(&metadata)
            .and_then(|_| writer.finish().map(|_| ()));
        let file = writer.into_inner();
        let r = r.map_err(|e| self.mcap_err(e)).and_then(|_| {
            let file = file.into_inner().map_err(|e| RecordError::Io {
                path: self.mcap_path.clone(),
                source: e.into_error(),
            })?;
            file.sync_data().map_err(|source| RecordError::Io {
                path: self.mcap_path.clone(),
                source,
            })
        });
        if let Err(e) = r {
            return Err(self.fail(e));
        }
        self.finished = true;
        self.write_metadata_file(true)?;
        Ok(info)
    }

    /// The bag's metadata as it stands.
    pub fn information(&self) -> BagInformation {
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
            relative_file_paths: vec![self.file_name.clone()],
            files: vec![FileInformation {
                path: self.file_name.clone(),
                starting_time: NanosecondsSinceEpoch {
                    nanoseconds_since_epoch: start,
                },
                duration: Nanoseconds {
                    nanoseconds: duration,
                },
                message_count: self.count,
            }],
            custom_data: (!self.options.custom_data.is_empty())
                .then(|| self.options.custom_data.clone()),
            ros_distro: self.options.ros_distro.clone(),
        }
    }

    /// metadata.yaml, replaced atomically; `durable` also waits for the disk (at finish
    /// only: the periodic rewrite must not stall the publishing path).
    fn write_metadata_file(&mut self, durable: bool) -> Result<(), RecordError> {
        let text = serde_yaml_ng::to_string(&MetadataFile {
            rosbag2_bagfile_information: self.information(),
        })
        .map_err(|e| RecordError::Serialize(e.to_string()))?;
        let path = self.dir.join("metadata.yaml");
        let tmp = self.dir.join(".metadata.yaml.tmp");
        let r = std::fs::File::create(&tmp)
            .and_then(|mut f| {
                f.write_all(text.as_bytes())?;
                if durable {
                    f.sync_data()?;
                }
                Ok(())
            })
            .and_then(|_| std::fs::rename(&tmp, &path));
        if let Err(source) = r {
            let _ = std::fs::remove_file(&tmp);
            return Err(self.fail(RecordError::Io { path, source }));
        }
        Ok(())
    }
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
