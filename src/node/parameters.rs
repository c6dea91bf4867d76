//! The node's ROS 2 parameter services, served like an rclcpp node serves them, over the
//! settings table of [`crate::params::table`].
//!
//! NOTE FOR THE NODE CODE (how to call this):
//! - Create the node with `NodeOptions::new().start_parameter_services(false)`. ros2-client
//!   starts its own parameter services by default (in `Node::spinner()`), under the same
//!   service names; two servers would both answer every request.
//! - `ParameterServer::new(&mut node, settings, gate)` reads the fully qualified node name
//!   from `node.fully_qualified_name()`; `gate` ([`ReplyGate`]) holds each reply until the
//!   client's reply reader is discovered.
//! - Run `serve()` for the node's lifetime (e.g. in the `select!`/`join!` of the main task,
//!   or a spawned task on an `Arc<ParameterServer>`). Its first act is the startup
//!   ParameterEvent listing every parameter in `new_parameters`.
//! - `set_internal` applies a batch all-or-none, like `set_parameters_atomically`.
//!
//! Behaviour (rclcpp's `ParameterService` + `NodeParameters`, with these choices):
//! - Declared parameters: every entry of [`table::PARAMETERS`] plus `use_sim_time`, which
//!   every rclcpp node has. This node has no `/clock`, so `use_sim_time` is always `false`:
//!   setting it to `false` is accepted, to `true` refused with a reason.
//! - Unknown names: get -> `PARAMETER_NOT_SET`, get_parameter_types -> 0, describe -> a
//!   descriptor with the name and type `PARAMETER_NOT_SET` (rclpy's answers; rclcpp instead
//!   returns an empty list if any name is unknown). Results stay aligned with the request.
//! - An integer for a double parameter is accepted and stored as a double (users type
//!   `ros2 param set /hopper_actuator load.mass 150`); rclcpp would refuse it. Every other
//!   type mismatch is refused with rclcpp's "Wrong parameter type" reason.
//! - Range and cross-field checks are [`Settings::with_changes`]'; its reasons are passed on.
//! - `set_parameters` sets one parameter at a time, in order, each on top of the previous
//!   (one ParameterEvent per accepted parameter); `set_parameters_atomically` all or none
//!   (one event).
//!
//! Replies wait for the client's reply reader ([`ReplyGate`], as rmw_fastrtps does) and
//! run side by side, so one slow client delays no other. Replies above one DDS fragment
//! (~1.35 kB, e.g. get or describe of every parameter) need the DATA_FRAG fix in
//! `vendor/rustdds` (see `tests/test_parameters.py::test_large_replies`).

use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use futures::stream::{self, FuturesUnordered, Stream, StreamExt};
use futures::Future;
use ros2_client::builtin_interfaces::Time;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{
    MessageTypeName, Name, Node, Publisher, QosProfile, ReadResult, RmwRequestId, Server,
    ServiceMapping, ServiceTypeName,
};

use super::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, FloatingPointRange,
    GetParameterTypesRequest, GetParameterTypesResponse, GetParametersRequest,
    GetParametersResponse, ListParametersRequest, ListParametersResponse, ListParametersResult,
    Parameter, ParameterDescriptor, ParameterEvent, ParameterType, ParameterValue,
    SetParametersAtomicallyRequest, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse, SetParametersResult, PACKAGE,
};
use super::reply::{ReaderWait, ReplyGate};
use crate::params::table::{self, ParamKind, ParamSpec, ParamValue, Settings};

/// The built-in parameter every rclcpp node declares.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// Separator of parameter namespaces, as rclcpp uses it in list_parameters.
const SEPARATOR: char = '.';

// ---------------------------------------------------------------------------------------
// Pure logic over `Settings` (no DDS)
// ---------------------------------------------------------------------------------------

/// A declared parameter.
#[derive(Clone, Copy)]
enum Declared {
    Setting(&'static ParamSpec),
    UseSimTime,
}

fn declared(name: &str) -> Option<Declared> {
    if name == USE_SIM_TIME {
        Some(Declared::UseSimTime)
    } else {
        table::spec(name).map(Declared::Setting)
    }
}

/// All declared names in rclcpp's order (a `std::map`: byte-wise sorted).
pub fn declared_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = table::PARAMETERS.iter().map(|p| p.name).collect();
    names.push(USE_SIM_TIME);
    names.sort_unstable();
    names
}

/// A config value as a ROS 2 `ParameterValue`.
pub fn to_msg(value: &ParamValue) -> ParameterValue {
    match value {
        ParamValue::Bool(b) => ParameterValue::bool(*b),
        ParamValue::Integer(i) => ParameterValue::integer(*i),
        ParamValue::Double(d) => ParameterValue::double(*d),
        ParamValue::String(s) => ParameterValue::string(s),
    }
}

fn declared_type(d: Declared) -> u8 {
    match d {
        Declared::UseSimTime => ParameterType::PARAMETER_BOOL,
        Declared::Setting(p) => match p.kind() {
            ParamKind::Bool => ParameterType::PARAMETER_BOOL,
            ParamKind::Double => ParameterType::PARAMETER_DOUBLE,
            ParamKind::String => ParameterType::PARAMETER_STRING,
        },
    }
}

