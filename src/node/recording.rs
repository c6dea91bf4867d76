//! The node's own recorder (`record.path`, `record.split_per_jump`): every message the
//! node publishes or receives on `~/jump`, `~/pressures`, `~/flows`, `~/piston_state`,
//! `~/jump_result`, its own `/rosout` lines, and the robot topics `joint_states` and `tf`
//! (with `robot_description`, the URDF, written once at the start of each bag, as
//! `ros2 bag record` gets the latched topic), in order, stamped with the publish time.
//!
//! - `record.path` empty: off. Otherwise it is the bag directory (as `ros2 bag record -o`),
//!   created by the node; it must not exist yet or be empty.
//! - `record.split_per_jump`: `record.path` holds one bag per jump, `jump_0001`, ...; a
//!   bag opens with a jump command and closes after that jump's (last hop's) JumpResult. What is
//!   published between jumps (log lines, refusals) goes into the next jump's bag, with
//!   its own time; what is left after the last jump is not recorded.
//!
//! - `record.max_bag_size` (bytes), `record.max_bag_duration` (s): rosbag2's bag
//!   splitting, 0 = off; the bag's files are `<name>_0.mcap`, `<name>_1.mcap`, ...
//! - `record.sync`: fsync at every flush (power loss), not only when a file closes.
//!
//! Durability: a JumpResult is written and flushed to the OS (its chunk closed) before
//! the node publishes it, so a killed node has every answered jump in the file, readable
//! by a streaming reader and, after `hopper_sim bag recover`, by every reader. Idle
//! streams are flushed every 2 s ([`BagOptions::flush_interval`]).
//!
//! A failure (full disk) switches recording off and is handed back once as a message for
//! the caller to log, naming the cause and which jumps the bag keeps; every later jump
//! gets a [`Note::NotRecorded`]; the node keeps running jumps. A bag that could not be
//! finished is remembered ([`Recorder::unfinished`]) for the shutdown. [`prepare_path`]
//! refuses an unusable `record.path` where it is given. Setting `record.path` to a new
//! value starts over.
//!
//! Calls take a `&self` and a short lock; the bytes are the wire bytes (see
//! [`crate::record::cdr`]). Nothing here logs, so the logger can record its own lines.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use ros2_client::log::Log;
use serde::Serialize;

use super::robot::{JointState, StringMsg, TfMessage, URDF};
use super::ros_args::{NameKind, NodeIdentity};
use crate::interfaces::messages::{
    Flows, JumpCommand, JumpResult, PistonState, Pressures, STATE_DEPTH,
};
use crate::params::table::NodeSettings;
use crate::record::cdr::to_cdr;
use crate::record::schemas::{FLOWS, JUMP_COMMAND, JUMP_RESULT, LOG, PISTON_STATE, PRESSURES};

/// The robot topics' types (src/node/robot.rs).
const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
const STRING: &str = "std_msgs/msg/String";
use crate::record::{now_ns, BagOptions, BagWriter, OfferedQos, RecordError, INFINITE};

/// What the settings ask for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordConfig {
    /// Bag directory (or directory of bags when split); empty = off.
    pub path: String,
    pub split_per_jump: bool,
    /// rosbag2's split limits: bytes and seconds per file, 0 = no split.
    pub max_bag_size: u64,
    pub max_bag_duration: f64,
    /// fsync at every flush.
    pub sync: bool,
}

impl From<&NodeSettings> for RecordConfig {
    fn from(s: &NodeSettings) -> Self {
        RecordConfig {
            path: s.record_path.clone(),
            split_per_jump: s.record_split_per_jump,
            max_bag_size: s.record_max_bag_size as u64,
            max_bag_duration: s.record_max_bag_duration,
            sync: s.record_sync,
        }
    }
}

impl RecordConfig {
    /// Whether `other` records to the same place in the same way (only the limits differ).
    fn same_bags(&self, other: &RecordConfig) -> bool {
        self.path == other.path && self.split_per_jump == other.split_per_jump
    }

    fn apply_to(&self, options: &mut BagOptions) {
        options.max_bag_size = self.max_bag_size;
        options.max_bag_duration = Duration::from_secs_f64(self.max_bag_duration.max(0.0));
        options.sync = self.sync;
    }
}

/// The command that finishes a bag a killed node left behind.
pub fn recover_command(dir: &Path) -> String {
    format!("hopper_sim bag recover {}", dir.display())
}

