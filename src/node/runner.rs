//! The `hopper_actuator` ROS 2 node: jump commands in, paced state streams and a result
//! out, the precharge optimiser as a service, parameters through [`ParameterServer`].
//!
//! Everything runs as futures joined in one task, so nothing needs to be `Send`; the
//! physics runs on tokio's blocking pool so the node keeps answering during a jump.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::{pin_mut, StreamExt};
use ros2_client::action::GoalEndStatus;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::ros2::LogLevel;
use ros2_client::{
    Context, MessageTypeName, Name, NodeLoggingHandle, NodeName, NodeOptions, Publisher,
    QosProfile, RosoutRaw, Server, ServiceMapping, ServiceTypeName, Subscription,
};
use tokio::sync::mpsc;
use tokio::time::Instant;

use super::action::{GoalFeedback, HopEndpoints, RunStats, StopCause};
use super::live::LiveEndpoints;
use super::parameters::ParameterServer;
use super::recording::{Note, RecordConfig, Recorder, TopicNames};
use super::reply::{ReaderWait, ReplyGate};
use super::robot::RobotTopics;
use super::ros_args::{domain_id_from_env, NameKind, NodeIdentity, RosArgs, Severity};
use crate::actuator::{
    Actuator, ActuatorError, HopReport, JumpRequest, JumpRun, SimulatedActuator,
};
use crate::config::{spec, ParamValue, Settings};
use crate::hop::HopSample;
use crate::interfaces::messages::*;
use crate::jump::SimOptions;
use crate::optimize::{optimal_precharge_for_leg, OptimizeOptions};

/// Default node name.
pub const NODE_NAME: &str = "hopper_actuator";

pub use crate::interfaces::messages::STATE_DEPTH;

/// State topics: reliable, volatile, keep_last(STATE_DEPTH). A full send window waits
/// up to 1 s for acknowledgements before a sample is reported as not sent.
pub fn state_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_secs(1)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: STATE_DEPTH })
}

/// `~/jump_result`: reliable, transient_local, keep_last(1): late joiners get the last.
pub fn result_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_secs(1)))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `~/jump` subscription: reliable, volatile, keep_last(10).
pub fn command_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Services: as rclcpp's default (reliable, volatile, keep_last(10)).
pub fn service_qos() -> QosProfile {
    command_qos()
}

/// Everything the command line and environment decide before the node starts.
#[derive(Debug, Clone)]
pub struct NodeConfig {
    pub args: RosArgs,
    pub identity: NodeIdentity,
    pub settings: Settings,
    pub domain_id: u16,
    pub log_level: Severity,
}

impl NodeConfig {
    /// From the arguments after the program name. User (non-ROS) arguments are left in
    /// `args.user_args` for the caller.
    pub fn from_args<I, S>(args: I) -> Result<Self, String>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let args = RosArgs::parse(args)?;
        let identity = args.identity(NODE_NAME, "/");
        let settings = args.settings(&identity.fully_qualified_name())?;
        // A record.path that cannot take a bag is refused here, as rclcpp refuses an
        // invalid override (the node exits with status 2).
        super::recording::prepare_path(&settings.node.record_path)?;
        let domain_id = domain_id_from_env()?;
        let log_level = args.log_level_for(&identity.logger_name(), &identity.name);
        Ok(NodeConfig {
            args,
            identity,
            settings,
            domain_id,
            log_level,
        })
    }
}

/// "jump N is not recorded" lines at most per wall-clock second (the rest counted), as a
/// live run's hop lines (src/node/live.rs).
const UNRECORDED_LINES_PER_SECOND: u32 = 5;

/// Writes log lines to stderr (rclcpp's console format) and to `/rosout`.
pub struct Logger {
    rosout: Option<NodeLoggingHandle>,
    name: String,
    min: Severity,
    stdout: bool,
    /// Records the `/rosout` lines (and, through [`HopperNode`], every topic).
    pub(super) recorder: Arc<Recorder>,
    /// The "jump N is not recorded" lines, as many a second as a live run's hop lines.
    pub(super) unrecorded: Mutex<super::throttle::Throttle>,
}

