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
//! ([`crate::scenario::actuator::Actuator::stop`]): the valve closes, a vertical leg finishes its
//! flight and lands on the closed valve, and no further push starts. The goal ends
//! CANCELED (cancel) or ABORTED (`~/stop`) with the hops done so far.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ros2_client::action::{
    ActionServerQosPolicies, AsyncActionServer, ExecutingGoalHandle, GoalEndStatus, GoalId,
    NewGoalHandle,
};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{ActionTypeName, QosProfile, RmwRequestId, Server, ServiceMapping};
use tokio::sync::{mpsc, oneshot};
use tokio::time::Instant;

use super::common::{Common, GoalFeedback, Job, Logger};
use super::diagnostics::Stats;
use super::endpoints::{command_qos, ros_name, service_qos, trigger_server};
use super::reply::ReaderWait;
use super::ros_args::NameKind;
use crate::interfaces::messages::*;
use crate::sim::outcome::HopSample;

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

/// Action status: transient_local keep_last(1) as rcl_action's status default, so a
/// late-joining client (and rclpy's transient_local reader) sees the statuses.
fn status_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// How long an ended goal's result waits for its get_result request (and a request for
/// its goal's end, for a goal that never ran here).
pub const RESULT_KEEP: Duration = Duration::from_secs(60);

/// A goal's end, for the result loop.
type Finished = (ExecutingGoalHandle<HopGoal>, GoalEndStatus, HopOutcome);

/// The `~/hop` action server, `~/stop`, and the goal being run.
pub struct HopAction {
    common: Arc<Common>,
    stats: Arc<Stats>,
    server: AsyncActionServer<HopGoal, HopOutcome, HopFeedback>,
    stop: Server<TriggerRequest, TriggerResponse>,
    /// The goal being run.
    running: Mutex<Option<GoalId>>,
    stopper: Stopper,
    /// Ended goals, whose results the result loop hands over (so the next run need not
    /// wait for a client's get_result request).
    finished: mpsc::UnboundedSender<Finished>,
    finished_rx: tokio::sync::Mutex<mpsc::UnboundedReceiver<Finished>>,
}

impl HopAction {
    pub fn new(
        node: &mut ros2_client::Node,
        common: Arc<Common>,
        stats: Arc<Stats>,
    ) -> Result<Self, String> {
        let identity = common.identity();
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
            .map_err(|e| format!("cannot create {full}: {e}"))?;
        let stop = trigger_server(node, identity, "~/stop")?;
        let (finished, finished_rx) = mpsc::unbounded_channel();
        Ok(HopAction {
            common,
            stats,
            finished,
            finished_rx: tokio::sync::Mutex::new(finished_rx),
            server: AsyncActionServer::new(server),
            stop,
            running: Mutex::new(None),
            stopper: Stopper::default(),
        })
    }

    fn log(&self) -> &Logger {
        self.common.log()
    }

    /// The run that a cancel or `~/stop` stops.
    pub fn stopper(&self) -> &Stopper {
        &self.stopper
    }

    /// Accepts or rejects each `~/hop` goal by the queue rule, and hands accepted ones to
    /// the jump loop.
    pub async fn goal_loop(&self, jobs: mpsc::UnboundedSender<Job>) {
        let server = &self.server;
        loop {
            let handle = match server.receive_new_goal().await {
                Ok(h) => h,
                Err(e) => {
                    self.log()
                        .warn(&format!("skipped a ~/hop goal that could not be read: {e}"));
                    continue;
                }
            };
            let Some(job) = self.take_goal(handle).await else {
                continue;
            };
            if jobs.send(job).is_err() {
                return;
            }
        }
    }

    /// The job of a new goal, accepted; `None` when it is rejected (or cannot be read or
    /// accepted).
    async fn take_goal(&self, handle: NewGoalHandle<HopGoal>) -> Option<Job> {
        let server = &self.server;
        let log = self.log();
        let id = handle.goal_id();
        let goal = server.get_new_goal(handle)?;
        log.debug(&format!("~/hop goal {id:?}: {goal:?}"));
        // The reply must find the client's reader (src/node/reply.rs).
        let gate = self.common.gate();
        if gate.wait_for_client(&handle.request_id()).await == ReaderWait::TimedOut {
            log.warn(&format!(
                "~/hop goal {id:?}: the client's reply reader was not discovered; \
                 answering anyway"
            ));
        }
        let admitted = self
            .common
            .admit(goal.mode, goal.target, goal.hops, goal.auto_precharge);
        let (request, settings) = match admitted {
            Ok(a) => a,
            Err(reason) => {
                self.stats.count_refusal(&reason);
                log.warn(&format!("~/hop goal {id:?} rejected: {reason}"));
                if let Err(e) = server.reject_goal(handle).await {
                    log.error(&format!("cannot reject ~/hop goal {id:?}: {e:?}"));
                }
                return None;
            }
        };
        let executing = match server.accept_goal(handle).await {
            Ok(a) => server.start_executing_goal(a).await,
            Err(e) => Err(e),
        };
        let handle = match executing {
            Ok(h) => h,
            Err(e) => {
                self.common.run_over();
                log.error(&format!("cannot accept ~/hop goal {id:?}: {e:?}"));
                return None;
            }
        };
        *self.running.lock().unwrap_or_else(|p| p.into_inner()) = Some(id);
        log.info(&format!(
            "~/hop goal {id:?} accepted: mode {}, target {}, {} hop(s)",
            goal.mode, goal.target, request.hops
        ));
        let period = Duration::from_secs_f64(1.0 / settings.node.feedback_rate_hz);
        Some(Job::new(
            request,
            settings,
            Some(GoalFeedback::new(handle, period)),
        ))
    }

