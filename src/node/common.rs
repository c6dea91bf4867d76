//! What the node's parts share (each holds an `Arc` of [`Common`] from the joiner,
//! src/node/runner.rs): the node's identity and [`Logger`], the settings, the reply gate,
//! and the run state of the queue rule (busy, jumps done, live run active). Also the
//! [`Job`] that `~/jump` and `~/hop` hand to the jump loop. Depends on no part.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::{pin_mut, StreamExt};
use ros2_client::action::ExecutingGoalHandle;
use ros2_client::ros2::LogLevel;
use ros2_client::{NodeLoggingHandle, RosoutRaw, Server};
use tokio::time::Instant;

use super::recording::{Note, RecordConfig, Recorder};
use super::reply::ReplyGate;
use super::ros_args::{NodeIdentity, Severity};
use super::throttle::Throttle;
use crate::interfaces::messages::{Header, HopGoal, TriggerRequest, TriggerResponse};
use crate::params::table::Settings;
use crate::scenario::actuator::JumpRequest;

/// "jump N is not recorded" lines at most per wall-clock second (the rest counted), as a
/// live run's hop lines (src/node/live_bridge.rs).
const UNRECORDED_LINES_PER_SECOND: u32 = 5;

/// Writes log lines to stderr (rclcpp's console format) and to `/rosout`.
pub struct Logger {
    rosout: Option<NodeLoggingHandle>,
    name: String,
    min: Severity,
    stdout: bool,
    /// Records the `/rosout` lines (and, through the node's parts, every topic).
    recorder: Arc<Recorder>,
    /// The "jump N is not recorded" lines, as many a second as a live run's hop lines.
    unrecorded: Mutex<Throttle>,
}

impl Logger {
    /// Lines of `min` and above as `name`, to stderr when `stdout`, to `/rosout` through
    /// `rosout`, recorded by `recorder`.
    pub fn new(
        rosout: Option<NodeLoggingHandle>,
        name: String,
        min: Severity,
        stdout: bool,
        recorder: Arc<Recorder>,
    ) -> Self {
        Logger {
            rosout,
            name,
            min,
            stdout,
            recorder,
            unrecorded: Mutex::new(Throttle::new(UNRECORDED_LINES_PER_SECOND)),
        }
    }

    /// The node's recorder.
    pub fn recorder(&self) -> &Recorder {
        &self.recorder
    }

    pub fn log(&self, severity: Severity, msg: &str) {
        if severity < self.min {
            return;
        }
        if self.stdout {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            eprintln!(
                "[{}] [{}.{:09}] [{}]: {msg}",
                severity.as_str(),
                now.as_secs(),
                now.subsec_nanos(),
                self.name
            );
        }
        if let Some(h) = &self.rosout {
            let level = match severity {
                Severity::Debug => LogLevel::Debug,
                Severity::Info => LogLevel::Info,
                Severity::Warn => LogLevel::Warn,
                Severity::Error => LogLevel::Error,
                Severity::Fatal => LogLevel::Fatal,
            };
            // The line as rosout_raw publishes it, recorded first.
            let line = ros2_client::log::Log {
                stamp: ros2_client::builtin_interfaces::Time::now(),
                level: level as u8,
                name: self.name.clone(),
                msg: msg.to_string(),
                file: file!().to_string(),
                function: String::new(),
                line: line!(),
            };
            let notes = self.recorder.log(&line);
            h.rosout_raw(
                line.stamp,
                level,
                &line.name,
                &line.msg,
                &line.file,
                &line.function,
                line.line,
            );
            self.notes(notes);
        }
    }
    /// Logs what happened to the recording (after the recorder's lock is released; a
    /// failure has switched recording off, so this cannot recurse further).
    pub fn notes(&self, notes: Vec<Note>) {
        for n in notes {
            match n {
                Note::Failed { .. } => self.error(&n.to_string()),
                Note::NotRecorded { .. } => {
                    let line = self
                        .unrecorded
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .line(std::time::Instant::now(), &n.to_string());
                    if let Some(line) = line {
                        self.warn(&line);
                    }
                }
                _ => self.info(&n.to_string()),
            }
        }
    }

    pub fn debug(&self, msg: &str) {
        self.log(Severity::Debug, msg)
    }
    pub fn info(&self, msg: &str) {
        self.log(Severity::Info, msg)
    }
    pub fn warn(&self, msg: &str) {
        self.log(Severity::Warn, msg)
    }
    pub fn error(&self, msg: &str) {
        self.log(Severity::Error, msg)
    }
}

/// Feedback of the running goal, paced on the wall clock.
pub struct GoalFeedback {
    handle: ExecutingGoalHandle<HopGoal>,
    period: Duration,
    next: Instant,
}

impl GoalFeedback {
    /// Feedback for `handle` every `period`, the first one due now.
    pub fn new(handle: ExecutingGoalHandle<HopGoal>, period: Duration) -> Self {
        GoalFeedback {
            handle,
            period,
            next: Instant::now(),
        }
    }

    pub fn handle(&self) -> ExecutingGoalHandle<HopGoal> {
        self.handle
    }

    /// Whether a feedback message is due now (then the next one is a period on).
    pub fn due(&mut self) -> bool {
        let now = Instant::now();
        if now < self.next {
            return false;
        }
        self.next += self.period;
        if self.next < now {
            // Behind (a slow stop computation): the rate restarts from now.
            self.next = now + self.period;
        }
        true
    }
}

/// An accepted jump command (or `~/hop` goal) with the settings it runs with.
pub struct Job {
    request: JumpRequest,
    settings: Settings,
    /// The goal it runs for, with its feedback pacing (`None`: a `~/jump` command).
    goal: Option<GoalFeedback>,
}