impl Logger {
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

/// An accepted jump command (or `~/hop` goal) with the settings it runs with.
pub(super) struct Job {
    pub(super) request: JumpRequest,
    pub(super) settings: Settings,
    /// The goal it runs for, with its feedback pacing (`None`: a `~/jump` command).
    pub(super) goal: Option<GoalFeedback>,
}

/// What the publication of a run did.
struct Published {
    /// The JumpResults of the hops done.
    results: Vec<JumpResult>,
    /// Stopped early: why, at which simulated time (s).
    stopped: Option<(StopCause, f64)>,
    /// The last state published.
    last: Option<HopSample>,
}

/// The node's endpoints and state.
pub struct HopperNode {
    pub(super) identity: NodeIdentity,
    pub(super) log: Logger,
    settings: Arc<Mutex<Settings>>,
    actuator: Arc<dyn Actuator>,
    params: ParameterServer,
    jump_sub: Subscription<JumpCommand>,
    pressures: Publisher<Pressures>,
    flows: Publisher<Flows>,
    piston: Publisher<PistonState>,
    result: Publisher<JumpResult>,
    optimize: Server<OptimizePrechargeRequest, OptimizePrechargeResponse>,
    pub(super) gate: ReplyGate,
    pub(super) busy: AtomicBool,
    pub(super) jumps_done: AtomicU32,
    /// control.source external: the live run's endpoints (src/node/live.rs).
    pub(super) live: LiveEndpoints,
    /// robot_description, joint_states, tf (src/node/robot.rs).
    robot: RobotTopics,
    /// ~/hop, ~/stop, /diagnostics (src/node/action.rs).
    pub(super) hop: HopEndpoints,
}

pub(super) fn ros_name(
    identity: &NodeIdentity,
    name: &str,
    kind: NameKind,
) -> Result<(String, Name), String> {
    let full = identity.resolve(name, kind)?;
    let n = Name::parse(&full).map_err(|e| format!("name '{full}': {e}"))?;
    Ok((full, n))
}

/// The accumulator volume (m^3) an ~/optimize_precharge request optimises for: the
/// requested one, or the current accumulator.volume for 0; refused (with the reason)
/// outside accumulator.volume's range.
pub fn optimize_volume(settings: &Settings, requested: f64) -> Result<f64, String> {
    let volume = if requested == 0.0 {
        settings.actuator.accumulator.volume
    } else {
        requested
    };
    if let Some(vs) = spec("accumulator.volume") {
        if !(volume.is_finite() && volume >= vs.min && volume <= vs.max) {
            return Err(format!(
                "volume {volume} m^3 is out of range [{}, {}] m^3 (0 = the current accumulator.volume)",
                vs.min, vs.max
            ));
        }
    }
    Ok(volume)
}

impl HopperNode {
    /// Creates the endpoints on `node`.
    pub fn new(
        node: &mut ros2_client::Node,
        identity: NodeIdentity,
        settings: Arc<Mutex<Settings>>,
        log: Logger,
        actuator: Arc<dyn Actuator>,
        gate: ReplyGate,
    ) -> Result<Self, String> {
        let err = |what: &str, e: &dyn std::fmt::Display| format!("cannot create {what}: {e}");

        let topic = |node: &mut ros2_client::Node, name: &str, ty: &str, qos: &QosProfile| {
            let (full, n) = ros_name(&identity, name, NameKind::Topic)?;
            let t = node
                .create_topic(&n, MessageTypeName::new(PACKAGE, ty), qos)
                .map_err(|e| err(&full, &e))?;
            Ok::<_, String>((full, t))
        };
        let sq = state_qos();
        let (_, t) = topic(node, "~/pressures", "Pressures", &sq)?;
        let pressures = node
            .create_publisher(&t, None)
            .map_err(|e| err("~/pressures", &e))?;
        let (_, t) = topic(node, "~/flows", "Flows", &sq)?;
        let flows = node
            .create_publisher(&t, None)
            .map_err(|e| err("~/flows", &e))?;
        let (_, t) = topic(node, "~/piston_state", "PistonState", &sq)?;
        let piston = node
            .create_publisher(&t, None)
            .map_err(|e| err("~/piston_state", &e))?;
        let (_, t) = topic(node, "~/jump_result", "JumpResult", &result_qos())?;
        let result = node
            .create_publisher(&t, None)
            .map_err(|e| err("~/jump_result", &e))?;
        let (_, t) = topic(node, "~/jump", "JumpCommand", &command_qos())?;
        let jump_sub = node
            .create_subscription(&t, None)
            .map_err(|e| err("~/jump", &e))?;

        let (full, n) = ros_name(&identity, "~/optimize_precharge", NameKind::Service)?;
        let optimize = node
            .create_server(
                ServiceMapping::Enhanced,
                &n,
                &ServiceTypeName::new(PACKAGE, "OptimizePrecharge"),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| err(&full, &e))?;

        let live = {
            let now = match settings.lock() {
                Ok(s) => s.clone(),
                Err(p) => p.into_inner().clone(),
            };
            LiveEndpoints::new(node, &identity, &now)?
        };
        let robot = RobotTopics::new(node, &identity)?;
        let hop = HopEndpoints::new(node, &identity)?;
        let params = ParameterServer::new(node, Arc::clone(&settings), gate.clone())?;
        Ok(HopperNode {
            identity,
            log,
            settings,
            actuator,
            params,
            jump_sub,
            pressures,
            flows,
            piston,
            result,
            optimize,
            gate,
            busy: AtomicBool::new(false),
            jumps_done: AtomicU32::new(0),
            live,
            robot,
            hop,
        })
    }