fn current_value(s: &Settings, d: Declared) -> ParameterValue {
    match d {
        Declared::UseSimTime => ParameterValue::bool(false),
        Declared::Setting(p) => to_msg(&p.get(s)),
    }
}

/// The value of `name` in `s`, or `None` if it is not declared.
pub fn value_of(s: &Settings, name: &str) -> Option<ParameterValue> {
    declared(name).map(|d| current_value(s, d))
}

/// `ListParameters`, with rclcpp's semantics: with no prefixes, names with fewer than
/// `depth` separators (0 = all); otherwise names equal to a prefix or under `prefix.` with
/// fewer than `depth` separators after the prefix. `prefixes` are the distinct namespaces
/// (up to the last `.`) of the listed names.
pub fn list_parameters(prefixes: &[String], depth: u64) -> ListParametersResult {
    let recursive = depth == ListParametersRequest::DEPTH_RECURSIVE;
    let within_depth = |s: &str| recursive || (s.matches(SEPARATOR).count() as u64) < depth;
    let mut result = ListParametersResult::default();
    for name in declared_names() {
        let get_all = prefixes.is_empty() && within_depth(name);
        let prefix_matches = prefixes.iter().any(|prefix| {
            name == prefix
                || name
                    .strip_prefix(prefix.as_str())
                    // The separator after the prefix counts, as in rclcpp.
                    .is_some_and(|rest| rest.starts_with(SEPARATOR) && within_depth(rest))
        });
        if get_all || prefix_matches {
            result.names.push(name.to_string());
            if let Some((namespace, _)) = name.rsplit_once(SEPARATOR) {
                if !result.prefixes.iter().any(|p| p == namespace) {
                    result.prefixes.push(namespace.to_string());
                }
            }
        }
    }
    result
}

/// Rules between parameters that a range cannot say.
pub fn additional_constraints(name: &str) -> &'static str {
    match name {
        "supply_pressure" => {
            "Must be above tank_pressure, and above accumulator.precharge_pressure while \
             accumulator.enabled is true. To change it together with those, use \
             set_parameters_atomically."
        }
        "tank_pressure" => "Must be below supply_pressure.",
        "cylinder.piston_diameter" => "Must be larger than cylinder.rod_diameter.",
        "cylinder.rod_diameter" => "Must be smaller than cylinder.piston_diameter.",
        "accumulator.enabled" => {
            "Can only be true while accumulator.precharge_pressure is below supply_pressure."
        }
        "accumulator.precharge_pressure" => {
            "Must be below supply_pressure while accumulator.enabled is true. To change it \
             together with supply_pressure, use set_parameters_atomically."
        }
        "accumulator.polytropic_index" => {
            "Must be above 1 while accumulator.thermal_time_constant > 0 (it is then the gas's \
             c_p/c_v)."
        }
        "accumulator.thermal_time_constant" => {
            "Can only be above 0 while accumulator.polytropic_index is above 1. To change them \
             together, use set_parameters_atomically."
        }
        "cylinder.stribeck_friction" | "cylinder.stribeck_velocity" => {
            "cylinder.stribeck_velocity must be above cylinder.friction_smoothing_velocity while \
             cylinder.stribeck_friction > 0. To change them together, use \
             set_parameters_atomically."
        }
        "cylinder.friction_smoothing_velocity" => {
            "Must be below cylinder.stribeck_velocity while cylinder.stribeck_friction > 0."
        }
        "fidelity.compressibility.enabled" => {
            "Can only be false while fidelity.spool.enabled, \
             fidelity.accumulator_throttle.enabled and fidelity.leakage.enabled are false. To \
             switch them together, use set_parameters_atomically."
        }
        "fidelity.spool.enabled"
        | "fidelity.accumulator_throttle.enabled"
        | "fidelity.leakage.enabled" => {
            "Can only be true while fidelity.compressibility.enabled is true. To switch them \
             together, use set_parameters_atomically."
        }
        USE_SIM_TIME => "Always false: this node has no /clock; jumps run in simulated time.",
        _ => "",
    }
}

/// The descriptor of `name`; an undeclared name gets type `PARAMETER_NOT_SET`.
pub fn describe(name: &str) -> ParameterDescriptor {
    let mut d = ParameterDescriptor {
        name: name.to_string(),
        additional_constraints: additional_constraints(name).to_string(),
        ..Default::default()
    };
    match declared(name) {
        None => {}
        Some(Declared::UseSimTime) => {
            d.r#type = ParameterType::PARAMETER_BOOL;
            d.description = "Use the /clock topic for time (not supported here)".to_string();
        }
        Some(Declared::Setting(p)) => {
            d.r#type = declared_type(Declared::Setting(p));
            d.description = p.full_description();
            if p.kind() == ParamKind::Double {
                d.floating_point_range = vec![FloatingPointRange {
                    from_value: p.min,
                    to_value: p.max,
                    step: 0.0,
                }];
            }
        }
    }
    d
}

/// `DescribeParameters`: one descriptor per name, in order.
pub fn describe_parameters(names: &[String]) -> Vec<ParameterDescriptor> {
    names.iter().map(|n| describe(n)).collect()
}

