//! The `hopper_actuator` ROS 2 node: jump commands in, paced state streams and a result
//! out, the precharge optimiser as a service, parameters through [`ParameterServer`].
//!
//! Everything runs as futures joined in one task, so nothing needs to be `Send`; the
//! physics runs on tokio's blocking pool so the node keeps answering during a jump.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::{pin_mut, StreamExt};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::ros2::LogLevel;
use ros2_client::{
    Context, MessageTypeName, Name, NodeLoggingHandle, NodeName, NodeOptions, Publisher,
    QosProfile, RosoutRaw, Server, ServiceMapping, ServiceTypeName, Subscription,
};
use tokio::sync::mpsc;
use tokio::time::Instant;

use super::live::LiveEndpoints;
use super::messages::*;
use super::parameters::ParameterServer;
use super::recording::{Note, RecordConfig, Recorder, TopicNames};
use super::reply::{ReaderWait, ReplyGate};
use super::robot::RobotTopics;
use super::ros_args::{domain_id_from_env, NameKind, NodeIdentity, RosArgs, Severity};
use crate::actuator::{Actuator, HopReport, JumpRequest, JumpRun, SimulatedActuator};
use crate::config::{spec, ParamValue, Settings};
use crate::hop::HopSample;
use crate::jump::SimOptions;
use crate::optimize::{optimal_precharge_for_leg, OptimizeOptions};

/// Default node name.
pub const NODE_NAME: &str = "hopper_actuator";

pub use super::messages::STATE_DEPTH;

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