    pub(super) fn snapshot(&self) -> Settings {
        match self.settings.lock() {
            Ok(s) => s.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    pub(super) fn header(&self) -> Header {
        Header::now(&self.identity.name)
    }

    /// Serves everything until the future is dropped.
    pub async fn serve(&self) {
        let (tx, rx) = mpsc::unbounded_channel();
        if let Err(e) = self.robot.describe().await {
            self.log.error(&format!("cannot publish the URDF: {e}"));
        }
        futures::join!(
            self.command_loop(tx.clone()),
            self.goal_loop(tx),
            self.cancel_loop(),
            self.stop_loop(),
            self.result_loop(),
            self.diagnostics_loop(),
            self.jump_loop(rx),
            self.optimize_loop(),
            self.params.serve(),
            self.live_loop(),
            self.reset_loop(),
            self.robot.hold_between_runs(
                || self.snapshot().node.joint_state_rate_hz,
                || !self.live.active.load(Ordering::SeqCst),
                || self.header().stamp,
                |j, t| self.log.notes(self.log.recorder.robot(j, t, true)),
                |errors| self
                    .log
                    .warn(&format!("cannot publish: {}", errors.join("; "))),
            )
        );
    }

    pub(super) async fn publish_result(&self, r: JumpResult) {
        self.log.notes(self.log.recorder.result(&r));
        if let Err(e) = self.result.async_publish(r).await {
            self.log
                .error(&format!("cannot publish on ~/jump_result: {e:?}"));
        }
    }

    async fn refuse(&self, reason: String) {
        self.count_refusal(&reason);
        self.log.warn(&format!("jump command refused: {reason}"));
        self.publish_result(JumpResult::refused(&reason, self.header()))
            .await;
    }

    async fn command_loop(&self, jobs: mpsc::UnboundedSender<Job>) {
        let stream = self.jump_sub.async_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            let cmd = match item {
                Ok((cmd, _info)) => cmd,
                Err(e) => {
                    // The reader has already moved past the bad sample.
                    self.log.warn(&format!(
                        "skipped a ~/jump message that could not be read: {e}"
                    ));
                    continue;
                }
            };
            self.log.debug(&format!("jump command: {cmd:?}"));
            self.record_command(&cmd);
            let (request, settings) =
                match self.admit(cmd.mode, cmd.target, cmd.hops, cmd.auto_precharge) {
                    Ok(a) => a,
                    Err(reason) => {
                        self.refuse(reason).await;
                        continue;
                    }
                };
            let job = Job {
                request,
                settings,
                goal: None,
            };
            if jobs.send(job).is_err() {
                self.busy.store(false, Ordering::SeqCst);
                return;
            }
        }
    }

    /// The queue rule of `~/jump` and `~/hop` (src/node/action.rs): a command is run
    /// only when nothing runs and its fields make sense; then the node is busy until
    /// its run is over. The reason otherwise.
    pub(super) fn admit(
        &self,
        mode: u8,
        target: f64,
        hops: u32,
        auto_precharge: bool,
    ) -> Result<(JumpRequest, Settings), String> {
        if self.live.active.load(Ordering::SeqCst) {
            return Err(
                "control.source is external: the valve follows ~/valve_command (set \
                 control.source to internal and call ~/reset to use ~/jump or ~/hop)"
                    .into(),
            );
        }
        if self.busy.load(Ordering::SeqCst) {
            let running = self.jumps_done.load(Ordering::SeqCst) + 1;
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

    /// Applies the current record.* settings (a changed path starts a new bag) and
    /// records the command. A jump that is not recorded is said at its result.
    fn record_command(&self, cmd: &JumpCommand) {
        let rec = &self.log.recorder;
        self.log
            .notes(rec.configure(&RecordConfig::from(&self.snapshot().node)));
        self.log.notes(rec.command(cmd));
    }

    async fn jump_loop(&self, mut jobs: mpsc::UnboundedReceiver<Job>) {
        while let Some(job) = jobs.recv().await {
            self.run_jump(job).await;
            self.busy.store(false, Ordering::SeqCst);
        }
    }

    async fn run_jump(&self, mut job: Job) {
        self.hop.stopper.begin();
        let actuator = Arc::clone(&self.actuator);
        let settings = job.settings.clone();
        let request = job.request;
        let outcome = tokio::task::spawn_blocking(move || actuator.jump(&settings, &request))
            .await
            .unwrap_or_else(|e| {
                Err(ActuatorError::Failed(format!(
                    "the simulation task failed: {e}"
                )))
            });
        let run = match outcome {
            Ok(r) => r,
            Err(e) => {
                let reason = format!("the jump cannot be run: {e}");
                if let ActuatorError::Refused(_) = e {
                    self.refuse(reason.clone()).await;
                } else {
                    // An admissible command whose run failed: an error, not a refusal
                    // (it is not counted as one on /diagnostics).
                    self.log.error(&reason);
                    self.publish_result(JumpResult::refused(&reason, self.header()))
                        .await;
                }
                self.hop
                    .stopper
                    .finish(&format!("nothing to stop: {reason}"));
                if let Some(goal) = job.goal {
                    let outcome = HopOutcome {
                        success: false,
                        message: reason,
                        hops: Vec::new(),
                    };
                    self.finish_goal(goal.handle, GoalEndStatus::Aborted, outcome);
                }
                return;
            }
        };
        let jump_id = self.jumps_done.load(Ordering::SeqCst) + 1;
        let published = self.publish_run(run, &mut job, jump_id).await;
        self.jumps_done.store(jump_id, Ordering::SeqCst);
        let done = published.results.len();
        let message = match published.stopped {
            Some((cause, t)) => {
                let by = match cause {
                    StopCause::Cancel => "cancelled",
                    StopCause::Service => "stopped by ~/stop",
                };
                let rest = published.last.map_or(String::new(), |s| {
                    format!(
                        "; at rest at t = {:.4} s, x = {:.4} m, height {:.4} m, valve closed",
                        s.sample.time, s.sample.position, s.height
                    )
                });
                format!(
                    "jump {jump_id} {by} at t = {t:.4} s: {done} of {} hop(s) done{rest}",
                    request.hops
                )
            }
            None => format!("jump {jump_id}: {done} of {} hop(s) done", request.hops),
        };
        if published.stopped.is_some() {
            self.log.info(&message);
        }
        self.hop.stopper.finish(&message);
        if let Some(goal) = job.goal {
            let status = match published.stopped {
                None => GoalEndStatus::Succeeded,
                Some((StopCause::Cancel, _)) => GoalEndStatus::Canceled,
                Some((StopCause::Service, _)) => GoalEndStatus::Aborted,
            };
            let outcome = HopOutcome {
                success: published.stopped.is_none(),
                message,
                hops: published.results,
            };
            self.finish_goal(goal.handle, status, outcome);
        }
    }

    /// Publishes each sample at `start + time / rtf` (absolute deadlines: no drift), and
    /// each hop's JumpResult right after that hop's last sample; rtf = 0 publishes as fast
    /// as the writers take them. A stop (cancel, ~/stop) between two samples replaces the
    /// rest of the run by its safe stop from the simulated time reached
    /// ([`Actuator::stop`]), published on the same clock.
    async fn publish_run(&self, mut run: JumpRun, job: &mut Job, jump_id: u32) -> Published {
        let rtf = job.settings.node.real_time_factor;
        let request = job.request;
        let start = Instant::now();
        let mut failures = 0usize;
        let mut first_error = None;
        let mut next_hop = 0usize;
        let mut out = Published {
            results: Vec::new(),
            stopped: None,
            last: None,
        };
        let mut stats = RunStats {
            jump_id,
            ..RunStats::default()
        };
        let mut k = 0usize;
        while k < run.trace.len() {
            if out.stopped.is_none() {
                if let Some(cause) = self.hop.stopper.requested() {
                    // Simulated time reached: the replay clock, not before what is out.
                    let published = out.last.map_or(0.0, |s| s.sample.time);
                    let clock = if rtf > 0.0 {
                        start.elapsed().as_secs_f64() * rtf
                    } else {
                        published
                    };
                    let t_stop = clock.max(published);
                    run = self.stopped_run(run, job, t_stop).await;
                    out.stopped = Some((cause, t_stop));
                    stats.stopped = true;
                    // Go on after the last sample out (the stop's trace is the same
                    // before t_stop).
                    k = run.trace.partition_point(|s| s.sample.time <= published);
                    if out.last.is_none() {
                        k = 0;
                    }
                    continue;
                }
            }
            let s = run.trace[k];
            // Hops whose samples are all out (none for a hop with no samples of its own).
            while next_hop < run.hops.len() && run.hops[next_hop].samples.end <= k {
                let r = self
                    .publish_hop(&run.hops[next_hop], &request, jump_id)
                    .await;
                stats.hop(&r);
                out.results.push(r);
                next_hop += 1;
            }
            let deadline =
                (rtf > 0.0).then(|| start + Duration::from_secs_f64(s.sample.time / rtf));
            match deadline {
                Some(d) if d > Instant::now() => tokio::time::sleep_until(d).await,
                // Behind schedule or unpaced: let the other loops run now and then.
                _ if k % 64 == 63 => tokio::task::yield_now().await,
                _ => {}
            }
            for e in self.publish_sample(&s, jump_id, &self.header()).await {
                failures += 1;
                first_error.get_or_insert(e);
            }
            stats.sample(&s);
            if let Some(goal) = job.goal.as_mut() {
                self.feedback(goal, &s, jump_id, next_hop as u32 + 1).await;
            }
            out.last = Some(s);
            k += 1;
        }
        for h in &run.hops[next_hop..] {
            let r = self.publish_hop(h, &request, jump_id).await;
            stats.hop(&r);
            out.results.push(r);
        }
        *self
            .hop
            .stats
            .last_run
            .lock()
            .unwrap_or_else(|p| p.into_inner()) = Some(stats);
        if let Some(e) = first_error {
            self.log.error(&format!(
                "jump {jump_id}: {failures} state messages not sent; first: {e}"
            ));
        }
        out
    }

    /// `run` stopped safely at `t_stop` (the engine's continuation; the run to the end of
    /// the current hop if that fails).
    async fn stopped_run(&self, run: JumpRun, job: &Job, t_stop: f64) -> JumpRun {
        let actuator = Arc::clone(&self.actuator);
        let settings = job.settings.clone();
        let request = job.request;
        let t0 = std::time::Instant::now();
        let (run, outcome) = tokio::task::spawn_blocking(move || {
            let stopped = actuator.stop(&settings, &request, &run, t_stop);
            (run, stopped)
        })
        .await
        .unwrap_or_else(|e| {
            (
                JumpRun {
                    trace: Vec::new(),
                    hops: Vec::new(),
                },
                Err(ActuatorError::Failed(format!("the stop task failed: {e}"))),
            )
        });
        match outcome {
            Ok(stopped) => {
                self.log.debug(&format!(
                    "safe stop at t = {t_stop:.4} s computed in {:.1} ms",
                    t0.elapsed().as_secs_f64() * 1e3
                ));
                stopped
            }
            Err(e) => {
                self.log.error(&format!(
                    "the safe stop at t = {t_stop:.4} s could not be simulated ({e}); \
                     the run ends with the current hop"
                ));
                run.until_hop_end(t_stop)
            }
        }
    }

    /// The three state messages of one sample, recorded and published; what was not sent.
    pub(super) async fn publish_sample(
        &self,
        s: &HopSample,
        jump_id: u32,
        header: &Header,
    ) -> Vec<String> {
        let (p, f, x) = hop_state_messages(s, jump_id, header);
        self.log.notes(self.log.recorder.state(&p, &f, &x));
        let results = [
            self.pressures
                .async_publish(p)
                .await
                .err()
                .map(|e| format!("pressures: {e:?}")),
            self.flows
                .async_publish(f)
                .await
                .err()
                .map(|e| format!("flows: {e:?}")),
            self.piston
                .async_publish(x)
                .await
                .err()
                .map(|e| format!("piston_state: {e:?}")),
        ];
        let mut errors: Vec<String> = results.into_iter().flatten().collect();
        let rate = self.snapshot().node.joint_state_rate_hz;
        let record = |j: &_, t: &_| self.log.notes(self.log.recorder.robot(j, t, false));
        errors.extend(self.robot.publish(s, header.stamp, rate, record).await);
        errors
    }

    async fn publish_hop(
        &self,
        hop: &HopReport,
        request: &JumpRequest,
        jump_id: u32,
    ) -> JumpResult {
        let result = JumpResult::from_hop(hop, request, jump_id, self.header());
        self.log.info(&result.message);
        self.publish_result(result.clone()).await;
        result
    }

    async fn optimize_loop(&self) {
        let stream = self.optimize.receive_request_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            match item {
                Ok((id, req)) => {
                    let resp = self.optimize_precharge(req).await;
                    let (wait, sent) = self.gate.send(&self.optimize, id, resp).await;
                    if wait == ReaderWait::TimedOut {
                        self.log.warn(&format!(
                            "~/optimize_precharge: the client's reply reader was not \
                             discovered within {} s; replied anyway, it may not arrive",
                            self.gate.wait_limit().as_secs_f64()
                        ));
                    }
                    if let Err(e) = sent {
                        self.log
                            .error(&format!("cannot answer ~/optimize_precharge: {e}"));
                    }
                }
                Err(e) => self.log.warn(&format!(
                    "skipped an ~/optimize_precharge request that could not be read: {e}"
                )),
            }
        }
    }

    async fn optimize_precharge(&self, req: OptimizePrechargeRequest) -> OptimizePrechargeResponse {
        let fail = |message: String| OptimizePrechargeResponse {
            success: false,
            message,
            ..Default::default()
        };
        let settings = self.snapshot();
        let volume = match optimize_volume(&settings, req.volume) {
            Ok(v) => v,
            Err(reason) => {
                self.log
                    .warn(&format!("~/optimize_precharge refused: {reason}"));
                return fail(reason);
            }
        };
        let base = settings.actuator;
        let leg = settings.leg;
        let outcome = tokio::task::spawn_blocking(move || {
            optimal_precharge_for_leg(
                &base,
                &leg,
                volume,
                &SimOptions::default(),
                &OptimizeOptions::default(),
            )
        })
        .await;
        let opt = match outcome {
            Ok(Ok(o)) => o,
            Ok(Err(e)) => {
                self.log.warn(&format!("~/optimize_precharge failed: {e}"));
                return fail(format!("optimisation failed: {e}"));
            }
            Err(e) => return fail(format!("the optimisation task failed: {e}")),
        };
        let mut resp = OptimizePrechargeResponse {
            success: true,
            message: format!(
                "optimal precharge {:.2} bar for {:.1} mL: E_k {:.2} J, v {:.4} m/s, amplification {:.3}",
                opt.optimal_precharge / 1e5,
                volume * 1e6,
                opt.kinetic_energy,
                opt.takeoff_velocity,
                opt.work_amplification
            ),
            optimal_precharge: opt.optimal_precharge,
            kinetic_energy: opt.kinetic_energy,
            work_amplification: opt.work_amplification,
        };
        if req.apply {
            let mut changes = vec![(
                "accumulator.precharge_pressure".to_string(),
                ParamValue::Double(opt.optimal_precharge),
            )];
            if req.volume != 0.0 {
                changes.push(("accumulator.volume".to_string(), ParamValue::Double(volume)));
            }
            changes.push(("accumulator.enabled".to_string(), ParamValue::Bool(true)));
            match self.params.set_internal(changes).await {
                Ok(()) => resp.message.push_str("; applied"),
                Err(reason) => {
                    resp.success = false;
                    resp.message = format!("{}; not applied: {reason}", resp.message);
                }
            }
        }
        if resp.success {
            self.log
                .info(&format!("~/optimize_precharge: {}", resp.message));
        } else {
            self.log
                .warn(&format!("~/optimize_precharge: {}", resp.message));
        }
        resp
    }
}

/// Installs the SIGINT and SIGTERM handlers at once (a signal from then on is held for
/// the returned future) and returns a future that waits for one and names it.
fn shutdown_signal() -> Result<impl std::future::Future<Output = &'static str>, String> {
    use tokio::signal::unix::{signal, SignalKind};
    let mut int =
        signal(SignalKind::interrupt()).map_err(|e| format!("cannot handle SIGINT: {e}"))?;
    let mut term =
        signal(SignalKind::terminate()).map_err(|e| format!("cannot handle SIGTERM: {e}"))?;
    Ok(async move {
        tokio::select! {
            _ = int.recv() => "SIGINT",
            _ = term.recv() => "SIGTERM",
        }
    })
}

fn describe(s: &Settings) -> String {
    let a = &s.actuator;
    let acc = if a.accumulator.enabled {
        format!(
            "accumulator {:.1} mL at {:.2} bar (n={})",
            a.accumulator.volume * 1e6,
            a.accumulator.precharge_pressure / 1e5,
            a.accumulator.polytropic_index
        )
    } else {
        "no accumulator".into()
    };
    format!(
        "supply {:.1} bar, load {} kg, piston {} mm / rod {} mm, stroke {} m, {acc}; \
         state_rate_hz {}, real_time_factor {}",
        a.supply_pressure / 1e5,
        a.load.mass,
        a.cylinder.piston_diameter * 1e3,
        a.cylinder.rod_diameter * 1e3,
        a.cylinder.stroke,
        s.node.state_rate_hz,
        s.node.real_time_factor
    )
}

/// Runs the node until SIGINT or SIGTERM, then tears it down so the DDS participant
/// announces its departure.
pub fn run(config: NodeConfig) -> Result<(), String> {
    // RustDDS's and ros2-client's own warnings and errors, on stderr beside the node's.
    super::dds_health::install_library_logger(&config.args);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    runtime.block_on(run_async(config))
}

async fn run_async(config: NodeConfig) -> Result<(), String> {
    // Handlers first, so an early signal is not fatal (an async fn would install them
    // only when first polled, after start-up: a SIGINT before that killed the process).
    let signal = shutdown_signal()?;
    pin_mut!(signal);
    let end_thread = super::dds_health::end_thread_hook()?;

    // The participant announces every endpoint's type hash (super::type_hash).
    let context =
        Context::from_domain_participant(super::type_hash::participant(config.domain_id)?)
            .map_err(|e| format!("cannot create the DDS participant: {e}"))?;
    let id = &config.identity;
    let node_name =
        NodeName::new(&id.namespace, &id.name).map_err(|e| format!("node name: {e}"))?;
    let mut node = context
        .new_node(
            node_name,
            NodeOptions::new()
                .enable_rosout(config.args.rosout_logs)
                .start_parameter_services(false),
        )
        .map_err(|e| format!("cannot create the node: {e:?}"))?;
    let recorder = Arc::new(Recorder::new(
        TopicNames::resolve(id)?,
        crate::record::BagOptions::default(),
    ));
    let log = Logger {
        rosout: config.args.rosout_logs.then(|| node.logging_handle()),
        name: id.logger_name(),
        min: config.log_level,
        stdout: config.args.stdout_logs,
        recorder: Arc::clone(&recorder),
        unrecorded: Mutex::new(super::throttle::Throttle::new(UNRECORDED_LINES_PER_SECOND)),
    };
    let settings = Arc::new(Mutex::new(config.settings.clone()));
    let actuator: Arc<dyn Actuator> = Arc::new(SimulatedActuator::default());
    let gate = ReplyGate::new(context.domain_participant());
    let hopper = HopperNode::new(&mut node, id.clone(), settings, log, actuator, gate)?;
    hopper
        .log
        .notes(recorder.configure(&RecordConfig::from(&config.settings.node)));
    let spinner = node
        .spinner()
        .map_err(|e| format!("cannot start the node's spinner: {e}"))?;

    hopper.log.info(&format!(
        "{} started on ROS_DOMAIN_ID {}: {}",
        id.fully_qualified_name(),
        config.domain_id,
        describe(&config.settings)
    ));
    // A node whose DDS threads have died must not look alive (super::dds_health).
    let participant = context.domain_participant();
    let liveness = participant.thread_liveness();
    let dds = super::dds_health::watch(liveness.clone());
    if let Some(thread) = end_thread {
        hopper.log.warn(&format!(
            "{}: ending {thread} (test hook)",
            super::dds_health::END_THREAD_ENV
        ));
        participant.end_thread_for_test(thread);
    }
    drop(participant);

    let outcome = tokio::select! {
        name = &mut signal => Ok(format!("{name} received, shutting down")),
        r = spinner.spin() => Err(format!("the node's spinner stopped: {r:?}")),
        _ = hopper.serve() => Err("the node's loops ended".to_string()),
        reason = dds => Err(reason),
    };
    let outcome = match outcome {
        Err(e) => Err(super::dds_health::explain(&liveness, e).await),
        ok => ok,
    };
    match &outcome {
        Ok(msg) => hopper.log.info(msg),
        Err(msg) => hopper.log.error(msg),
    }
    // The bag is complete before the node goes: summary, footer, metadata.yaml.
    hopper.log.notes(recorder.finish());
    // A bag an error left unfinished: one ERROR, and a failed exit.
    let unfinished = recorder.unfinished();
    for (dir, why) in &unfinished {
        hopper.log.error(&format!(
            "the bag {} could not be finished ({why}); `{}` makes it readable by every reader",
            dir.display(),
            super::recording::recover_command(dir)
        ));
    }
    if super::dds_health::failure(&liveness).is_some() {
        // A dead participant has nothing to say goodbye with: its drop would only log an
        // error for every endpoint it can no longer remove. The process exits next.
        std::mem::forget(hopper);
        std::mem::forget(node);
        std::mem::forget(context);
    } else {
        // Endpoints, then the node, then the participant: RustDDS sends its goodbyes on
        // drop.
        drop(hopper);
        drop(node);
        drop(context);
    }
    outcome.map(|_| ())?;
    if unfinished.is_empty() {
        Ok(())
    } else {
        // Already said in the ERROR above: an empty message exits 1 without repeating it.
        Err(String::new())
    }
}