/// `GetParameters`: one value per name, `PARAMETER_NOT_SET` for undeclared names.
pub fn get_parameters(s: &Settings, names: &[String]) -> Vec<ParameterValue> {
    names
        .iter()
        .map(|n| value_of(s, n).unwrap_or_default())
        .collect()
}

/// `GetParameterTypes`: one type per name, `PARAMETER_NOT_SET` for undeclared names.
pub fn get_parameter_types(names: &[String]) -> Vec<u8> {
    names
        .iter()
        .map(|n| declared(n).map_or(ParameterType::PARAMETER_NOT_SET, declared_type))
        .collect()
}

/// Every parameter with its value, in list order (the startup event, `ros2 param dump`).
pub fn all_parameters(s: &Settings) -> Vec<Parameter> {
    declared_names()
        .into_iter()
        .map(|n| Parameter {
            name: n.to_string(),
            value: value_of(s, n).unwrap_or_default(),
        })
        .collect()
}

fn not_declared(name: &str) -> String {
    format!("parameter '{name}' cannot be set because it was not declared")
}

/// Checks a requested value against the declaration (declared, not an undeclare, type) and
/// converts it. `Ok(None)`: nothing to change in `Settings` (`use_sim_time` = false).
fn requested_change(p: &Parameter) -> Result<Option<ParamValue>, String> {
    let name = p.name.as_str();
    let d = declared(name).ok_or_else(|| not_declared(name))?;
    let v = &p.value;
    if v.r#type == ParameterType::PARAMETER_NOT_SET {
        // rclcpp's reason for an undeclare of a statically typed parameter.
        return Err(format!(
            "cannot undeclare an statically typed parameter: '{name}' is always declared"
        ));
    }
    let wrong_type = || {
        format!(
            "Wrong parameter type, parameter {{{name}}} is of type {{{}}}, setting it to {{{}}} \
             is not allowed.",
            ParameterType::name(declared_type(d)),
            ParameterType::name(v.r#type)
        )
    };
    match (d, v.r#type) {
        (Declared::UseSimTime, ParameterType::PARAMETER_BOOL) => {
            if v.bool_value {
                Err(format!(
                    "{USE_SIM_TIME} can only be false: this node has no /clock subscription; \
                     jumps run in their own simulated time"
                ))
            } else {
                Ok(None)
            }
        }
        (Declared::Setting(s), t) => match (s.kind(), t) {
            (ParamKind::Bool, ParameterType::PARAMETER_BOOL) => {
                Ok(Some(ParamValue::Bool(v.bool_value)))
            }
            (ParamKind::Double, ParameterType::PARAMETER_DOUBLE) => {
                Ok(Some(ParamValue::Double(v.double_value)))
            }
            // Coerced to double by `Settings::with_changes`.
            (ParamKind::Double, ParameterType::PARAMETER_INTEGER) => {
                Ok(Some(ParamValue::Integer(v.integer_value)))
            }
            (ParamKind::String, ParameterType::PARAMETER_STRING) => {
                Ok(Some(ParamValue::String(v.string_value.clone())))
            }
            _ => Err(wrong_type()),
        },
        _ => Err(wrong_type()),
    }
}

/// The parameters as stored in `s` after a set (a double set with an integer reads back
/// as a double).
fn stored(s: &Settings, params: &[Parameter]) -> Vec<Parameter> {
    params
        .iter()
        .map(|p| Parameter {
            name: p.name.clone(),
            value: value_of(s, &p.name).unwrap_or_default(),
        })
        .collect()
}

/// The outcome of a (non-atomic) `SetParameters` request.
#[derive(Debug, Clone, PartialEq)]
pub struct SetOutcome {
    /// Settings after every accepted parameter.
    pub settings: Settings,
    /// One result per requested parameter, in order.
    pub results: Vec<SetParametersResult>,
    /// The accepted parameters as stored, in order; one ParameterEvent each.
    pub changed: Vec<Parameter>,
}

/// `SetParameters`: each parameter on its own, in order, on top of the ones before it. A
/// refused parameter keeps its old value and does not stop the others.
pub fn set_parameters(current: &Settings, params: &[Parameter]) -> SetOutcome {
    let mut settings = current.clone();
    let mut results = Vec::with_capacity(params.len());
    let mut changed = Vec::new();
    for p in params {
        match apply(&settings, std::slice::from_ref(p)) {
            Ok((next, mut stored)) => {
                settings = next;
                changed.append(&mut stored);
                results.push(SetParametersResult::ok());
            }
            Err(reason) => results.push(SetParametersResult::refused(reason)),
        }
    }
    SetOutcome {
        settings,
        results,
        changed,
    }
}

/// `SetParametersAtomically`: all parameters or none. Returns the new settings and the
/// parameters as stored (for the one ParameterEvent), or the reason for refusing.
pub fn set_parameters_atomically(
    current: &Settings,
    params: &[Parameter],
) -> Result<(Settings, Vec<Parameter>), String> {
    if params.iter().any(|p| declared(&p.name).is_none()) {
        // rclcpp's reason when any name is undeclared.
        return Err("One or more parameters were not declared before setting".to_string());
    }
    apply(current, params)
}

