//! Recovery of a bag whose writer was killed (SIGKILL, the OOM killer, a power cut): its
//! last MCAP file has no summary or footer, and may end inside a chunk, so only streaming
//! readers get anything from it. [`recover`] rewrites each such file from its complete
//! records (every message in a closed chunk: everything flushed) into a finished MCAP
//! file, with summary, chunk and message indexes and statistics, and rewrites
//! metadata.yaml from what the files hold. `hopper_sim bag recover DIR` runs it. Files
//! that were finished are kept as they are; a finished bag comes out unchanged apart from
//! metadata.yaml, so running it twice is harmless.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Record};

use super::{
    file_information, mcap_write_options, write_metadata, BagInformation, MetadataFile,
    Nanoseconds, NanosecondsSinceEpoch, QosYaml, RecordError, TopicMetadata, TopicWithCount,
    METADATA_VERSION, SERIALIZATION_FORMAT,
};

/// Why a bag could not be recovered.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error("{0} is not a bag directory: {1}")]
    NotABag(PathBuf, String),
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(#[from] RecordError),
}

/// What recovery did with one MCAP file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileReport {
    pub name: String,
    /// It had its summary and footer (kept as it was).
    pub was_finished: bool,
    pub messages: u64,
    /// Size before and after (bytes).
    pub bytes_before: u64,
    pub bytes_after: u64,
}

/// A recovered bag.
#[derive(Debug, Clone)]
pub struct Recovery {
    pub files: Vec<FileReport>,
    /// metadata.yaml as written.
    pub info: BagInformation,
}

impl Recovery {
    /// Whether any file needed rewriting.
    pub fn repaired(&self) -> bool {
        self.files.iter().any(|f| !f.was_finished)
    }
}

/// Whether the MCAP file at `path` ends with its footer's magic (a finished file).
pub fn is_finished(path: &Path) -> std::io::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path)?;
    let len = f.metadata()?.len();
    let magic = mcap::MAGIC;
    if len < 2 * magic.len() as u64 {
        return Ok(false);
    }
    f.seek(SeekFrom::End(-(magic.len() as i64)))?;
    let mut tail = vec![0u8; magic.len()];
    f.read_exact(&mut tail)?;
    Ok(tail == magic)
}

/// The split index of `<base>_<n>.mcap` (files sort by it, as rosbag2 numbers them).
fn split_index(name: &str) -> Option<u64> {
    name.strip_suffix(".mcap")?.rsplit('_').next()?.parse().ok()
}

/// The bag's MCAP files, in order: those metadata.yaml lists, then any other `*.mcap` in
/// the directory (a file started just before a crash), by split index.
pub fn bag_files(dir: &Path, listed: &[String]) -> Result<Vec<String>, RecoverError> {
    let entries = std::fs::read_dir(dir).map_err(|source| RecoverError::Read {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut found: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".mcap") && !n.starts_with('.'))
        .collect();
    found.sort_by_key(|n| (split_index(n).unwrap_or(u64::MAX), n.clone()));
    let mut files: Vec<String> = listed
        .iter()
        .filter_map(|p| Path::new(p).file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| found.contains(n))
        .collect();
    for n in found {
        if !files.contains(&n) {
            files.push(n);
        }
    }
    Ok(files)
}

/// The MCAP files of the bag at `dir` that were not finished.
pub fn unfinished_files(dir: &Path) -> Vec<PathBuf> {
    let listed = read_metadata(dir)
        .map(|m| m.relative_file_paths)
        .unwrap_or_default();
    bag_files(dir, &listed)
        .unwrap_or_default()
        .into_iter()
        .map(|n| dir.join(n))
        .filter(|p| !is_finished(p).unwrap_or(true))
        .collect()
}

fn read_metadata(dir: &Path) -> Option<BagInformation> {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).ok()?;
    serde_yaml_ng::from_str::<MetadataFile>(&text)
        .ok()
        .map(|m| m.rosbag2_bagfile_information)
}

/// A topic as the files describe it.
#[derive(Default)]
struct TopicSeen {
    type_name: String,
    qos: Vec<QosYaml>,
    type_hash: String,
    count: u64,
}

/// Counts over all files.
#[derive(Default)]
struct Tally {
    /// By topic, in order of first appearance.
    topics: Vec<(String, TopicSeen)>,
    first: Option<u64>,
    last: u64,
    count: u64,
    ros_distro: Option<String>,
}

impl Tally {
    fn channel(&mut self, topic: &str, type_name: &str, meta: &BTreeMap<String, String>) {
        if self.topics.iter().any(|(t, _)| t == topic) {
            return;
        }
        let qos = meta
            .get("offered_qos_profiles")
            .filter(|q| !q.is_empty())
            .and_then(|q| serde_yaml_ng::from_str::<Vec<QosYaml>>(q).ok())
            .unwrap_or_default();
        self.topics.push((
            topic.to_string(),
            TopicSeen {
                type_name: type_name.to_string(),
                qos,
                type_hash: meta.get("topic_type_hash").cloned().unwrap_or_default(),
                count: 0,
            },
        ));
    }

