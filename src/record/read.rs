//! Reading a rosbag2 MCAP bag back: metadata.yaml, the `rosbag2` metadata record, and
//! every message in log-time order, through the `mcap` crate's reader.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{BagInformation, MetadataFile};

/// A bag could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not rosbag2 metadata: {reason}")]
    Metadata { path: PathBuf, reason: String },
    #[error("{path}: storage '{storage}' is not supported (only mcap)")]
    Storage { path: PathBuf, storage: String },
    #[error("{path}: {source}")]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
}

/// One message of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    pub topic: String,
    /// `pkg/msg/Type`
    pub type_name: String,
    pub sequence: u32,
    /// ns since the epoch
    pub log_time: u64,
    pub publish_time: u64,
    /// CDR with its encapsulation header
    pub data: Vec<u8>,
}

/// One channel of a bag's MCAP file.
#[derive(Debug, Clone, PartialEq)]
pub struct BagChannel {
    pub topic: String,
    pub type_name: String,
    pub message_encoding: String,
    pub schema_encoding: String,
    pub schema: String,
    pub metadata: BTreeMap<String, String>,
}

/// A whole bag in memory.
#[derive(Debug, Clone)]
pub struct Bag {
    pub dir: PathBuf,
    pub info: BagInformation,
    /// By channel id.
    pub channels: BTreeMap<u16, BagChannel>,
    /// MCAP metadata records by name.
    pub records: BTreeMap<String, BTreeMap<String, String>>,
    /// MCAP header profile.
    pub profile: String,
    /// In file order (the writer appends in publish order).
    pub messages: Vec<BagMessage>,
}

impl Bag {
    /// Messages on `topic`.
    pub fn on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a BagMessage> + 'a {
        self.messages.iter().filter(move |m| m.topic == topic)
    }
}

/// Reads the bag directory `dir` (or the directory holding a given metadata.yaml).
pub fn read_bag(dir: &Path) -> Result<Bag, ReadError> {
    let dir = if dir.is_file() {
        dir.parent().unwrap_or(Path::new("."))
    } else {
        dir
    };
    let info = read_metadata(dir)?;
    let files: Vec<PathBuf> = info
        .relative_file_paths
        .iter()
        .map(|rel| {
            let name = Path::new(rel)
                .file_name()
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from(rel));
            dir.join(name)
        })
        .collect();
    let mut bag = Bag {
        dir: dir.to_path_buf(),
        info,
        channels: BTreeMap::new(),
        records: BTreeMap::new(),
        profile: String::new(),
        messages: Vec::new(),
    };
    for path in &files {
        read_mcap(path, &mut bag)?;
    }
    Ok(bag)
}

/// An I/O error on `path`.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReadError {
    let path = path.to_path_buf();
    move |source| ReadError::Io { path, source }
}

/// The bag's metadata.yaml in `dir`; only MCAP storage is read.
fn read_metadata(dir: &Path) -> Result<BagInformation, ReadError> {
    let meta_path = dir.join("metadata.yaml");
    let text = std::fs::read_to_string(&meta_path).map_err(io_error(&meta_path))?;
    let meta: MetadataFile = serde_yaml_ng::from_str(&text).map_err(|e| ReadError::Metadata {
        path: meta_path.clone(),
        reason: e.to_string(),
    })?;
    let info = meta.rosbag2_bagfile_information;
    if info.storage_identifier != "mcap" {
        return Err(ReadError::Storage {
            path: meta_path,
            storage: info.storage_identifier,
        });
    }
    Ok(info)
}

/// Appends one MCAP file's header profile, metadata records, channels and messages to
/// `bag`.
fn read_mcap(path: &Path, bag: &mut Bag) -> Result<(), ReadError> {
    let bytes = std::fs::read(path).map_err(io_error(path))?;
    let err = |source| ReadError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    for record in mcap::read::LinearReader::new(&bytes).map_err(err)? {
        match record.map_err(err)? {
            mcap::records::Record::Header(h) => bag.profile = h.profile,
            mcap::records::Record::Metadata(m) => {
                bag.records.insert(m.name, m.metadata);
            }
            _ => {}
        }
    }
    for m in mcap::MessageStream::new(&bytes).map_err(err)? {
        let m = m.map_err(err)?;
        let schema = m.channel.schema.as_ref();
        let type_name = schema.map(|s| s.name.clone()).unwrap_or_default();
        bag.channels
            .entry(m.channel.id)
            .or_insert_with(|| bag_channel(&m.channel));
        bag.messages.push(BagMessage {
            topic: m.channel.topic.clone(),
            type_name,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: m.data.into_owned(),
        });
    }
    // Channels without messages are only in the summary.
    if let Some(summary) = mcap::Summary::read(&bytes).map_err(err)? {
        for (id, c) in &summary.channels {
            bag.channels.entry(*id).or_insert_with(|| bag_channel(c));
        }
    }
    Ok(())
}

/// A channel as the bag lists it (its schema's name, encoding and text; empty without).
fn bag_channel(c: &mcap::Channel) -> BagChannel {
    let schema = c.schema.as_ref();
    BagChannel {
        topic: c.topic.clone(),
        type_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
        message_encoding: c.message_encoding.clone(),
        schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
        schema: schema
            .map(|s| String::from_utf8_lossy(&s.data).into_owned())
            .unwrap_or_default(),
        metadata: c.metadata.clone(),
    }
}