/// Checks and applies `params` together; the first problem refuses all.
fn apply(current: &Settings, params: &[Parameter]) -> Result<(Settings, Vec<Parameter>), String> {
    let mut changes = Vec::with_capacity(params.len());
    for p in params {
        if let Some(v) = requested_change(p)? {
            changes.push((p.name.clone(), v));
        }
    }
    let next = current.with_changes(&changes)?;
    if next.node.record_path != current.node.record_path {
        // A path that cannot take a bag is refused at the set, with the reason
        // (creating the directory is the check).
        super::recording::prepare_path(&next.node.record_path)?;
    }
    let stored = stored(&next, params);
    Ok((next, stored))
}

/// A batch of changes by the node itself, all or none, with the same checks as a client's
/// set (an unknown name is named in the reason).
pub fn set_internal(
    current: &Settings,
    changes: &[(String, ParamValue)],
) -> Result<(Settings, Vec<Parameter>), String> {
    apply(current, &internal_changes(changes))
}

/// A changes batch from the node itself, as `Parameter` messages.
pub fn internal_changes(changes: &[(String, ParamValue)]) -> Vec<Parameter> {
    changes
        .iter()
        .map(|(name, value)| Parameter {
            name: name.clone(),
            value: to_msg(value),
        })
        .collect()
}

/// A ParameterEvent of node `node_fqn`.
pub fn parameter_event(
    node_fqn: &str,
    stamp: Time,
    new_parameters: Vec<Parameter>,
    changed_parameters: Vec<Parameter>,
) -> ParameterEvent {
    ParameterEvent {
        stamp,
        node: node_fqn.to_string(),
        new_parameters,
        changed_parameters,
        deleted_parameters: Vec::new(),
    }
}

// ---------------------------------------------------------------------------------------
// DDS
// ---------------------------------------------------------------------------------------

/// rclcpp's `rmw_qos_profile_services_default`: reliable, volatile, keep last 10.
fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// rclcpp's `rmw_qos_profile_parameter_events`: reliable, volatile, keep last 1000.
fn parameter_events_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1000 })
}

/// The six `rcl_interfaces` parameter services and the `/parameter_events` publisher.
pub struct ParameterServer {
    node_fqn: String,
    settings: Arc<Mutex<Settings>>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    get_types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersAtomicallyRequest, SetParametersAtomicallyResponse>,
    events: Publisher<ParameterEvent>,
    gate: ReplyGate,
    announced: AtomicBool,
}

/// One request from any of the services.
enum Request {
    List(ReadResult<(RmwRequestId, ListParametersRequest)>),
    Describe(ReadResult<(RmwRequestId, DescribeParametersRequest)>),
    Get(ReadResult<(RmwRequestId, GetParametersRequest)>),
    GetTypes(ReadResult<(RmwRequestId, GetParameterTypesRequest)>),
    Set(ReadResult<(RmwRequestId, SetParametersRequest)>),
    SetAtomically(ReadResult<(RmwRequestId, SetParametersAtomicallyRequest)>),
}

type RequestStream<'a> = Pin<Box<dyn Stream<Item = Request> + Send + 'a>>;
/// What is left of a request once the settings are read or written: events and the reply.
type Reply<'a> = Pin<Box<dyn Future<Output = ()> + Send + 'a>>;

fn create<Req, Resp>(
    node: &mut Node,
    fqn: &str,
    service: &str,
    type_name: &str,
) -> Result<Server<Req, Resp>, String>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let name = Name::new(fqn, service).map_err(|e| format!("service name {fqn}/{service}: {e}"))?;
    node.create_server(
        // What rmw_fastrtps uses.
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new(PACKAGE, type_name),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| format!("cannot create service {fqn}/{service}: {e:?}"))
}

impl ParameterServer {
    /// Creates all rcl_interfaces parameter services (~/list_parameters,
    /// ~/describe_parameters, ~/get_parameters, ~/get_parameter_types, ~/set_parameters,
    /// ~/set_parameters_atomically) and the /parameter_events publisher on `node`.
    pub fn new(
        node: &mut Node,
        settings: Arc<Mutex<Settings>>,
        gate: ReplyGate,
    ) -> Result<Self, String> {
        let fqn = node.fully_qualified_name();
        let events_qos = parameter_events_qos();
        let topic = node
            .create_topic(
                &Name::new("/", "parameter_events").map_err(|e| e.to_string())?,
                MessageTypeName::new(PACKAGE, "ParameterEvent"),
                &events_qos,
            )
            .map_err(|e| format!("cannot create topic /parameter_events: {e:?}"))?;
        let events = node
            .create_publisher(&topic, Some(events_qos))
            .map_err(|e| format!("cannot create publisher on /parameter_events: {e:?}"))?;
        Ok(ParameterServer {
            list: create(node, &fqn, "list_parameters", "ListParameters")?,
            describe: create(node, &fqn, "describe_parameters", "DescribeParameters")?,
            get: create(node, &fqn, "get_parameters", "GetParameters")?,
            get_types: create(node, &fqn, "get_parameter_types", "GetParameterTypes")?,
            set: create(node, &fqn, "set_parameters", "SetParameters")?,
            set_atomically: create(
                node,
                &fqn,
                "set_parameters_atomically",
                "SetParametersAtomically",
            )?,
            node_fqn: fqn,
            settings,
            events,
            gate,
            announced: AtomicBool::new(false),
        })
    }