/// Checks that `path` can take a new bag (or, with `record.split_per_jump`, new bags):
/// it is created if it does not exist; an existing one must be an empty directory the
/// node can write to. Checked by creating the directory and a file in it, where the
/// path is given (at start, and at a `ros2 param set`), not at the first write. The
/// reason names the path and what is wrong; empty = recording off, always fine.
pub fn prepare_path(path: &str) -> Result<(), String> {
    if path.is_empty() {
        return Ok(());
    }
    let dir = Path::new(path);
    let unwritable = |e: std::io::Error| format!("record.path '{path}' is not writable: {e}");
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "record.path '{path}' is a file, not a directory: give a new or empty \
                 directory for the bag"
            ))
        }
        Ok(_) => {
            let mut entries = std::fs::read_dir(dir).map_err(unwritable)?;
            if entries.next().is_some() {
                let unfinished = crate::record::recover::unfinished_files(dir);
                if dir.join("metadata.yaml").exists() && !unfinished.is_empty() {
                    return Err(format!(
                        "record.path '{path}' holds a bag that was not finished (its node \
                         was killed); `{}` finishes it. Record to a new directory",
                        recover_command(dir)
                    ));
                }
                return Err(format!(
                    "record.path '{path}' exists and is not empty: the node records only \
                     into a new or empty directory"
                ));
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::create_dir_all(dir).map_err(unwritable)?;
        }
        Err(e) => return Err(unwritable(e)),
    }
    // Writable: a file can be made in it (a read-only mount lets the directory exist).
    let probe = dir.join(format!(".hopper_write_check_{}", std::process::id()));
    std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(unwritable)?;
    std::fs::remove_file(&probe).map_err(unwritable)?;
    Ok(())
}

/// Fully resolved names of the recorded topics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicNames {
    pub jump: String,
    pub pressures: String,
    pub flows: String,
    pub piston_state: String,
    pub jump_result: String,
    pub rosout: String,
    pub joint_states: String,
    pub tf: String,
    pub robot_description: String,
}

impl TopicNames {
    /// The node's topics after namespace and remapping.
    pub fn resolve(identity: &NodeIdentity) -> Result<Self, String> {
        let r = |n: &str| identity.resolve(n, NameKind::Topic);
        Ok(TopicNames {
            jump: r("~/jump")?,
            pressures: r("~/pressures")?,
            flows: r("~/flows")?,
            piston_state: r("~/piston_state")?,
            jump_result: r("~/jump_result")?,
            rosout: "/rosout".into(),
            joint_states: r("joint_states")?,
            tf: r("tf")?,
            robot_description: r("robot_description")?,
        })
    }
}

/// The channels of one open bag.
struct Session {
    bag: BagWriter,
    jump: u16,
    pressures: u16,
    flows: u16,
    piston: u16,
    result: u16,
    rosout: u16,
    joints: u16,
    tf: u16,
    /// robot_description, and whether the URDF is in the bag yet (it goes first, at the
    /// time of the bag's first message).
    description: u16,
    described: bool,
}

/// Chooses a message's channel in a session.
type Pick = fn(&Session) -> u16;

/// Most messages held between two jumps in split mode (then the oldest are dropped).
const PENDING_MAX: usize = 10_000;

#[derive(Default)]
struct State {
    config: RecordConfig,
    session: Option<Session>,
    /// Split mode: bags finished so far (the next is `jump_{n+1}`).
    bags_done: u32,
    /// Split mode: messages between two jumps, for the next bag: (channel picker, time, bytes).
    pending: Vec<(Pick, u64, Vec<u8>)>,
    /// Last timestamp written: the bag's times never step back with the wall clock.
    last_ns: u64,
    /// Recording stopped by this error until reconfigured.
    failed: Option<String>,
    /// Where the single (unsplit) bag went; it is not reopened after finishing.
    used_single: bool,
    /// The options bags open with (the node's, with the record.* limits).
    options: BagOptions,
    /// First and last jump whose JumpResult is durable in the bag (split: whose bag is
    /// finished), for the failure message.
    kept: Option<(u32, u32)>,
    /// Bags stopped by an error before they were finished: (directory, why).
    unfinished: Vec<(PathBuf, String)>,
}

/// What happened to a bag, for the log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Note {
    Started(PathBuf),
    Finished {
        dir: PathBuf,
        messages: u64,
    },
    /// Recording stopped (an ERROR): why, and what the bag keeps.
    Failed {
        reason: String,
        kept: String,
    },
    /// A jump's result that is not in a bag (a WARN, one per jump).
    NotRecorded {
        jump_id: u32,
        reason: String,
    },
}

impl Note {
    /// Whether the note is an error or a warning (else information).
    pub fn is_problem(&self) -> bool {
        matches!(self, Note::Failed { .. } | Note::NotRecorded { .. })
    }
}

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Note::Started(d) => write!(f, "recording to the bag {}", d.display()),
            Note::Finished { dir, messages } => {
                write!(f, "bag {} finished: {messages} messages", dir.display())
            }
            Note::Failed { reason, kept } => write!(
                f,
                "recording stopped: {reason}; {kept}, later jumps are not recorded (jumps go on)"
            ),
            Note::NotRecorded { jump_id, reason } => {
                write!(f, "jump {jump_id} is not recorded: {reason}")
            }
        }
    }
}