/// Writes log lines to stderr (rclcpp's console format) and to `/rosout`.
pub struct Logger {
    rosout: Option<NodeLoggingHandle>,
    name: String,
    min: Severity,
    stdout: bool,
    /// Records the `/rosout` lines (and, through [`HopperNode`], every topic).
    pub(super) recorder: Arc<Recorder>,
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
                Note::Failed(_) => self.error(&n.to_string()),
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

/// An accepted jump command with the settings it runs with.
struct Job {
    request: JumpRequest,
    settings: Settings,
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
    busy: AtomicBool,
    pub(super) jumps_done: AtomicU32,
    /// control.source external: the live run's endpoints (src/node/live.rs).
    pub(super) live: LiveEndpoints,
    /// robot_description, joint_states, tf (src/node/robot.rs).
    robot: RobotTopics,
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
            self.command_loop(tx),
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
            if self.live.active.load(Ordering::SeqCst) {
                self.refuse(
                    "control.source is external: the valve follows ~/valve_command (set \
                     control.source to internal and call ~/reset to use ~/jump)"
                        .into(),
                )
                .await;
                continue;
            }
            if self.busy.load(Ordering::SeqCst) {
                let running = self.jumps_done.load(Ordering::SeqCst) + 1;
                self.refuse(format!(
                    "a jump is running (jump {running}); wait for its JumpResult before sending another"
                ))
                .await;
                continue;
            }
            let settings = self.snapshot();
            let request = match JumpRequest::new(
                cmd.mode,
                cmd.target,
                cmd.hops,
                cmd.auto_precharge,
                settings.node.state_rate_hz,
            ) {
                Ok(r) => r,
                Err(reason) => {
                    self.refuse(reason).await;
                    continue;
                }
            };
            self.busy.store(true, Ordering::SeqCst);
            if jobs.send(Job { request, settings }).is_err() {
                self.busy.store(false, Ordering::SeqCst);
                return;
            }
        }
    }

    /// Applies the current record.* settings (a changed path starts a new bag), records
    /// the command, and says when a requested recording is off.
    fn record_command(&self, cmd: &JumpCommand) {
        let rec = &self.log.recorder;
        self.log
            .notes(rec.configure(&RecordConfig::from(&self.snapshot().node)));
        if let Some(reason) = rec.failure() {
            self.log
                .warn(&format!("this jump is not recorded: {reason}"));
        }
        self.log.notes(rec.command(cmd));
    }

    async fn jump_loop(&self, mut jobs: mpsc::UnboundedReceiver<Job>) {
        while let Some(job) = jobs.recv().await {
            self.run_jump(job).await;
            self.busy.store(false, Ordering::SeqCst);
        }
    }

    async fn run_jump(&self, job: Job) {
        let actuator = Arc::clone(&self.actuator);
        let settings = job.settings.clone();
        let request = job.request;
        let outcome = tokio::task::spawn_blocking(move || actuator.jump(&settings, &request))
            .await
            .unwrap_or_else(|e| Err(format!("the simulation task failed: {e}")));
        let run = match outcome {
            Ok(r) => r,
            Err(reason) => {
                self.refuse(format!("the jump cannot be run: {reason}"))
                    .await;
                return;
            }
        };
        let jump_id = self.jumps_done.load(Ordering::SeqCst) + 1;
        self.publish_run(&run, &request, jump_id, job.settings.node.real_time_factor)
            .await;
        self.jumps_done.store(jump_id, Ordering::SeqCst);
    }

    /// Publishes each sample at `start + time / rtf` (absolute deadlines: no drift), and
    /// each hop's JumpResult right after that hop's last sample; rtf = 0 publishes as fast
    /// as the writers take them.
    async fn publish_run(&self, run: &JumpRun, request: &JumpRequest, jump_id: u32, rtf: f64) {
        let start = Instant::now();
        let mut failures = 0usize;
        let mut first_error = None;
        let mut next_hop = 0usize;
        for (k, s) in run.trace.iter().enumerate() {
            // Hops whose samples are all out (none for a hop with no samples of its own).
            while next_hop < run.hops.len() && run.hops[next_hop].samples.end <= k {
                self.publish_hop(&run.hops[next_hop], request, jump_id)
                    .await;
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
            for e in self.publish_sample(s, jump_id, &self.header()).await {
                failures += 1;
                first_error.get_or_insert(e);
            }
        }
        for h in &run.hops[next_hop..] {
            self.publish_hop(h, request, jump_id).await;
        }
        if let Some(e) = first_error {
            self.log.error(&format!(
                "jump {jump_id}: {failures} state messages not sent; first: {e}"
            ));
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

    async fn publish_hop(&self, hop: &HopReport, request: &JumpRequest, jump_id: u32) {
        let result = JumpResult::from_hop(hop, request, jump_id, self.header());
        self.log.info(&result.message);
        self.publish_result(result).await;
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

/// Waits for SIGINT or SIGTERM and names it.
async fn shutdown_signal() -> Result<&'static str, String> {
    use tokio::signal::unix::{signal, SignalKind};
    let mut int =
        signal(SignalKind::interrupt()).map_err(|e| format!("cannot handle SIGINT: {e}"))?;
    let mut term =
        signal(SignalKind::terminate()).map_err(|e| format!("cannot handle SIGTERM: {e}"))?;
    Ok(tokio::select! {
        _ = int.recv() => "SIGINT",
        _ = term.recv() => "SIGTERM",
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
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    runtime.block_on(run_async(config))
}

async fn run_async(config: NodeConfig) -> Result<(), String> {
    // Handlers first, so an early signal is not fatal.
    let signal = shutdown_signal();
    pin_mut!(signal);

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

    let outcome = tokio::select! {
        s = &mut signal => s.map(|name| format!("{name} received, shutting down")),
        r = spinner.spin() => Err(format!("the node's spinner stopped: {r:?}")),
        _ = hopper.serve() => Err("the node's loops ended".to_string()),
    };
    match &outcome {
        Ok(msg) => hopper.log.info(msg),
        Err(msg) => hopper.log.error(msg),
    }
    // The bag is complete before the node goes: summary, footer, metadata.yaml.
    hopper.log.notes(recorder.finish());
    // Endpoints, then the node, then the participant: RustDDS sends its goodbyes on drop.
    drop(hopper);
    drop(node);
    drop(context);
    outcome.map(|_| ())
}