    fn message(&mut self, topic: &str, t: u64) {
        if let Some((_, s)) = self.topics.iter_mut().find(|(n, _)| n == topic) {
            s.count += 1;
        }
        self.count += 1;
        self.first = Some(self.first.map_or(t, |f| f.min(t)));
        self.last = self.last.max(t);
    }

    fn information(
        &self,
        files: Vec<super::FileInformation>,
        old: Option<&BagInformation>,
    ) -> BagInformation {
        let start = self.first.unwrap_or(0);
        BagInformation {
            version: METADATA_VERSION,
            storage_identifier: "mcap".into(),
            duration: Nanoseconds {
                nanoseconds: self.first.map_or(0, |f| self.last - f),
            },
            starting_time: NanosecondsSinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: self.count,
            topics_with_message_count: self
                .topics
                .iter()
                .map(|(name, s)| {
                    // The QoS and hash from the channel; metadata.yaml's if the channel
                    // lacks them.
                    let before = old.and_then(|o| {
                        o.topics_with_message_count
                            .iter()
                            .find(|t| &t.topic_metadata.name == name)
                    });
                    let qos = if s.qos.is_empty() {
                        before.map_or_else(Vec::new, |b| {
                            b.topic_metadata.offered_qos_profiles.clone()
                        })
                    } else {
                        s.qos.clone()
                    };
                    TopicWithCount {
                        topic_metadata: TopicMetadata {
                            name: name.clone(),
                            type_name: s.type_name.clone(),
                            serialization_format: SERIALIZATION_FORMAT.into(),
                            offered_qos_profiles: qos,
                            type_description_hash: if s.type_hash.is_empty() {
                                before.map_or_else(String::new, |b| {
                                    b.topic_metadata.type_description_hash.clone()
                                })
                            } else {
                                s.type_hash.clone()
                            },
                        },
                        message_count: s.count,
                    }
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
            files,
            custom_data: old.and_then(|o| o.custom_data.clone()),
            ros_distro: self
                .ros_distro
                .clone()
                .or_else(|| old.map(|o| o.ros_distro.clone()))
                .unwrap_or_else(|| super::BagOptions::default().ros_distro),
        }
    }
}

/// Counts a finished file's messages (its own records, not its possibly stale summary).
fn tally_finished(
    path: &Path,
    bytes: &[u8],
    tally: &mut Tally,
) -> Result<(Option<u64>, u64, u64), RecoverError> {
    let bad = |e: mcap::McapError| RecoverError::NotABag(path.to_path_buf(), e.to_string());
    if let Some(summary) = mcap::Summary::read(bytes).map_err(bad)? {
        let mut channels: Vec<_> = summary.channels.values().collect();
        channels.sort_by_key(|c| c.id);
        for c in channels {
            let type_name = c.schema.as_ref().map_or("", |s| s.name.as_str());
            tally.channel(&c.topic, type_name, &c.metadata);
        }
    }
    let (mut first, mut last, mut n) = (None::<u64>, 0u64, 0u64);
    for m in mcap::MessageStream::new(bytes).map_err(bad)? {
        let m = m.map_err(bad)?;
        let type_name = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        tally.channel(&m.channel.topic, type_name, &m.channel.metadata);
        tally.message(&m.channel.topic, m.log_time);
        first = Some(first.map_or(m.log_time, |f| f.min(m.log_time)));
        last = last.max(m.log_time);
        n += 1;
    }
    for r in mcap::read::LinearReader::new(bytes).map_err(bad)? {
        if let Ok(Record::Metadata(m)) = r {
            if m.name == "rosbag2" {
                if let Some(d) = m.metadata.get("ROS_DISTRO") {
                    tally.ros_distro.get_or_insert_with(|| d.clone());
                }
            }
        }
    }
    Ok((first, last, n))
}

/// Rewrites an unfinished file from its complete records into `out`; returns the first
/// and last log time and the message count.
fn rewrite(
    bytes: &[u8],
    out: &Path,
    tally: &mut Tally,
    info_so_far: impl Fn(&Tally) -> BagInformation,
    ros_distro: &str,
) -> Result<(Option<u64>, u64, u64), RecoverError> {
    let werr = |source: mcap::McapError| {
        RecoverError::Write(RecordError::Mcap {
            path: out.to_path_buf(),
            source,
        })
    };
    let file = super::create_new(out)?;
    let sync = file.try_clone().map_err(|source| RecordError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let mut w = mcap_write_options(super::BagOptions::default().chunk_size)
        .create(super::Counted::new(file))
        .map_err(werr)?;
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let (mut first, mut last, mut n) = (None::<u64>, 0u64, 0u64);
    // Up to the first record that is cut short or malformed: the chunk being written
    // when the process died (a placeholder length) or a file cut inside its header.
    let records = mcap::read::ChunkFlattener::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .ok();
    for record in records.into_iter().flatten() {
        let Ok(record) = record else { break };
        match record {
            Record::Schema { header, data } => {
                w.add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                    .map_err(werr)?;
                schemas.insert(header.id, header.name.clone());
            }
            Record::Channel(c) => {
                w.add_channel_with_id(
                    c.id,
                    c.schema_id,
                    &c.topic,
                    &c.message_encoding,
                    &c.metadata,
                )
                .map_err(werr)?;
                let type_name = schemas.get(&c.schema_id).map_or("", String::as_str);
                tally.channel(&c.topic, type_name, &c.metadata);
                topics.insert(c.id, c.topic.clone());
            }
            Record::Message { header, data } => {
                let Some(topic) = topics.get(&header.channel_id) else {
                    continue;
                };
                let h = MessageHeader {
                    channel_id: header.channel_id,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                };
                w.write_to_known_channel(&h, &data).map_err(werr)?;
                tally.message(topic, header.log_time);
                first = Some(first.map_or(header.log_time, |f| f.min(header.log_time)));
                last = last.max(header.log_time);
                n += 1;
            }
            _ => {}
        }
    }
    let info = info_so_far(tally);
    let serialized =
        serde_yaml_ng::to_string(&info).map_err(|e| RecordError::Serialize(e.to_string()))?;
    let mut record = BTreeMap::new();
    record.insert("serialized_metadata".to_string(), serialized);
    record.insert("ROS_DISTRO".to_string(), ros_distro.to_string());
    w.write_metadata(&mcap::records::Metadata {
        name: "rosbag2".into(),
        metadata: record,
    })
    .map_err(werr)?;
    w.finish().map_err(werr)?;
    let sink = w.into_inner();
    let io = |source| {
        RecoverError::Write(RecordError::Io {
            path: out.to_path_buf(),
            source,
        })
    };
    sink.into_file().map_err(io)?;
    sync.sync_data().map_err(io)?;
    Ok((first, last, n))
}

/// Recovers the bag at `dir` (see the module docs).
pub fn recover(dir: &Path) -> Result<Recovery, RecoverError> {
    if !dir.is_dir() {
        return Err(RecoverError::NotABag(
            dir.to_path_buf(),
            "no such directory".into(),
        ));
    }
    let old = read_metadata(dir);
    let listed = old
        .as_ref()
        .map(|m| m.relative_file_paths.clone())
        .unwrap_or_default();
    let names = bag_files(dir, &listed)?;
    if names.is_empty() {
        return Err(RecoverError::NotABag(
            dir.to_path_buf(),
            "it holds no .mcap file".into(),
        ));
    }
    let mut tally = Tally::default();
    let mut files = Vec::new();
    let mut reports = Vec::new();
    for name in &names {
        let path = dir.join(name);
        let bytes = std::fs::read(&path).map_err(|source| RecoverError::Read {
            path: path.clone(),
            source,
        })?;
        let finished = is_finished(&path).unwrap_or(false)
            && mcap::Summary::read(&bytes).is_ok_and(|s| s.is_some());
        let (first, last, n, after) = if finished {
            let (first, last, n) = tally_finished(&path, &bytes, &mut tally)?;
            (first, last, n, bytes.len() as u64)
        } else {
            let tmp = dir.join(format!(".{name}.recovered"));
            let _ = std::fs::remove_file(&tmp);
            let distro = tally
                .ros_distro
                .clone()
                .or_else(|| old.as_ref().map(|o| o.ros_distro.clone()))
                .unwrap_or_else(|| super::BagOptions::default().ros_distro);
            let done = files.clone();
            let this = name.clone();
            let r = rewrite(
                &bytes,
                &tmp,
                &mut tally,
                |t: &Tally| {
                    let mut f = done.clone();
                    f.push(file_information(&this, t.first, t.last, 0));
                    t.information(f, old.as_ref())
                },
                &distro,
            );
            let (first, last, n) = match r {
                Ok(v) => v,
                Err(e) => {
                    let _ = std::fs::remove_file(&tmp);
                    return Err(e);
                }
            };
            let after = std::fs::metadata(&tmp).map(|m| m.len()).unwrap_or(0);
            std::fs::rename(&tmp, &path).map_err(|source| RecordError::Io {
                path: path.clone(),
                source,
            })?;
            (first, last, n, after)
        };
        files.push(file_information(name, first, last, n));
        reports.push(FileReport {
            name: name.clone(),
            was_finished: finished,
            messages: n,
            bytes_before: bytes.len() as u64,
            bytes_after: after,
        });
    }
    let info = tally.information(files, old.as_ref());
    write_metadata(dir, &info, true)?;
    Ok(Recovery {
        files: reports,
        info,
    })
}