/// "jumps 1-2 are in the bag" and the like.
fn kept_text(kept: Option<(u32, u32)>, split: bool) -> String {
    let what = if split { "complete bags" } else { "in the bag" };
    match kept {
        None if split => "no jump's bag is complete".into(),
        None => "no jump is in the bag".into(),
        Some((a, b)) if a == b => format!("jump {a} is {what}"),
        Some((a, b)) => format!("jumps {a}-{b} are {what}"),
    }
}

/// The node's recorder. Cheap when off: one atomic load per call.
pub struct Recorder {
    topics: TopicNames,
    /// The node's options; `record.*` limits go on top ([`RecordConfig::apply_to`]).
    options: BagOptions,
    active: AtomicBool,
    state: Mutex<State>,
}

fn state_qos() -> [OfferedQos; 1] {
    [OfferedQos::reliable_volatile(STATE_DEPTH as u32)]
}

impl Recorder {
    pub fn new(topics: TopicNames, options: BagOptions) -> Self {
        Recorder {
            topics,
            state: Mutex::new(State {
                options: options.clone(),
                ..State::default()
            }),
            options,
            active: AtomicBool::new(false),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        match self.state.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        }
    }

    /// Whether messages are being recorded (or will be, for split mode).
    pub fn is_active(&self) -> bool {
        self.active.load(Ordering::Relaxed)
    }

    /// Applies `config` if it differs from the current one: finishes the open bag and
    /// starts recording to the new path. Returns what to log.
    pub fn configure(&self, config: &RecordConfig) -> Vec<Note> {
        let mut st = self.lock();
        if st.config == *config {
            return Vec::new();
        }
        let mut options = self.options.clone();
        config.apply_to(&mut options);
        if st.config.same_bags(config) {
            // Only the limits changed: the open bag takes them from its next message.
            if let Some(s) = st.session.as_mut() {
                s.bag
                    .set_limits(options.max_bag_size, options.max_bag_duration, options.sync);
            }
            st.options = options;
            st.config = config.clone();
            return Vec::new();
        }
        let mut notes = self.close(&mut st);
        st.config = config.clone();
        st.options = options;
        st.failed = None;
        st.used_single = false;
        st.bags_done = 0;
        st.kept = None;
        st.pending.clear();
        if config.path.is_empty() {
            self.active.store(false, Ordering::Relaxed);
            return notes;
        }
        if config.split_per_jump {
            // The parent must be creatable now, so a bad path is reported at once.
            if let Err(e) = std::fs::create_dir_all(&config.path) {
                let e = RecordError::CreateDir {
                    path: PathBuf::from(&config.path),
                    source: e,
                };
                notes.push(self.stop(&mut st, e));
                return notes;
            }
            self.active.store(true, Ordering::Relaxed);
            return notes;
        }
        self.active.store(true, Ordering::Relaxed);
        if let Some(n) = self.ensure_open(&mut st) {
            notes.push(n);
        }
        notes
    }

    fn stop(&self, st: &mut State, e: RecordError) -> Note {
        st.failed = Some(e.to_string());
        if let Some(mut s) = st.session.take() {
            // A bag that failed is left as it is; one that is only being given up is finished.
            if let Err(why) = s.bag.finish() {
                st.unfinished
                    .push((s.bag.dir().to_path_buf(), failure_cause(&why, &e)));
            }
        }
        self.active.store(false, Ordering::Relaxed);
        Note::Failed {
            reason: e.to_string(),
            kept: kept_text(st.kept, st.config.split_per_jump),
        }
    }

    fn open(&self, dir: &Path, options: &BagOptions) -> Result<Session, RecordError> {
        let mut bag = BagWriter::create(dir, options.clone())?;
        let t = &self.topics;
        let sq = state_qos();
        let jump = bag.add_topic(&t.jump, JUMP_COMMAND, &[OfferedQos::reliable_volatile(10)])?;
        let pressures = bag.add_topic(&t.pressures, PRESSURES, &sq)?;
        let flows = bag.add_topic(&t.flows, FLOWS, &sq)?;
        let piston = bag.add_topic(&t.piston_state, PISTON_STATE, &sq)?;
        let result = bag.add_topic(
            &t.jump_result,
            JUMP_RESULT,
            &[OfferedQos::reliable_transient_local(1)],
        )?;
        // ros2-client's rosout writer: reliable, transient local, keep_last(1), lifespan 10 s.
        let rosout_qos = OfferedQos {
            deadline: Some(INFINITE),
            lifespan: Some((10, 0)),
            ..OfferedQos::reliable_transient_local(1)
        };
        let rosout = bag.add_topic(&t.rosout, LOG, &[rosout_qos])?;
        // The QoS of src/node/robot.rs (robot_state_publisher's and tf2's).
        let joints = bag.add_topic(
            &t.joint_states,
            JOINT_STATE,
            &[OfferedQos::reliable_volatile(10)],
        )?;
        let tf = bag.add_topic(&t.tf, TF_MESSAGE, &[OfferedQos::reliable_volatile(100)])?;
        let description = bag.add_topic(
            &t.robot_description,
            STRING,
            &[OfferedQos::reliable_transient_local(1)],
        )?;
        bag.flush()?;
        Ok(Session {
            bag,
            jump,
            pressures,
            flows,
            piston,
            result,
            rosout,
            joints,
            tf,
            description,
            described: false,
        })
    }

