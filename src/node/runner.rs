//! The `hopper_actuator` ROS 2 node: jump commands in, paced state streams and a result
//! out, the precharge optimiser as a service, parameters through [`ParameterServer`].
//!
//! The node is made of parts that each own their endpoints and state; this file builds
//! them and runs their loops. Everything runs as futures joined in one task, so nothing
//! needs to be `Send`; the physics runs on tokio's blocking pool so the node keeps
//! answering during a jump.

use std::sync::{Arc, Mutex};

use futures::pin_mut;
use ros2_client::{Context, NodeName, NodeOptions};
use tokio::sync::mpsc;

use super::action::HopAction;
use super::common::{Common, Logger};
use super::diagnostics::{Diagnostics, Stats};
use super::jumps::JumpCommands;
use super::live_bridge::LiveBridge;
use super::parameters::ParameterServer;
use super::recording::{RecordConfig, Recorder, TopicNames};
use super::reply::ReplyGate;
use super::ros_args::{domain_id_from_env, NodeIdentity, RosArgs, Severity};
use super::state::StateTopics;
use crate::params::table::Settings;
use crate::scenario::actuator::{Actuator, SimulatedActuator};

/// Default node name.
pub const NODE_NAME: &str = "hopper_actuator";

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

/// The node's parts: each owns its endpoints and state, and shares [`Common`].
pub struct HopperNode {
    common: Arc<Common>,
    /// `~/pressures`, `~/flows`, `~/piston_state`, `~/jump_result`, robot topics.
    state: Arc<StateTopics>,
    /// `~/jump`, `~/optimize_precharge`, the jump loop (src/node/jumps.rs).
    jumps: JumpCommands,
    /// control.source external: `~/valve_command`, `/clock`, `~/reset` (src/node/live_bridge.rs).
    live: LiveBridge,
    /// `~/hop`, `~/stop` (src/node/action.rs).
    hop: HopAction,
    /// `/diagnostics` (src/node/diagnostics.rs).
    diagnostics: Diagnostics,
    /// The rcl_interfaces parameter services (src/node/parameters.rs).
    params: ParameterServer,
}

impl HopperNode {
    /// Creates the parts and their endpoints on `node`.
    pub fn new(
        node: &mut ros2_client::Node,
        identity: NodeIdentity,
        settings: Arc<Mutex<Settings>>,
        log: Logger,
        actuator: Arc<dyn Actuator>,
        gate: ReplyGate,
    ) -> Result<Self, String> {
        let common = Arc::new(Common::new(
            identity,
            log,
            Arc::clone(&settings),
            gate.clone(),
        ));
        let stats = Arc::new(Stats::default());
        let state = Arc::new(StateTopics::new(node, Arc::clone(&common))?);
        let jumps = JumpCommands::new(
            node,
            Arc::clone(&common),
            Arc::clone(&stats),
            Arc::clone(&state),
            actuator,
        )?;
        let live = LiveBridge::new(node, Arc::clone(&common), Arc::clone(&state))?;
        let hop = HopAction::new(node, Arc::clone(&common), Arc::clone(&stats))?;
        let diagnostics = Diagnostics::new(node, Arc::clone(&common), stats)?;
        let params = ParameterServer::new(node, settings, gate)?;
        Ok(HopperNode {
            common,
            state,
            jumps,
            live,
            hop,
            diagnostics,
            params,
        })
    }

    pub fn log(&self) -> &Logger {
        self.common.log()
    }

    /// Serves everything until the future is dropped.
    pub async fn serve(&self) {
        let (tx, rx) = mpsc::unbounded_channel();
        self.state.describe_robot().await;
        futures::join!(
            self.jumps.command_loop(tx.clone()),
            self.hop.goal_loop(tx),
            self.hop.cancel_loop(),
            self.hop.stop_loop(),
            self.hop.result_loop(),
            self.diagnostics.serve(),
            self.jumps.jump_loop(rx, &self.hop),
            self.jumps.optimize_loop(&self.params),
            self.params.serve(),
            self.live.live_loop(),
            self.live.reset_loop(),
            self.state.hold_robot_between_runs(),
            super::memory::trim_loop(),
        );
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
    let mut node = create_node(&context, &config)?;
    let recorder = Arc::new(Recorder::new(
        TopicNames::resolve(id)?,
        crate::record::BagOptions::default(),
    ));
    let log = Logger::new(
        config.args.rosout_logs.then(|| node.logging_handle()),
        id.logger_name(),
        config.log_level,
        config.args.stdout_logs,
        Arc::clone(&recorder),
    );
    let settings = Arc::new(Mutex::new(config.settings.clone()));
    let actuator: Arc<dyn Actuator> = Arc::new(SimulatedActuator::default());
    let gate = ReplyGate::new(context.domain_participant());
    let hopper = HopperNode::new(&mut node, id.clone(), settings, log, actuator, gate)?;
    hopper
        .log()
        .notes(recorder.configure(&RecordConfig::from(&config.settings.node)));
    let spinner = node
        .spinner()
        .map_err(|e| format!("cannot start the node's spinner: {e}"))?;

    hopper.log().info(&format!(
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
        hopper.log().warn(&format!(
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
        Ok(msg) => hopper.log().info(msg),
        Err(msg) => hopper.log().error(msg),
    }
    let finished = finish_bag(&hopper, &recorder);
    let dead = super::dds_health::failure(&liveness).is_some();
    close(hopper, node, context, dead);
    outcome.map(|_| ())?;
    finished
}

/// The node `config` names, on `context`, with `/rosout` as `config` says (its
/// parameter services are the node's own, src/node/parameters.rs).
fn create_node(context: &Context, config: &NodeConfig) -> Result<ros2_client::Node, String> {
    let id = &config.identity;
    let node_name =
        NodeName::new(&id.namespace, &id.name).map_err(|e| format!("node name: {e}"))?;
    context
        .new_node(
            node_name,
            NodeOptions::new()
                .enable_rosout(config.args.rosout_logs)
                .start_parameter_services(false),
        )
        .map_err(|e| format!("cannot create the node: {e:?}"))
}

/// The bag is complete before the node goes: summary, footer, metadata.yaml. A bag an
/// error left unfinished: one ERROR, and a failed exit (an empty message: it exits 1
/// without repeating the ERROR).
fn finish_bag(hopper: &HopperNode, recorder: &Recorder) -> Result<(), String> {
    hopper.log().notes(recorder.finish());
    let unfinished = recorder.unfinished();
    for (dir, why) in &unfinished {
        hopper.log().error(&format!(
            "the bag {} could not be finished ({why}); `{}` makes it readable by every reader",
            dir.display(),
            super::recording::recover_command(dir)
        ));
    }
    if unfinished.is_empty() {
        Ok(())
    } else {
        Err(String::new())
    }
}

/// Tears the node down: endpoints, then the node, then the participant (RustDDS sends
/// its goodbyes on drop). A `dead` participant has nothing to say goodbye with: its drop
/// would only log an error for every endpoint it can no longer remove, so nothing is
/// dropped (the process exits next).
fn close(hopper: HopperNode, node: ros2_client::Node, context: Context, dead: bool) {
    if dead {
        std::mem::forget(hopper);
        std::mem::forget(node);
        std::mem::forget(context);
    } else {
        drop(hopper);
        drop(node);
        drop(context);
    }
}
