//! The `~/hop` action (`hopper_actuator/action/Hop`), `~/stop` (std_srvs/srv/Trigger) and
//! `/diagnostics` (diagnostic_msgs/msg/DiagnosticArray, 1 Hz).
//!
//! Queue rule, shared by `~/jump` and `~/hop`: one run at a time, and a command or goal
//! that arrives while one runs is refused with the reason (`~/jump`: a JumpResult with
//! success = false; `~/hop`: the goal is rejected and the reason goes to /rosout). Nothing
//! is queued: a queued jump would start at a time the sender did not choose, from a state
//! (a leg still landing) that it could not see.
//!
//! A cancel of the running goal and `~/stop` take the same safe path
//! ([`crate::actuator::Actuator::stop`]): the valve closes, a vertical leg finishes its
//! flight and lands on the closed valve, and no further push starts. The goal ends
//! CANCELED (cancel) or ABORTED (`~/stop`) with the hops done so far.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use futures::{pin_mut, StreamExt};
use ros2_client::action::{
    ActionServerQosPolicies, AsyncActionServer, ExecutingGoalHandle, GoalEndStatus, GoalId,
};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    ActionTypeName, MessageTypeName, Publisher, QosProfile, RmwRequestId, Server, ServiceMapping,
    ServiceTypeName,
};
use tokio::sync::{mpsc, oneshot};
use tokio::time::Instant;

use super::reply::ReaderWait;
use super::ros_args::{NameKind, NodeIdentity};
use super::runner::{command_qos, ros_name, service_qos, HopperNode, Job};
use crate::hop::HopSample;
use crate::interfaces::messages::*;

/// Why a run stops early.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopCause {
    /// The goal's client cancelled it.
    Cancel,
    /// `~/stop`.
    Service,
}

/// The run that can be stopped, a stop asked for it, and the `~/stop` callers waiting
/// for its end.
#[derive(Default)]
pub struct Stopper(Mutex<StopState>);

#[derive(Default)]
struct StopState {
    /// A run is being computed or published.
    active: bool,
    requested: Option<StopCause>,
    waiters: Vec<oneshot::Sender<TriggerResponse>>,
}

impl Stopper {
    fn lock(&self) -> std::sync::MutexGuard<'_, StopState> {
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }
    /// A run starts: from now on it can be stopped.
    pub fn begin(&self) {
        let mut s = self.lock();
        s.active = true;
        s.requested = None;
    }
    /// The stop asked for, if any.
    pub fn requested(&self) -> Option<StopCause> {
        self.lock().requested
    }
    /// Asks the running run to stop (the first cause counts); `None` when nothing runs,
    /// else a receiver of the message said at its end.
    fn request(&self, cause: StopCause) -> Option<oneshot::Receiver<TriggerResponse>> {
        let mut s = self.lock();
        if !s.active {
            return None;
        }
        s.requested.get_or_insert(cause);
        let (tx, rx) = oneshot::channel();
        s.waiters.push(tx);
        Some(rx)
    }
    /// The run is over (its result is known): answers the waiting `~/stop` calls.
    pub fn finish(&self, message: &str) {
        let mut s = self.lock();
        s.active = false;
        s.requested = None;
        for tx in s.waiters.drain(..) {
            let _ = tx.send(TriggerResponse {
                success: true,
                message: message.to_string(),
            });
        }
    }
}

/// What `/diagnostics` reports beside the settings.
#[derive(Default)]
pub struct Stats {
    pub refused: AtomicU32,
    pub last_refusal: Mutex<String>,
    pub last_run: Mutex<Option<RunStats>>,
}

/// The pressures of the last run's published part.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunStats {
    pub jump_id: u32,
    /// Pa: the largest chamber A, chamber B and gas pressure (samples and the hops'
    /// peaks on the dense output).
    pub peak_pressure: f64,
    /// Samples where chamber A is at the tank pressure (the cavitation floor) while the
    /// piston pushes and moves out.
    pub cavitation_samples: u32,
    pub stopped: bool,
}