    /// Opens the bag messages go to, if none is open. Returns a note when it opened one
    /// or failed to.
    fn ensure_open(&self, st: &mut State) -> Option<Note> {
        if st.session.is_some() || st.failed.is_some() || st.config.path.is_empty() {
            return None;
        }
        let dir = if st.config.split_per_jump {
            Path::new(&st.config.path).join(format!("jump_{:04}", st.bags_done + 1))
        } else if st.used_single {
            return None;
        } else {
            PathBuf::from(&st.config.path)
        };
        match self.open(&dir, &st.options) {
            Ok(s) => {
                st.used_single = !st.config.split_per_jump;
                st.session = Some(s);
                Some(Note::Started(dir))
            }
            Err(e) => Some(self.stop(st, e)),
        }
    }

    fn close(&self, st: &mut State) -> Vec<Note> {
        let Some(mut s) = st.session.take() else {
            return Vec::new();
        };
        let dir = s.bag.dir().to_path_buf();
        match s.bag.finish() {
            Ok(info) => vec![Note::Finished {
                dir,
                messages: info.message_count,
            }],
            Err(e) => {
                st.failed = Some(e.to_string());
                st.unfinished.push((dir, e.to_string()));
                self.active.store(false, Ordering::Relaxed);
                vec![Note::Failed {
                    reason: e.to_string(),
                    kept: kept_text(st.kept, st.config.split_per_jump),
                }]
            }
        }
    }

    /// Writes messages to the open bag, each on the channel its function picks. In split
    /// mode a jump command (`opens`) starts the next bag, and messages with no bag open
    /// wait for it.
    fn write(&self, items: &[(Pick, &[u8])], opens: bool) -> Vec<Note> {
        let mut st = self.lock();
        let mut notes = Vec::new();
        if !st.config.split_per_jump || opens {
            notes.extend(self.ensure_open(&mut st));
        }
        let t = now_ns().max(st.last_ns);
        st.last_ns = t;
        if st.session.is_none() {
            if st.config.split_per_jump && st.failed.is_none() {
                if st.pending.len() + items.len() > PENDING_MAX {
                    st.pending.drain(..items.len());
                }
                st.pending
                    .extend(items.iter().map(|(pick, b)| (*pick, t, b.to_vec())));
            }
            return notes;
        }
        let pending = std::mem::take(&mut st.pending);
        let Some(s) = st.session.as_mut() else {
            return notes;
        };
        let urdf = if s.described {
            None
        } else {
            s.described = true;
            let t0 = pending.first().map_or(t, |p| p.1);
            match to_cdr(&StringMsg { data: URDF.into() }) {
                Ok(b) => Some((t0, b)),
                Err(e) => {
                    notes.push(self.stop(&mut st, e));
                    return notes;
                }
            }
        };
        let description = urdf
            .iter()
            .map(|(t0, b)| ((|s| s.description) as Pick, *t0, b.as_slice()));
        let earlier = pending
            .iter()
            .map(|(pick, t0, b)| (*pick, *t0, b.as_slice()));
        let now = items.iter().map(|(pick, b)| (*pick, t, *b));
        let failed = description
            .chain(earlier)
            .chain(now)
            .find_map(|(pick, t, bytes)| {
                let ch = pick(s);
                s.bag.write(ch, t, bytes).err()
            });
        if let Some(e) = failed {
            notes.push(self.stop(&mut st, e));
        }
        notes
    }

    fn encode<T: Serialize>(&self, v: &T, notes: &mut Vec<Note>) -> Option<Vec<u8>> {
        match to_cdr(v) {
            Ok(b) => Some(b),
            Err(e) => {
                let mut st = self.lock();
                notes.push(self.stop(&mut st, e));
                None
            }
        }
    }

    /// A command received on `~/jump`.
    pub fn command(&self, cmd: &JumpCommand) -> Vec<Note> {
        if !self.is_active() {
            return Vec::new();
        }
        let mut notes = Vec::new();
        let Some(b) = self.encode(cmd, &mut notes) else {
            return notes;
        };
        notes.extend(self.write(&[(|s| s.jump, b.as_slice())], true));
        notes
    }