impl Job {
    pub fn new(request: JumpRequest, settings: Settings, goal: Option<GoalFeedback>) -> Self {
        Job {
            request,
            settings,
            goal,
        }
    }
    pub fn request(&self) -> JumpRequest {
        self.request
    }
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    pub fn goal_mut(&mut self) -> Option<&mut GoalFeedback> {
        self.goal.as_mut()
    }
    pub fn into_goal(self) -> Option<GoalFeedback> {
        self.goal
    }
}

/// The node's identity, logger, settings and run state, shared by its parts.
pub struct Common {
    identity: NodeIdentity,
    log: Logger,
    settings: Arc<Mutex<Settings>>,
    gate: ReplyGate,
    /// A jump (or goal) has been admitted and its run is not over.
    busy: AtomicBool,
    /// Jumps and live runs done (the last id given).
    jumps_done: AtomicU32,
    /// The live run drives the valve (jump commands are refused meanwhile).
    live: AtomicBool,
    /// The live run's watchdog has closed the valve (for /diagnostics).
    tripped: AtomicBool,
}

impl Common {
    pub fn new(
        identity: NodeIdentity,
        log: Logger,
        settings: Arc<Mutex<Settings>>,
        gate: ReplyGate,
    ) -> Self {
        Common {
            identity,
            log,
            settings,
            gate,
            busy: AtomicBool::new(false),
            jumps_done: AtomicU32::new(0),
            live: AtomicBool::new(false),
            tripped: AtomicBool::new(false),
        }
    }

    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }
    pub fn log(&self) -> &Logger {
        &self.log
    }
    /// Service replies wait for the client's reply reader (src/node/reply.rs).
    pub fn gate(&self) -> &ReplyGate {
        &self.gate
    }

    /// The settings now.
    pub fn snapshot(&self) -> Settings {
        match self.settings.lock() {
            Ok(s) => s.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    /// A header stamped with the wall clock now, framed by the node's name.
    pub fn header(&self) -> Header {
        Header::now(&self.identity.name)
    }

    /// Applies the current record.* settings (a changed path starts a new bag).
    pub fn configure_recorder(&self) {
        let config = RecordConfig::from(&self.snapshot().node);
        self.log.notes(self.log.recorder().configure(&config));
    }

    /// The queue rule of `~/jump` and `~/hop` (src/node/action.rs): a command is run
    /// only when nothing runs and its fields make sense; then the node is busy until
    /// its run is over ([`Common::run_over`]). The reason otherwise.
    pub fn admit(
        &self,
        mode: u8,
        target: f64,
        hops: u32,
        auto_precharge: bool,
    ) -> Result<(JumpRequest, Settings), String> {
        if self.is_live() {
            return Err(
                "control.source is external: the valve follows ~/valve_command (set \
                 control.source to internal and call ~/reset to use ~/jump or ~/hop)"
                    .into(),
            );
        }
        if self.is_busy() {
            let running = self.jumps_done() + 1;
            return Err(format!(
                "a jump is running (jump {running}); wait for its result (or call ~/stop) \
                 before sending another"
            ));
        }
        let settings = self.snapshot();
        let request = JumpRequest::new(
            mode,
            target,
            hops,
            auto_precharge,
            settings.node.state_rate_hz,
        )?;
        self.busy.store(true, Ordering::SeqCst);
        Ok((request, settings))
    }

    /// The admitted run is over (or never started): the next command can run.
    pub fn run_over(&self) {
        self.busy.store(false, Ordering::SeqCst);
    }
    pub fn is_busy(&self) -> bool {
        self.busy.load(Ordering::SeqCst)
    }

    /// Jumps and live runs done: the id of the last one.
    pub fn jumps_done(&self) -> u32 {
        self.jumps_done.load(Ordering::SeqCst)
    }
    pub fn set_jumps_done(&self, id: u32) {
        self.jumps_done.store(id, Ordering::SeqCst);
    }

    /// control.source external: the live run drives the valve.
    pub fn is_live(&self) -> bool {
        self.live.load(Ordering::SeqCst)
    }
    pub fn set_live(&self, active: bool) {
        self.live.store(active, Ordering::SeqCst);
    }
    /// The live run's watchdog has closed the valve (or opened it again).
    pub fn set_tripped(&self, tripped: bool) {
        self.tripped.store(tripped, Ordering::SeqCst);
    }

    /// The watchdog's state, for /diagnostics.
    pub fn watchdog_state(&self) -> &'static str {
        if !self.is_live() {
            "inactive (control.source internal)"
        } else if self.tripped.load(Ordering::SeqCst) {
            "tripped: no ~/valve_command, valve closed"
        } else {
            "ok: the valve follows ~/valve_command"
        }
    }

    /// Answers each request of a std_srvs/srv/Trigger service `name` with `answer`'s
    /// response, once the client's reply reader is known (src/node/reply.rs).
    pub async fn serve_trigger<F, Fut>(
        &self,
        server: &Server<TriggerRequest, TriggerResponse>,
        name: &str,
        mut answer: F,
    ) where
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = TriggerResponse>,
    {
        let stream = server.receive_request_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            let (id, _req) = match item {
                Ok(r) => r,
                Err(e) => {
                    self.log.warn(&format!(
                        "skipped a {name} request that could not be read: {e}"
                    ));
                    continue;
                }
            };
            let resp = answer().await;
            let (_, sent) = self.gate.send(server, id, resp).await;
            if let Err(e) = sent {
                self.log.error(&format!("cannot answer {name}: {e}"));
            }
        }
    }
}