impl RunStats {
    /// Takes one published sample.
    pub fn sample(&mut self, s: &HopSample) {
        let x = &s.sample;
        self.peak_pressure = self.peak_pressure.max(x.p_a).max(x.p_b).max(x.p_gas);
        if x.in_contact && x.velocity > 0.0 && x.p_a <= x.p_tank {
            self.cavitation_samples += 1;
        }
    }
    /// Takes one hop's result (its peaks).
    pub fn hop(&mut self, r: &JumpResult) {
        self.peak_pressure = self
            .peak_pressure
            .max(r.peak_chamber_a_pressure)
            .max(r.peak_chamber_b_pressure)
            .max(r.peak_gas_pressure);
    }
}

/// Feedback of the running goal, paced on the wall clock.
pub struct GoalFeedback {
    pub handle: ExecutingGoalHandle<HopGoal>,
    pub period: Duration,
    pub next: tokio::time::Instant,
}

/// Action status: transient_local keep_last(1) as rcl_action's status default, so a
/// late-joining client (and rclpy's transient_local reader) sees the statuses.
fn status_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/diagnostics`: as diagnostic_updater publishes it (reliable, volatile, keep_last 10).
fn diagnostics_qos() -> QosProfile {
    command_qos()
}

/// A std_srvs/srv/Trigger server on `name` (`~/stop`, `~/reset`).
pub(super) fn trigger_server(
    node: &mut ros2_client::Node,
    identity: &NodeIdentity,
    name: &str,
) -> Result<Server<TriggerRequest, TriggerResponse>, String> {
    let (full, n) = ros_name(identity, name, NameKind::Service)?;
    node.create_server(
        ServiceMapping::Enhanced,
        &n,
        &ServiceTypeName::new("std_srvs", "Trigger"),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| format!("cannot create {full}: {e}"))
}

/// How long an ended goal's result waits for its get_result request (and a request for
/// its goal's end, for a goal that never ran here).
pub const RESULT_KEEP: Duration = Duration::from_secs(60);

/// A goal's end, for the result loop.
type Finished = (ExecutingGoalHandle<HopGoal>, GoalEndStatus, HopOutcome);

/// The endpoints of this module.
pub struct HopEndpoints {
    pub(super) server: AsyncActionServer<HopGoal, HopOutcome, HopFeedback>,
    stop: Server<TriggerRequest, TriggerResponse>,
    diagnostics: Publisher<DiagnosticArray>,
    /// The goal being run.
    pub(super) running: Mutex<Option<GoalId>>,
    pub(super) stopper: Stopper,
    pub(super) stats: Stats,
    /// Ended goals, whose results the result loop hands over (so the next run need not
    /// wait for a client's get_result request).
    finished: mpsc::UnboundedSender<Finished>,
    finished_rx: tokio::sync::Mutex<mpsc::UnboundedReceiver<Finished>>,
}

impl HopEndpoints {
    pub fn new(node: &mut ros2_client::Node, identity: &NodeIdentity) -> Result<Self, String> {
        let err = |what: &str, e: &dyn std::fmt::Display| format!("cannot create {what}: {e}");
        let (full, n) = ros_name(identity, "~/hop", NameKind::Service)?;
        let qos = ActionServerQosPolicies {
            goal_service: service_qos(),
            result_service: service_qos(),
            cancel_service: service_qos(),
            feedback_publisher: command_qos(),
            status_publisher: status_qos(),
        };
        let server = node
            .create_action_server(
                ServiceMapping::Enhanced,
                &n,
                &ActionTypeName::new(PACKAGE, "Hop"),
                qos,
            )
            .map_err(|e| err(&full, &e))?;
        let stop = trigger_server(node, identity, "~/stop")?;
        let n = ros2_client::Name::new("/", "diagnostics").map_err(|e| err("/diagnostics", &e))?;
        let t = node
            .create_topic(
                &n,
                MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
                &diagnostics_qos(),
            )
            .map_err(|e| err("/diagnostics", &e))?;
        let diagnostics = node
            .create_publisher(&t, None)
            .map_err(|e| err("/diagnostics", &e))?;
        let (finished, finished_rx) = mpsc::unbounded_channel();
        Ok(HopEndpoints {
            finished,
            finished_rx: tokio::sync::Mutex::new(finished_rx),
            server: AsyncActionServer::new(server),
            stop,
            diagnostics,
            running: Mutex::new(None),
            stopper: Stopper::default(),
            stats: Stats::default(),
        })
    }
}

impl HopperNode {
    /// Accepts or rejects each `~/hop` goal by the queue rule, and hands accepted ones to
    /// the jump loop.
    pub(super) async fn goal_loop(&self, jobs: mpsc::UnboundedSender<Job>) {
        let server = &self.hop.server;
        loop {
            let handle = match server.receive_new_goal().await {
                Ok(h) => h,
                Err(e) => {
                    self.log
                        .warn(&format!("skipped a ~/hop goal that could not be read: {e}"));
                    continue;
                }
            };
            let id = handle.goal_id();
            let Some(goal) = server.get_new_goal(handle) else {
                continue;
            };
            self.log.debug(&format!("~/hop goal {id:?}: {goal:?}"));
            // The reply must find the client's reader (src/node/reply.rs).
            if self.gate.wait_for_client(&handle.request_id()).await == ReaderWait::TimedOut {
                self.log.warn(&format!(
                    "~/hop goal {id:?}: the client's reply reader was not discovered; \
                     answering anyway"
                ));
            }
            let admitted = self.admit(goal.mode, goal.target, goal.hops, goal.auto_precharge);
            let (request, settings) = match admitted {
                Ok(a) => a,
                Err(reason) => {
                    self.count_refusal(&reason);
                    self.log
                        .warn(&format!("~/hop goal {id:?} rejected: {reason}"));
                    if let Err(e) = server.reject_goal(handle).await {
                        self.log
                            .error(&format!("cannot reject ~/hop goal {id:?}: {e:?}"));
                    }
                    continue;
                }
            };
            let executing = match server.accept_goal(handle).await {
                Ok(a) => server.start_executing_goal(a).await,
                Err(e) => Err(e),
            };
            let handle = match executing {
                Ok(h) => h,
                Err(e) => {
                    self.busy.store(false, Ordering::SeqCst);
                    self.log
                        .error(&format!("cannot accept ~/hop goal {id:?}: {e:?}"));
                    continue;
                }
            };
            *self.hop.running.lock().unwrap_or_else(|p| p.into_inner()) = Some(id);
            self.log.info(&format!(
                "~/hop goal {id:?} accepted: mode {}, target {}, {} hop(s)",
                goal.mode, goal.target, request.hops
            ));
            let period = Duration::from_secs_f64(1.0 / settings.node.feedback_rate_hz);
            let feedback = GoalFeedback {
                handle,
                period,
                next: tokio::time::Instant::now(),
            };
            if jobs
                .send(Job {
                    request,
                    settings,
                    goal: Some(feedback),
                })
                .is_err()
            {
                return;
            }
        }
    }

    /// Cancels of the running goal start its safe stop; others are refused.
    pub(super) async fn cancel_loop(&self) {
        let server = &self.hop.server;
        loop {
            let handle = match server.receive_cancel_request().await {
                Ok(h) => h,
                Err(e) => {
                    self.log.warn(&format!(
                        "skipped a ~/hop cancel request that could not be read: {e}"
                    ));
                    continue;
                }
            };
            let running = *self.hop.running.lock().unwrap_or_else(|p| p.into_inner());
            let cancel: Vec<GoalId> = handle.goals().filter(|g| Some(*g) == running).collect();
            let _ = self.gate.wait_for_client(&handle.request_id()).await;
            if let Err(e) = server
                .respond_to_cancel_requests(&handle, cancel.iter().copied())
                .await
            {
                self.log
                    .error(&format!("cannot answer a ~/hop cancel request: {e:?}"));
            }
            for g in cancel {
                self.log.info(&format!(
                    "~/hop goal {g:?}: cancel accepted, stopping at the next safe point"
                ));
                // Nobody waits for this one: the goal's result tells.
                let _ = self.hop.stopper.request(StopCause::Cancel);
            }
        }
    }

    /// `~/stop`: stops the run in progress by the safe path and answers when it is over.
    pub(super) async fn stop_loop(&self) {
        self.serve_trigger(&self.hop.stop, "~/stop", || async {
            if self.live.active.load(Ordering::SeqCst) {
                return TriggerResponse {
                    success: false,
                    message: "control.source is external: the valve follows ~/valve_command \
                              (send 0 to close it; ~/reset restarts the live run)"
                        .into(),
                };
            }
            let Some(done) = self.hop.stopper.request(StopCause::Service) else {
                return TriggerResponse {
                    success: true,
                    message: "nothing to stop: no jump is running".into(),
                };
            };
            self.log
                .info("~/stop: stopping the run at the next safe point");
            done.await.unwrap_or_else(|_| TriggerResponse {
                success: false,
                message: "the jump loop has stopped".into(),
            })
        })
        .await
    }

    /// Answers each request of a std_srvs/srv/Trigger service `name` with `answer`'s
    /// response, once the client's reply reader is known (src/node/reply.rs).
    pub(super) async fn serve_trigger<F, Fut>(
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

    /// Ends the running goal: its result goes to the result loop.
    pub(super) fn finish_goal(
        &self,
        handle: ExecutingGoalHandle<HopGoal>,
        status: GoalEndStatus,
        outcome: HopOutcome,
    ) {
        *self.hop.running.lock().unwrap_or_else(|p| p.into_inner()) = None;
        if self.hop.finished.send((handle, status, outcome)).is_err() {
            self.log.error("the ~/hop result loop has stopped");
        }
    }

    /// Hands each ended goal's result over when its client has asked for it (rclpy and
    /// the ros2 CLI ask right after acceptance): ended goals and requests are matched by
    /// goal id, and either side waits at most [`RESULT_KEEP`] for the other.
    pub(super) async fn result_loop(&self) {
        let server = &self.hop.server;
        let mut rx = self.hop.finished_rx.lock().await;
        let mut ended: BTreeMap<GoalId, (Instant, Finished)> = BTreeMap::new();
        let mut asked: BTreeMap<GoalId, (Instant, RmwRequestId)> = BTreeMap::new();
        let mut prune = tokio::time::interval(Duration::from_secs(1));
        loop {
            let ready = tokio::select! {
                f = rx.recv() => {
                    let Some(f) = f else { return };
                    let id = f.0.goal_id();
                    match asked.remove(&id) {
                        Some((_, req)) => Some((req, f)),
                        None => {
                            ended.insert(id, (Instant::now(), f));
                            None
                        }
                    }
                }
                r = server.receive_result_request() => match r {
                    Ok((req, id)) => match ended.remove(&id) {
                        Some((_, f)) => Some((req, f)),
                        None => {
                            asked.insert(id, (Instant::now(), req));
                            None
                        }
                    },
                    Err(e) => {
                        self.log.warn(&format!(
                            "skipped a ~/hop get_result request that could not be read: {e}"
                        ));
                        None
                    }
                },
                _ = prune.tick() => {
                    let old = |t: &Instant| t.elapsed() < RESULT_KEEP;
                    let expired: Vec<GoalId> =
                        ended.iter().filter(|(_, (t, _))| !old(t)).map(|(id, _)| *id).collect();
                    for id in expired {
                        ended.remove(&id);
                        self.log.warn(&format!(
                            "~/hop goal {id:?}: nobody asked for its result within {} s; dropped",
                            RESULT_KEEP.as_secs()
                        ));
                    }
                    // Requests of goals that never ran here (rejected, unknown).
                    asked.retain(|_, (t, _)| old(t));
                    None
                }
            };
            let Some((req, (handle, status, outcome))) = ready else {
                continue;
            };
            let id = handle.goal_id();
            let _ = self.gate.wait_for_client(&req).await;
            if let Err(e) = server
                .send_result_response_to(req, handle, status, outcome)
                .await
            {
                self.log
                    .error(&format!("cannot send ~/hop goal {id:?}'s result: {e:?}"));
            }
        }
    }

    /// Sends the running goal's feedback when it is due.
    pub(super) async fn feedback(
        &self,
        goal: &mut GoalFeedback,
        s: &HopSample,
        jump_id: u32,
        hop: u32,
    ) {
        let now = tokio::time::Instant::now();
        if now < goal.next {
            return;
        }
        goal.next += goal.period;
        if goal.next < now {
            // Behind (a slow stop computation): the rate restarts from now.
            goal.next = now + goal.period;
        }
        let fb = HopFeedback::of(s, jump_id, hop);
        if let Err(e) = self.hop.server.publish_feedback(goal.handle, fb).await {
            self.log.warn(&format!("~/hop feedback not sent: {e:?}"));
        }
    }

    pub(super) fn count_refusal(&self, reason: &str) {
        self.hop.stats.refused.fetch_add(1, Ordering::SeqCst);
        *self
            .hop
            .stats
            .last_refusal
            .lock()
            .unwrap_or_else(|p| p.into_inner()) = reason.to_string();
    }

    /// `/diagnostics` once a second.
    pub(super) async fn diagnostics_loop(&self) {
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tick.tick().await;
            let msg = DiagnosticArray {
                header: self.header(),
                status: vec![self.diagnostic_status()],
            };
            if let Err(e) = self.hop.diagnostics.async_publish(msg).await {
                self.log
                    .warn(&format!("cannot publish /diagnostics: {e:?}"));
            }
        }
    }

    /// The actuator's status now.
    pub(super) fn diagnostic_status(&self) -> DiagnosticStatus {
        let settings = self.snapshot();
        let stats = &self.hop.stats;
        let last = *stats.last_run.lock().unwrap_or_else(|p| p.into_inner());
        let last_refusal = stats
            .last_refusal
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let watchdog = self.live.watchdog_state();
        let input = DiagnosticInput {
            supply_pressure: settings.actuator.supply_pressure,
            rated_pressure: settings.node.rated_pressure,
            last,
            jumps_run: self.jumps_done.load(Ordering::SeqCst),
            refused: stats.refused.load(Ordering::SeqCst),
            last_refusal,
            watchdog,
            running: self.busy.load(Ordering::SeqCst),
        };
        let mut status = input.status();
        status.name = format!("{}: hydraulic actuator", self.identity.name);
        status.hardware_id = format!("{} (simulated)", self.identity.fully_qualified_name());
        status
    }
}

/// What one `/diagnostics` status is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnosticInput {
    /// Pa
    pub supply_pressure: f64,
    /// Pa
    pub rated_pressure: f64,
    pub last: Option<RunStats>,
    pub jumps_run: u32,
    pub refused: u32,
    pub last_refusal: String,
    pub watchdog: &'static str,
    pub running: bool,
}

/// Above this share of the rated pressure the status is WARN.
pub const PRESSURE_WARN_SHARE: f64 = 0.9;

impl DiagnosticInput {
    /// Level, message and values: ERROR when the supply or the last run's peak pressure
    /// is above the rating, WARN above 90 % of it, when the last run cavitated or the
    /// watchdog has closed the valve; OK otherwise.
    pub fn status(&self) -> DiagnosticStatus {
        let rated = self.rated_pressure;
        let peak = self.last.map_or(0.0, |l| l.peak_pressure);
        let cavitation = self.last.map_or(0, |l| l.cavitation_samples);
        let bar = |p: f64| format!("{:.2} bar", p / 1e5);
        let mut level = DiagnosticStatus::OK;
        let mut why = Vec::new();
        let mut raise = |l: u8, what: String| {
            level = level.max(l);
            why.push(what);
        };
        for (what, p) in [
            ("supply pressure", self.supply_pressure),
            ("peak pressure", peak),
        ] {
            if p > rated {
                raise(
                    DiagnosticStatus::ERROR,
                    format!("{what} {} above the rated {}", bar(p), bar(rated)),
                );
            } else if p > PRESSURE_WARN_SHARE * rated {
                raise(
                    DiagnosticStatus::WARN,
                    format!("{what} {} above 90 % of the rated {}", bar(p), bar(rated)),
                );
            }
        }
        if cavitation > 0 {
            raise(
                DiagnosticStatus::WARN,
                format!("chamber A cavitated in the last run ({cavitation} samples)"),
            );
        }
        if self.watchdog.starts_with("tripped") {
            raise(
                DiagnosticStatus::WARN,
                "watchdog: no ~/valve_command, valve closed".into(),
            );
        }
        let message = if why.is_empty() {
            if self.running {
                "OK: running".to_string()
            } else {
                "OK".to_string()
            }
        } else {
            why.join("; ")
        };
        let kv = |k: &str, v: String| KeyValue {
            key: k.to_string(),
            value: v,
        };
        DiagnosticStatus {
            level,
            name: String::new(),
            message,
            hardware_id: String::new(),
            values: vec![
                kv("supply_pressure [Pa]", format!("{}", self.supply_pressure)),
                kv("rated_pressure [Pa]", format!("{rated}")),
                kv(
                    "last_run_jump_id",
                    self.last.map_or("none".into(), |l| l.jump_id.to_string()),
                ),
                kv("last_run_peak_pressure [Pa]", format!("{peak}")),
                kv("last_run_cavitation_samples", cavitation.to_string()),
                kv(
                    "last_run_stopped",
                    self.last.is_some_and(|l| l.stopped).to_string(),
                ),
                kv("jumps_run", self.jumps_run.to_string()),
                kv("jumps_refused", self.refused.to_string()),
                kv("last_refusal", self.last_refusal.clone()),
                kv("watchdog", self.watchdog.to_string()),
                kv("running", self.running.to_string()),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> DiagnosticInput {
        DiagnosticInput {
            supply_pressure: 2.1e7,
            rated_pressure: 3.5e7,
            last: None,
            jumps_run: 0,
            refused: 0,
            last_refusal: String::new(),
            watchdog: "inactive",
            running: false,
        }
    }

    #[test]
    fn levels_follow_the_ratings() {
        let s = input().status();
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(s.message, "OK");
        let get = |s: &DiagnosticStatus, k: &str| {
            s.values
                .iter()
                .find(|v| v.key == k)
                .map(|v| v.value.clone())
                .unwrap()
        };
        assert_eq!(get(&s, "supply_pressure [Pa]"), "21000000");
        let mut i = input();
        i.last = Some(RunStats {
            jump_id: 3,
            peak_pressure: 3.2e7,
            ..RunStats::default()
        });
        let s = i.status();
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message.contains("peak pressure 320.00 bar"),
            "{}",
            s.message
        );
        i.supply_pressure = 3.6e7;
        let s = i.status();
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(s
            .message
            .contains("supply pressure 360.00 bar above the rated 350.00 bar"));
        let mut i = input();
        i.last = Some(RunStats {
            cavitation_samples: 2,
            ..RunStats::default()
        });
        assert_eq!(i.status().level, DiagnosticStatus::WARN);
        let mut i = input();
        i.watchdog = "tripped: valve closed";
        assert_eq!(i.status().level, DiagnosticStatus::WARN);
    }

    #[test]
    fn run_stats_take_samples_and_peaks() {
        let mut r = RunStats::default();
        let mut s = HopSample {
            sample: crate::jump::Sample::default(),
            phase: crate::hop::Phase::Stance,
            height: 0.0,
            body_velocity: 0.0,
        };
        s.sample.p_a = 1e7;
        s.sample.p_gas = 1.2e7;
        s.sample.in_contact = true;
        s.sample.velocity = 0.5;
        r.sample(&s);
        assert_eq!(r.peak_pressure, 1.2e7);
        assert_eq!(r.cavitation_samples, 0);
        s.sample.p_a = 0.0;
        r.sample(&s);
        assert_eq!(r.cavitation_samples, 1);
        r.hop(&JumpResult {
            peak_chamber_b_pressure: 2e7,
            ..Default::default()
        });
        assert_eq!(r.peak_pressure, 2e7);
    }
}