    /// Cancels of the running goal start its safe stop; others are refused.
    pub async fn cancel_loop(&self) {
        let server = &self.server;
        loop {
            let handle = match server.receive_cancel_request().await {
                Ok(h) => h,
                Err(e) => {
                    self.log().warn(&format!(
                        "skipped a ~/hop cancel request that could not be read: {e}"
                    ));
                    continue;
                }
            };
            let running = *self.running.lock().unwrap_or_else(|p| p.into_inner());
            let cancel: Vec<GoalId> = handle.goals().filter(|g| Some(*g) == running).collect();
            let _ = self
                .common
                .gate()
                .wait_for_client(&handle.request_id())
                .await;
            if let Err(e) = server
                .respond_to_cancel_requests(&handle, cancel.iter().copied())
                .await
            {
                self.log()
                    .error(&format!("cannot answer a ~/hop cancel request: {e:?}"));
            }
            for g in cancel {
                self.log().info(&format!(
                    "~/hop goal {g:?}: cancel accepted, stopping at the next safe point"
                ));
                // Nobody waits for this one: the goal's result tells.
                let _ = self.stopper.request(StopCause::Cancel);
            }
        }
    }

    /// `~/stop`: stops the run in progress by the safe path and answers when it is over.
    pub async fn stop_loop(&self) {
        self.common
            .serve_trigger(&self.stop, "~/stop", || async {
                if self.common.is_live() {
                    return TriggerResponse {
                        success: false,
                        message: "control.source is external: the valve follows ~/valve_command \
                              (send 0 to close it; ~/reset restarts the live run)"
                            .into(),
                    };
                }
                let Some(done) = self.stopper.request(StopCause::Service) else {
                    return TriggerResponse {
                        success: true,
                        message: "nothing to stop: no jump is running".into(),
                    };
                };
                self.log()
                    .info("~/stop: stopping the run at the next safe point");
                done.await.unwrap_or_else(|_| TriggerResponse {
                    success: false,
                    message: "the jump loop has stopped".into(),
                })
            })
            .await
    }

    /// Ends the running goal: its result goes to the result loop.
    pub fn finish_goal(
        &self,
        handle: ExecutingGoalHandle<HopGoal>,
        status: GoalEndStatus,
        outcome: HopOutcome,
    ) {
        *self.running.lock().unwrap_or_else(|p| p.into_inner()) = None;
        if self.finished.send((handle, status, outcome)).is_err() {
            self.log().error("the ~/hop result loop has stopped");
        }
    }

    /// Hands each ended goal's result over when its client has asked for it (rclpy and
    /// the ros2 CLI ask right after acceptance): ended goals and requests are matched by
    /// goal id, and either side waits at most [`RESULT_KEEP`] for the other.
    pub async fn result_loop(&self) {
        let server = &self.server;
        let mut rx = self.finished_rx.lock().await;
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
                        self.log().warn(&format!(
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
                        self.log().warn(&format!(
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
            let _ = self.common.gate().wait_for_client(&req).await;
            if let Err(e) = server
                .send_result_response_to(req, handle, status, outcome)
                .await
            {
                self.log()
                    .error(&format!("cannot send ~/hop goal {id:?}'s result: {e:?}"));
            }
        }
    }

    /// Sends the running goal's feedback when it is due.
    pub async fn feedback(&self, goal: &mut GoalFeedback, s: &HopSample, jump_id: u32, hop: u32) {
        if !goal.due() {
            return;
        }
        let fb = HopFeedback::of(s, jump_id, hop);
        if let Err(e) = self.server.publish_feedback(goal.handle(), fb).await {
            self.log().warn(&format!("~/hop feedback not sent: {e:?}"));
        }
    }
}