    /// One sample's three state messages, about to be published.
    pub fn state(&self, p: &Pressures, f: &Flows, x: &PistonState) -> Vec<Note> {
        if !self.is_active() {
            return Vec::new();
        }
        let mut notes = Vec::new();
        let (Some(bp), Some(bf), Some(bx)) = (
            self.encode(p, &mut notes),
            self.encode(f, &mut notes),
            self.encode(x, &mut notes),
        ) else {
            return notes;
        };
        let items: [(Pick, &[u8]); 3] = [
            (|s| s.pressures, &bp),
            (|s| s.flows, &bf),
            (|s| s.piston, &bx),
        ];
        notes.extend(self.write(&items, false));
        notes
    }

    /// One sample's joint state and transforms, about to be published. `idle`: the pose
    /// repeated between runs, which in split mode goes only into a bag that is open (not
    /// held for the next jump's bag, which would fill with the wait before it).
    pub fn robot(&self, joint: &JointState, tf: &TfMessage, idle: bool) -> Vec<Note> {
        if !self.is_active() {
            return Vec::new();
        }
        if idle {
            let st = self.lock();
            if st.config.split_per_jump && st.session.is_none() {
                return Vec::new();
            }
        }
        let mut notes = Vec::new();
        let (Some(bj), Some(bt)) = (self.encode(joint, &mut notes), self.encode(tf, &mut notes))
        else {
            return notes;
        };
        let items: [(Pick, &[u8]); 2] = [(|s| s.joints, &bj), (|s| s.tf, &bt)];
        notes.extend(self.write(&items, false));
        notes
    }

    /// A JumpResult about to be published: written, and the bag flushed to the OS
    /// before this returns (in split mode the result of a jump's last hop finishes its
    /// bag), so the answered jump survives a killed node. A jump's last result that
    /// cannot be recorded gets a [`Note::NotRecorded`].
    pub fn result(&self, r: &JumpResult) -> Vec<Note> {
        let last_hop = r.hop >= r.hops.max(1);
        let answered = r.jump_id != 0 && last_hop;
        if !self.is_active() {
            let st = self.lock();
            return match (&st.failed, answered && !st.config.path.is_empty()) {
                (Some(reason), true) => vec![Note::NotRecorded {
                    jump_id: r.jump_id,
                    reason: format!("recording stopped at an earlier error: {reason}"),
                }],
                _ => Vec::new(),
            };
        }
        let mut notes = Vec::new();
        let Some(b) = self.encode(r, &mut notes) else {
            return notes;
        };
        notes.extend(self.write(&[(|s| s.result, b.as_slice())], false));
        let mut st = self.lock();
        let mut durable = false;
        if st.config.split_per_jump && answered && st.session.is_some() {
            let closed = self.close(&mut st);
            durable = closed.iter().all(|n| !n.is_problem());
            notes.extend(closed);
            st.bags_done += 1;
        } else if let Some(s) = st.session.as_mut() {
            // Each flush closes a chunk: one per jump (and per refusal) here; the split
            // limits bound the index the MCAP writer keeps for them.
            match s.bag.flush() {
                Ok(()) => durable = true,
                Err(e) => notes.push(self.stop(&mut st, e)),
            }
        }
        if answered {
            if durable {
                st.kept = Some(
                    st.kept
                        .map_or((r.jump_id, r.jump_id), |(a, _)| (a, r.jump_id)),
                );
            } else if let Some(reason) = &st.failed {
                notes.push(Note::NotRecorded {
                    jump_id: r.jump_id,
                    reason: reason.clone(),
                });
            }
        }
        notes
    }

    /// One of the node's own `/rosout` lines, about to be published.
    pub fn log(&self, l: &Log) -> Vec<Note> {
        if !self.is_active() {
            return Vec::new();
        }
        let mut notes = Vec::new();
        let Some(b) = self.encode(l, &mut notes) else {
            return notes;
        };
        notes.extend(self.write(&[(|s| s.rosout, b.as_slice())], false));
        notes
    }

    /// Finishes the open bag (shutdown: SIGINT/SIGTERM). Safe to call more than once.
    pub fn finish(&self) -> Vec<Note> {
        let mut st = self.lock();
        let notes = self.close(&mut st);
        st.used_single = true;
        st.pending.clear();
        self.active.store(false, Ordering::Relaxed);
        notes
    }

    /// Why recording is off although `record.path` asks for it.
    pub fn failure(&self) -> Option<String> {
        self.lock().failed.clone()
    }