    /// Fully qualified name of the node, as the events carry it.
    pub fn node_fqn(&self) -> &str {
        &self.node_fqn
    }

    /// Serves requests until the future is dropped.
    pub async fn serve(&self) {
        if !self.announced.swap(true, Ordering::SeqCst) {
            // rclcpp publishes new_parameters as it declares each parameter at start-up.
            let all = all_parameters(&self.lock());
            self.publish(parameter_event(&self.node_fqn, Time::now(), all, vec![]))
                .await;
        }
        let streams: Vec<RequestStream<'_>> = vec![
            Box::pin(self.list.receive_request_stream().map(Request::List)),
            Box::pin(
                self.describe
                    .receive_request_stream()
                    .map(Request::Describe),
            ),
            Box::pin(self.get.receive_request_stream().map(Request::Get)),
            Box::pin(
                self.get_types
                    .receive_request_stream()
                    .map(Request::GetTypes),
            ),
            Box::pin(self.set.receive_request_stream().map(Request::Set)),
            Box::pin(
                self.set_atomically
                    .receive_request_stream()
                    .map(Request::SetAtomically),
            ),
        ];
        let mut requests = stream::select_all(streams);
        // Replies run side by side, so one waiting for its client delays no other.
        let mut replies = FuturesUnordered::new();
        loop {
            tokio::select! {
                request = requests.next() => match request {
                    Some(request) => replies.push(self.handle(request)),
                    None => break,
                },
                Some(()) = replies.next(), if !replies.is_empty() => {}
            }
        }
        while replies.next().await.is_some() {}
    }

    /// A change made by the node itself (e.g. optimize_precharge with apply): validated
    /// like a client's set, published on /parameter_events.
    pub async fn set_internal(&self, changes: Vec<(String, ParamValue)>) -> Result<(), String> {
        let stored = {
            let mut s = self.lock();
            let (next, stored) = set_internal(&s, &changes)?;
            *s = next;
            stored
        };
        self.publish_changed(stored).await;
        Ok(())
    }

    fn lock(&self) -> MutexGuard<'_, Settings> {
        // A panic elsewhere must not take the parameter services down.
        self.settings.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Does what `request` asks at once (reads and writes of the settings keep their order)
    /// and returns the rest: the events and the reply, which may wait for the client.
    fn handle(&self, request: Request) -> Reply<'_> {
        match request {
            Request::List(r) => match self.received("list_parameters", r) {
                Some((id, rq)) => {
                    let result = list_parameters(&rq.prefixes, rq.depth);
                    let resp = ListParametersResponse { result };
                    Box::pin(self.reply("list_parameters", &self.list, id, resp))
                }
                None => Box::pin(async {}),
            },
            Request::Describe(r) => match self.received("describe_parameters", r) {
                Some((id, rq)) => {
                    let descriptors = describe_parameters(&rq.names);
                    let resp = DescribeParametersResponse { descriptors };
                    Box::pin(self.reply("describe_parameters", &self.describe, id, resp))
                }
                None => Box::pin(async {}),
            },
            Request::Get(r) => match self.received("get_parameters", r) {
                Some((id, rq)) => {
                    let values = get_parameters(&self.lock(), &rq.names);
                    let resp = GetParametersResponse { values };
                    Box::pin(self.reply("get_parameters", &self.get, id, resp))
                }
                None => Box::pin(async {}),
            },
            Request::GetTypes(r) => match self.received("get_parameter_types", r) {
                Some((id, rq)) => {
                    let types = get_parameter_types(&rq.names);
                    let resp = GetParameterTypesResponse { types };
                    Box::pin(self.reply("get_parameter_types", &self.get_types, id, resp))
                }
                None => Box::pin(async {}),
            },
            Request::Set(r) => match self.received("set_parameters", r) {
                Some((id, rq)) => {
                    let outcome = {
                        let mut s = self.lock();
                        let outcome = set_parameters(&s, &rq.parameters);
                        *s = outcome.settings.clone();
                        outcome
                    };
                    self.log_refusals(&rq.parameters, &outcome.results);
                    Box::pin(async move {
                        // One event per accepted parameter, as rclcpp sets them one by one.
                        for p in outcome.changed {
                            self.publish_changed(vec![p]).await;
                        }
                        let resp = SetParametersResponse {
                            results: outcome.results,
                        };
                        self.reply("set_parameters", &self.set, id, resp).await;
                    })
                }
                None => Box::pin(async {}),
            },
            Request::SetAtomically(r) => match self.received("set_parameters_atomically", r) {
                Some((id, rq)) => {
                    let outcome = {
                        let mut s = self.lock();
                        set_parameters_atomically(&s, &rq.parameters).map(|(next, stored)| {
                            *s = next;
                            stored
                        })
                    };
                    Box::pin(async move {
                        let result = match outcome {
                            Ok(stored) => {
                                self.publish_changed(stored).await;
                                SetParametersResult::ok()
                            }
                            Err(reason) => {
                                self.warn(&format!("set_parameters_atomically refused: {reason}"));
                                SetParametersResult::refused(reason)
                            }
                        };
                        let resp = SetParametersAtomicallyResponse { result };
                        self.reply("set_parameters_atomically", &self.set_atomically, id, resp)
                            .await;
                    })
                }
                None => Box::pin(async {}),
            },
        }
    }

    /// Sends a reply once the client's reader is discovered ([`ReplyGate`]).
    async fn reply<Req, Resp>(
        &self,
        service: &str,
        server: &Server<Req, Resp>,
        id: RmwRequestId,
        response: Resp,
    ) where
        Req: ros2_client::Message + 'static,
        Resp: ros2_client::Message + 'static,
    {
        let (wait, sent) = self.gate.send(server, id, response).await;
        if wait == ReaderWait::TimedOut {
            self.warn(&format!(
                "{service}: the client's reply reader was not discovered within {} s; \
                 replied anyway, it may not arrive",
                self.gate.wait_limit().as_secs_f64()
            ));
        }
        self.sent(service, sent);
    }

    /// The request, or `None` (logged) if it could not be read.
    fn received<T>(
        &self,
        service: &str,
        r: ReadResult<(RmwRequestId, T)>,
    ) -> Option<(RmwRequestId, T)> {
        r.map_err(|e| self.warn(&format!("{service}: unreadable request skipped: {e:?}")))
            .ok()
    }

    fn sent<E: std::fmt::Debug>(&self, service: &str, r: Result<(), E>) {
        if let Err(e) = r {
            self.warn(&format!("{service}: response not sent: {e:?}"));
        }
    }

    fn log_refusals(&self, params: &[Parameter], results: &[SetParametersResult]) {
        for (p, r) in params.iter().zip(results) {
            if !r.successful {
                self.warn(&format!("set_parameters: {} refused: {}", p.name, r.reason));
            }
        }
    }

    async fn publish_changed(&self, changed: Vec<Parameter>) {
        if changed.is_empty() {
            return;
        }
        let event = parameter_event(&self.node_fqn, Time::now(), vec![], changed);
        self.publish(event).await;
    }

    async fn publish(&self, event: ParameterEvent) {
        if let Err(e) = self.events.async_publish(event).await {
            self.warn(&format!("/parameter_events: not published: {e:?}"));
        }
    }

    fn warn(&self, msg: &str) {
        let t = Time::now().to_nanos() as f64 * 1e-9;
        eprintln!(
            "[WARN] [{t:.9}] [{}]: {msg}",
            self.node_fqn.trim_start_matches('/')
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    fn param(name: &str, value: ParameterValue) -> Parameter {
        Parameter {
            name: name.to_string(),
            value,
        }
    }

    #[test]
    fn list_all_is_sorted_with_prefixes() {
        let all = list_parameters(&[], 0);
        let mut expected: Vec<String> = table::PARAMETERS
            .iter()
            .map(|p| p.name.to_string())
            .collect();
        expected.push(USE_SIM_TIME.to_string());
        expected.sort();
        assert_eq!(all.names, expected);
        // Each namespace once, in the order the sorted names first show it (rclcpp's).
        let mut prefixes: Vec<String> = Vec::new();
        for n in &expected {
            if let Some((ns, _)) = n.rsplit_once('.') {
                if !prefixes.iter().any(|p| p == ns) {
                    prefixes.push(ns.to_string());
                }
            }
        }
        assert_eq!(all.prefixes, prefixes);
        for ns in ["accumulator", "cylinder", "load", "valve"] {
            assert!(all.prefixes.iter().any(|p| p == ns), "{ns}");
        }
    }

    #[test]
    fn list_depth_and_prefixes_like_rclcpp() {
        // depth 1: names without a separator only.
        let top = list_parameters(&[], 1);
        assert!(top.names.iter().all(|n| !n.contains('.')));
        assert!(top.names.contains(&"supply_pressure".to_string()));
        assert!(top.names.contains(&USE_SIM_TIME.to_string()));
        assert!(top.prefixes.is_empty());
        // A prefix lists the names under `prefix.` ...
        let acc = list_parameters(&names(&["accumulator"]), 0);
        assert_eq!(
            acc.names,
            [
                "accumulator.enabled",
                "accumulator.gas_temperature",
                "accumulator.polytropic_index",
                "accumulator.precharge_pressure",
                "accumulator.thermal_time_constant",
                "accumulator.volume"
            ]
        );
        assert_eq!(acc.prefixes, ["accumulator"]);
        // ... with the separator after it counted towards depth.
        assert!(list_parameters(&names(&["accumulator"]), 1)
            .names
            .is_empty());
        assert_eq!(list_parameters(&names(&["accumulator"]), 2).names.len(), 6);
        // Not a partial word, but an exact name matches itself.
        assert!(list_parameters(&names(&["acc"]), 0).names.is_empty());
        assert_eq!(
            list_parameters(&names(&["load.mass"]), 0).names,
            ["load.mass"]
        );
        // Several prefixes.
        let two = list_parameters(&names(&["load", "valve"]), 0);
        assert_eq!(two.names.len(), 4);
        assert_eq!(two.prefixes, ["load", "valve"]);
    }

    #[test]
    fn descriptors() {
        let mass = describe("load.mass");
        assert_eq!(mass.name, "load.mass");
        assert_eq!(mass.r#type, ParameterType::PARAMETER_DOUBLE);
        assert!(mass.description.contains("[kg]"), "{}", mass.description);
        assert!(
            mass.description.contains("range 0.001 to 1e5"),
            "{}",
            mass.description
        );
        assert_eq!(
            mass.floating_point_range,
            [FloatingPointRange {
                from_value: 1e-3,
                to_value: 1e5,
                step: 0.0
            }]
        );
        assert!(mass.integer_range.is_empty());
        assert!(!mass.read_only && !mass.dynamic_typing);
        assert!(mass.additional_constraints.is_empty());

        let rod = describe("cylinder.rod_diameter");
        assert!(rod
            .additional_constraints
            .contains("cylinder.piston_diameter"));
        let pre = describe("accumulator.precharge_pressure");
        assert!(pre.additional_constraints.contains("supply_pressure"));
        assert!(pre.additional_constraints.contains("accumulator.enabled"));

        if table::spec("fidelity.spool.enabled").is_some() {
            let spool = describe("fidelity.spool.enabled");
            assert!(spool
                .additional_constraints
                .contains("fidelity.compressibility.enabled"));
        }

        let enabled = describe("accumulator.enabled");
        assert_eq!(enabled.r#type, ParameterType::PARAMETER_BOOL);
        assert!(enabled.floating_point_range.is_empty());

        let unknown = describe_parameters(&names(&["load.mass", "nope"]));
        assert_eq!(unknown.len(), 2);
        assert_eq!(unknown[1].name, "nope");
        assert_eq!(unknown[1].r#type, ParameterType::PARAMETER_NOT_SET);

        // Every setting's descriptor agrees with its spec.
        for p in table::PARAMETERS {
            let d = describe(p.name);
            assert_eq!(d.description, p.full_description());
            assert_ne!(d.r#type, ParameterType::PARAMETER_NOT_SET);
        }
    }

    #[test]
    fn get_values_and_types() {
        let s = Settings::default();
        let v = get_parameters(
            &s,
            &names(&["load.mass", "accumulator.enabled", "nope", USE_SIM_TIME]),
        );
        assert_eq!(v[0], ParameterValue::double(s.actuator.load.mass));
        assert_eq!(v[1], ParameterValue::bool(s.actuator.accumulator.enabled));
        assert_eq!(v[2].r#type, ParameterType::PARAMETER_NOT_SET);
        assert_eq!(v[3], ParameterValue::bool(false));
        assert_eq!(
            get_parameter_types(&names(&["load.mass", "accumulator.enabled", "nope"])),
            [3, 1, 0]
        );
        assert_eq!(all_parameters(&s).len(), table::PARAMETERS.len() + 1);
    }

    #[test]
    fn set_each_in_order() {
        let s = Settings::default();
        let req = vec![
            param("load.mass", ParameterValue::double(120.0)),
            param("load.mass", ParameterValue::double(-1.0)),
            param("load.viscous_friction", ParameterValue::string("high")),
            param("cylinder.stroke", ParameterValue::default()),
            param("no.such", ParameterValue::double(1.0)),
            param("cylinder.stroke", ParameterValue::integer(1)),
            param(USE_SIM_TIME, ParameterValue::bool(true)),
            param(USE_SIM_TIME, ParameterValue::bool(false)),
        ];
        let out = set_parameters(&s, &req);
        let ok: Vec<bool> = out.results.iter().map(|r| r.successful).collect();
        assert_eq!(ok, [true, false, false, false, false, true, false, true]);
        let reason = |i: usize| out.results[i].reason.as_str();
        assert!(reason(1).contains("out of range"), "{}", reason(1));
        assert!(
            reason(2).starts_with("Wrong parameter type"),
            "{}",
            reason(2)
        );
        assert!(reason(2).contains("{double}") && reason(2).contains("{string}"));
        assert!(reason(3).contains("cannot undeclare"), "{}", reason(3));
        assert_eq!(
            reason(4),
            "parameter 'no.such' cannot be set because it was not declared"
        );
        assert!(reason(6).contains("use_sim_time"));
        // Rejected ones kept their old value; accepted ones stuck.
        assert_eq!(out.settings.actuator.load.mass, 120.0);
        assert_eq!(
            out.settings.actuator.load.viscous_friction,
            s.actuator.load.viscous_friction
        );
        // The integer was stored as a double.
        assert_eq!(out.settings.actuator.cylinder.stroke, 1.0);
        assert_eq!(
            out.changed,
            [
                param("load.mass", ParameterValue::double(120.0)),
                param("cylinder.stroke", ParameterValue::double(1.0)),
                param(USE_SIM_TIME, ParameterValue::bool(false)),
            ]
        );
    }

    #[test]
    fn every_parameter_takes_its_own_value() {
        let s = Settings::default();
        let all = all_parameters(&s);
        let out = set_parameters(&s, &all);
        assert!(
            out.results.iter().all(|r| r.successful),
            "{:?}",
            out.results
        );
        assert_eq!(out.settings, s);
        assert_eq!(out.changed, all);
        assert_eq!(set_parameters_atomically(&s, &all).unwrap().1, all);
    }

    #[test]
    fn set_each_builds_on_the_previous() {
        let s = Settings::default();
        let piston = s.actuator.cylinder.piston_diameter;
        // Rod above the current piston: refused alone, fine after the piston grows.
        let rod = ParameterValue::double(piston * 1.2);
        let alone = set_parameters(&s, &[param("cylinder.rod_diameter", rod.clone())]);
        assert!(!alone.results[0].successful);
        assert!(alone.results[0].reason.contains("smaller than"));
        let both = set_parameters(
            &s,
            &[
                param(
                    "cylinder.piston_diameter",
                    ParameterValue::double(piston * 2.0),
                ),
                param("cylinder.rod_diameter", rod),
            ],
        );
        assert!(
            both.results.iter().all(|r| r.successful),
            "{:?}",
            both.results
        );
    }

    #[test]
    fn atomic_all_or_none() {
        let s = Settings::default();
        assert!(s.actuator.accumulator.enabled);
        let supply = s.actuator.supply_pressure;
        // Lower supply below the current precharge, with the precharge lowered too: only
        // possible together.
        let low_supply = param("supply_pressure", ParameterValue::double(supply / 4.0));
        let low_pre = param(
            "accumulator.precharge_pressure",
            ParameterValue::double(supply / 8.0),
        );
        assert!(s.actuator.accumulator.precharge_pressure >= supply / 4.0);
        let alone = set_parameters(&s, std::slice::from_ref(&low_supply));
        assert!(!alone.results[0].successful);
        assert!(alone.results[0].reason.contains("below supply_pressure"));
        let (next, stored) =
            set_parameters_atomically(&s, &[low_supply.clone(), low_pre.clone()]).unwrap();
        assert_eq!(next.actuator.supply_pressure, supply / 4.0);
        assert_eq!(stored, [low_supply.clone(), low_pre.clone()]);

        // One bad entry refuses all.
        let bad = param("load.mass", ParameterValue::double(-5.0));
        let err = set_parameters_atomically(&s, &[low_supply.clone(), low_pre, bad]).unwrap_err();
        assert!(err.contains("load.mass"), "{err}");
        // An undeclared name: rclcpp's reason.
        let err =
            set_parameters_atomically(&s, &[low_supply, param("x", ParameterValue::bool(true))])
                .unwrap_err();
        assert_eq!(
            err,
            "One or more parameters were not declared before setting"
        );
        // A type error.
        let err = set_parameters_atomically(
            &s,
            &[param("accumulator.enabled", ParameterValue::double(1.0))],
        )
        .unwrap_err();
        assert!(err.contains("{bool}"), "{err}");
    }

    #[test]
    fn internal_changes_validate_like_a_client() {
        let s = Settings::default();
        let good = [
            (
                "accumulator.precharge_pressure".into(),
                ParamValue::Double(1e6),
            ),
            ("load.mass".into(), ParamValue::Integer(150)),
        ];
        let (next, stored) = set_internal(&s, &good).unwrap();
        assert_eq!(next.actuator.accumulator.precharge_pressure, 1e6);
        assert_eq!(
            stored,
            [
                param(
                    "accumulator.precharge_pressure",
                    ParameterValue::double(1e6)
                ),
                param("load.mass", ParameterValue::double(150.0)),
            ]
        );
        let wrong = [("load.mass".into(), ParamValue::String("x".into()))];
        assert!(set_internal(&s, &wrong)
            .unwrap_err()
            .contains("Wrong parameter type"));
        let unknown = [("load.weight".into(), ParamValue::Double(1.0))];
        assert!(set_internal(&s, &unknown)
            .unwrap_err()
            .contains("'load.weight'"));
        let too_high = [(
            "accumulator.precharge_pressure".into(),
            ParamValue::Double(3e7),
        )];
        assert!(set_internal(&s, &too_high)
            .unwrap_err()
            .contains("below supply_pressure"));
    }

    #[test]
    fn event_contents() {
        let s = Settings::default();
        let e = parameter_event("/hopper_actuator", Time::ZERO, all_parameters(&s), vec![]);
        assert_eq!(e.node, "/hopper_actuator");
        assert_eq!(e.new_parameters.len(), table::PARAMETERS.len() + 1);
        assert!(e.changed_parameters.is_empty() && e.deleted_parameters.is_empty());
        let mass = e
            .new_parameters
            .iter()
            .find(|p| p.name == "load.mass")
            .unwrap();
        assert_eq!(mass.value, ParameterValue::double(s.actuator.load.mass));
    }

    #[test]
    fn to_msg_sets_type_and_field() {
        assert_eq!(
            to_msg(&ParamValue::Double(2.5)).r#type,
            ParameterType::PARAMETER_DOUBLE
        );
        assert_eq!(to_msg(&ParamValue::Double(2.5)).double_value, 2.5);
        assert!(to_msg(&ParamValue::Bool(true)).bool_value);
        assert_eq!(to_msg(&ParamValue::Integer(3)).integer_value, 3);
        assert_eq!(to_msg(&ParamValue::String("a".into())).string_value, "a");
    }

    /// The node may run `serve()` in a spawned task.
    #[test]
    fn serve_future_is_send() {
        fn send<T: Send>(_: &T) {}
        fn check(p: &ParameterServer) {
            send(&p.serve());
            send(&p.set_internal(vec![]));
        }
        let _ = check;
    }
}