    /// The bags an error stopped before they were finished, with the cause and what they
    /// keep: after a shutdown, what the node must report (and exit non-zero for).
    pub fn unfinished(&self) -> Vec<(PathBuf, String)> {
        let st = self.lock();
        let kept = kept_text(st.kept, st.config.split_per_jump);
        st.unfinished
            .iter()
            .map(|(d, why)| (d.clone(), format!("{why}; {kept}")))
            .collect()
    }

    /// The bag being written, if any.
    pub fn current_bag(&self) -> Option<PathBuf> {
        self.lock()
            .session
            .as_ref()
            .map(|s| s.bag.dir().to_path_buf())
    }
}

/// The cause of a bag's failure: the error that stopped it, unless finishing it failed
/// for another reason.
fn failure_cause(finish: &RecordError, cause: &RecordError) -> String {
    match finish {
        RecordError::Failed { .. } => cause.to_string(),
        other => other.to_string(),
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interfaces::messages::Header;
    use crate::record::cdr::from_cdr;
    use crate::record::read::read_bag;

    fn topics() -> TopicNames {
        TopicNames {
            jump: "/hopper_actuator/jump".into(),
            pressures: "/hopper_actuator/pressures".into(),
            flows: "/hopper_actuator/flows".into(),
            piston_state: "/hopper_actuator/piston_state".into(),
            jump_result: "/hopper_actuator/jump_result".into(),
            rosout: "/rosout".into(),
            joint_states: "/joint_states".into(),
            tf: "/tf".into(),
            robot_description: "/robot_description".into(),
        }
    }

    fn tmp(tag: &str) -> PathBuf {
        std::env::temp_dir().join(format!(
            "hopper_recording_{tag}_{}_{}",
            std::process::id(),
            now_ns()
        ))
    }

    /// A command, then for each hop its samples and its JumpResult.
    fn one_jump(rec: &Recorder, id: u32, samples: usize, hops: u32) {
        rec.command(&JumpCommand::default());
        for hop in 1..=hops {
            hop_samples(rec, id, samples);
            let r = JumpResult {
                header: Header::default(),
                jump_id: id,
                success: true,
                hop,
                hops,
                ..Default::default()
            };
            rec.result(&r);
        }
    }

    fn hop_samples(rec: &Recorder, id: u32, samples: usize) {
        for k in 0..samples {
            let p = Pressures {
                jump_id: id,
                time: k as f64 * 1e-3,
                chamber_a: k as f64,
                ..Default::default()
            };
            let f = Flows {
                jump_id: id,
                time: p.time,
                ..Default::default()
            };
            let x = PistonState {
                jump_id: id,
                time: p.time,
                ..Default::default()
            };
            assert!(rec.state(&p, &f, &x).is_empty());
        }
    }

    fn log_line(msg: &str) -> Log {
        Log {
            stamp: ros2_client::builtin_interfaces::Time::now(),
            level: 20,
            name: "hopper_actuator".into(),
            msg: msg.into(),
            file: String::new(),
            function: String::new(),
            line: 1,
        }
    }

    #[test]
    fn off_by_default_and_single_bag() {
        let dir = tmp("single");
        let rec = Recorder::new(topics(), BagOptions::default());
        assert!(!rec.is_active());
        assert!(rec.command(&JumpCommand::default()).is_empty());
        let notes = rec.configure(&RecordConfig {
            path: dir.to_string_lossy().into(),
            ..Default::default()
        });
        assert_eq!(notes, vec![Note::Started(dir.clone())]);
        one_jump(&rec, 1, 5, 1);
        one_jump(&rec, 2, 3, 1);
        rec.log(&log_line("hello"));
        let notes = rec.finish();
        assert_eq!(
            notes,
            vec![Note::Finished {
                dir: dir.clone(),
                messages: 1 + 2 + 3 * 8 + 2 + 1
            }]
        );
        assert!(rec.finish().is_empty());
        let bag = read_bag(&dir).unwrap();
        // The URDF first, then 2 commands, 8 samples of 3 messages, 2 results, 1 log line.
        assert_eq!(bag.info.message_count, 1 + 2 + 3 * 8 + 2 + 1);
        assert_eq!(bag.messages[0].topic, "/robot_description");
        let times: Vec<u64> = bag.messages.iter().map(|m| m.log_time).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
        let p: Vec<Pressures> = bag
            .on("/hopper_actuator/pressures")
            .map(|m| from_cdr(&m.data).unwrap())
            .collect();
        assert_eq!(
            p.iter()
                .map(|p| (p.jump_id, p.chamber_a))
                .collect::<Vec<_>>()[..6],
            [(1, 0.0), (1, 1.0), (1, 2.0), (1, 3.0), (1, 4.0), (2, 0.0)]
        );
        let l: Log = from_cdr(&bag.on("/rosout").next().unwrap().data).unwrap();
        assert_eq!(l.msg, "hello");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn robot_topics_are_recorded_and_idle_poses_only_into_an_open_bag() {
        use crate::node::robot::{robot_messages, Pose, StringMsg, TfMessage, URDF};
        let pose = Pose {
            extension: 0.03,
            height: 0.01,
            ..Pose::default()
        };
        let (j, tf) = robot_messages(&pose, ros2_client::builtin_interfaces::Time::ZERO);
        for split in [false, true] {
            let dir = tmp(if split { "robot_split" } else { "robot" });
            let rec = Recorder::new(topics(), BagOptions::default());
            rec.configure(&RecordConfig {
                path: dir.to_string_lossy().into(),
                split_per_jump: split,
                ..Default::default()
            });
            // Before any jump: an idle pose opens the single bag; in split mode no bag
            // is open, so it is not kept for the first jump's.
            assert!(rec.robot(&j, &tf, true).is_empty());
            rec.command(&JumpCommand::default());
            hop_samples(&rec, 1, 2);
            assert!(rec.robot(&j, &tf, false).is_empty());
            rec.result(&JumpResult {
                jump_id: 1,
                success: true,
                hop: 1,
                hops: 1,
                ..Default::default()
            });
            rec.finish();
            let bag = read_bag(&if split {
                dir.join("jump_0001")
            } else {
                dir.clone()
            })
            .unwrap();
            let on = |t: &str| bag.on(t).count();
            assert_eq!(on("/joint_states"), if split { 1 } else { 2 });
            assert_eq!(on("/tf"), on("/joint_states"));
            let d: StringMsg =
                from_cdr(&bag.on("/robot_description").next().unwrap().data).unwrap();
            assert_eq!((on("/robot_description"), d.data.as_str()), (1, URDF));
            let t: TfMessage = from_cdr(&bag.on("/tf").last().unwrap().data).unwrap();
            assert_eq!(t, tf);
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    /// A jump's result is flushed before the node publishes it: a copy of the bag taken
    /// right after (what a SIGKILL leaves) holds every answered jump, and recovers to a
    /// finished bag with exactly those messages.
    #[test]
    fn every_answered_jump_is_in_the_file_at_its_result() {
        use crate::output::bag_jumps::recorded_jumps;
        let dir = tmp("durable");
        let rec = Recorder::new(topics(), BagOptions::default());
        rec.configure(&RecordConfig {
            path: dir.to_string_lossy().into(),
            ..Default::default()
        });
        for id in 1..=3 {
            one_jump(&rec, id, 74, 1);
        }
        // The 4th is cut off mid-jump (its samples may or may not be in the file).
        rec.command(&JumpCommand::default());
        hop_samples(&rec, 4, 20);
        let killed = tmp("durable_killed");
        std::fs::create_dir_all(&killed).unwrap();
        for e in std::fs::read_dir(&dir).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), killed.join(e.file_name())).unwrap();
        }
        let r = crate::record::recover::recover(&killed).unwrap();
        assert!(r.repaired());
        let bag = read_bag(&killed).unwrap();
        let jumps = recorded_jumps(&bag).unwrap();
        assert_eq!(jumps.len(), 3);
        for (k, j) in jumps.iter().enumerate() {
            assert_eq!(j.jump_id, k as u32 + 1);
            assert_eq!(
                (
                    j.pressures.len(),
                    j.flows.len(),
                    j.piston.len(),
                    j.results.len()
                ),
                (74, 74, 74, 1)
            );
        }
        // URDF, 3 jumps of (command, 3 x 74 samples, result); the 4th jump's command and
        // samples came after the last flush.
        assert_eq!(bag.info.message_count, 1 + 3 * (1 + 3 * 74 + 1));
        rec.finish();
        assert_eq!(recorded_jumps(&read_bag(&dir).unwrap()).unwrap().len(), 4);
        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::remove_dir_all(&killed).unwrap();
    }

    /// A path that cannot take a bag is refused with its reason, before anything is
    /// recorded; a new one is created, an empty one taken.
    #[test]
    fn bad_paths_are_refused_where_given() {
        let root = tmp("paths");
        std::fs::create_dir_all(&root).unwrap();
        let p = |n: &str| root.join(n).to_string_lossy().into_owned();
        assert_eq!(prepare_path(""), Ok(()));
        assert_eq!(prepare_path(&p("new/bag")), Ok(()));
        assert!(root.join("new/bag").is_dir());
        assert_eq!(prepare_path(&p("new/bag")), Ok(()), "an empty directory");
        std::fs::write(root.join("file"), "x").unwrap();
        let e = prepare_path(&p("file")).unwrap_err();
        assert!(e.contains(&p("file")) && e.contains("is a file"), "{e}");
        let e = prepare_path(&p("file/bag")).unwrap_err();
        assert!(
            e.contains("is not writable") && e.contains("Not a directory"),
            "{e}"
        );
        std::fs::create_dir_all(root.join("busy")).unwrap();
        std::fs::write(root.join("busy/notes.txt"), "x").unwrap();
        let e = prepare_path(&p("busy")).unwrap_err();
        assert!(e.contains("exists and is not empty"), "{e}");
        let e = prepare_path("/proc/hopper_no_bag").unwrap_err();
        assert!(
            e.contains("/proc/hopper_no_bag") && e.contains("not writable"),
            "{e}"
        );
        // A bag a killed node left: the reason names the command that finishes it.
        let crashed = root.join("crashed");
        let rec = Recorder::new(topics(), BagOptions::default());
        rec.configure(&RecordConfig {
            path: crashed.to_string_lossy().into(),
            ..Default::default()
        });
        one_jump(&rec, 1, 3, 1);
        let killed = root.join("killed");
        std::fs::create_dir_all(&killed).unwrap();
        for e in std::fs::read_dir(&crashed).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), killed.join(e.file_name())).unwrap();
        }
        let e = prepare_path(&p("killed")).unwrap_err();
        assert!(
            e.contains(&format!("hopper_sim bag recover {}", p("killed"))),
            "{e}"
        );
        // A finished bag is only "not empty".
        rec.finish();
        let e = prepare_path(&p("crashed")).unwrap_err();
        assert!(e.contains("exists and is not empty"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// The split limits and fsync change an open bag without starting a new one.
    #[test]
    fn limits_apply_to_the_open_bag() {
        let dir = tmp("limits");
        let rec = Recorder::new(topics(), BagOptions::default());
        let mut config = RecordConfig {
            path: dir.to_string_lossy().into(),
            ..Default::default()
        };
        rec.configure(&config);
        one_jump(&rec, 1, 5, 1);
        config.max_bag_duration = 1e-9;
        config.sync = true;
        assert!(rec.configure(&config).is_empty());
        one_jump(&rec, 2, 5, 1);
        let notes = rec.finish();
        assert!(
            matches!(notes.as_slice(), [Note::Finished { .. }]),
            "{notes:?}"
        );
        let bag = read_bag(&dir).unwrap();
        assert!(
            bag.info.files.len() > 2,
            "{:?}",
            bag.info.relative_file_paths
        );
        assert_eq!(bag.info.message_count, 1 + 2 * (1 + 15 + 1));
        assert_eq!(bag.messages.len() as u64, bag.info.message_count);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn split_per_jump_and_failures() {
        let dir = tmp("split");
        let rec = Recorder::new(topics(), BagOptions::default());
        rec.configure(&RecordConfig {
            path: dir.to_string_lossy().into(),
            split_per_jump: true,
            ..Default::default()
        });
        // Nothing is open before the first command; a line logged now goes into jump 1's bag.
        assert!(rec.log(&log_line("before")).is_empty());
        assert!(!dir.join("jump_0001").exists());
        one_jump(&rec, 1, 4, 1);
        rec.log(&log_line("between"));
        // Two hops: the first hop's result does not close the bag.
        one_jump(&rec, 2, 2, 2);
        rec.log(&log_line("after"));
        rec.finish();
        let b1 = read_bag(&dir.join("jump_0001")).unwrap();
        let b2 = read_bag(&dir.join("jump_0002")).unwrap();
        assert_eq!(
            (b1.info.message_count, b2.info.message_count),
            (1 + 1 + 1 + 12 + 1, 1 + 1 + 1 + 2 * (6 + 1))
        );
        // Each bag starts with the URDF, at the time of its first message.
        for b in [&b1, &b2] {
            assert_eq!(b.messages[0].topic, "/robot_description");
            assert_eq!(b.messages[0].log_time, b.messages[1].log_time);
        }
        let first: Log = from_cdr(&b1.messages[1].data).unwrap();
        assert_eq!(first.msg, "before");
        assert_eq!(b1.messages[2].topic, "/hopper_actuator/jump");
        let between: Log = from_cdr(&b2.messages[1].data).unwrap();
        assert_eq!(between.msg, "between");
        assert!(b2
            .messages
            .windows(2)
            .all(|w| w[0].log_time <= w[1].log_time));
        assert!(!dir.join("jump_0003").exists());
        std::fs::remove_dir_all(&dir).unwrap();

        // Unwritable: reported once, then off; jumps (calls) go on.
        let rec = Recorder::new(topics(), BagOptions::default());
        let notes = rec.configure(&RecordConfig {
            path: "/proc/hopper_no_bag".into(),
            ..Default::default()
        });
        assert!(
            matches!(notes.as_slice(), [Note::Failed { reason, .. }] if reason.contains("/proc/hopper_no_bag")),
            "{notes:?}"
        );
        assert!(!rec.is_active());
        one_jump(&rec, 1, 2, 1);
        assert!(rec.finish().is_empty());
    }
}
