//! The live node: with `control.source external` the leg runs continuously
//! ([`crate::scenario::live_run::LiveRun`]) and its valve follows `~/valve_command`.
//!
//! - free-running (default): step k+1 is computed at `start + t_(k+1) / real_time_factor`
//!   on the wall clock with the latest good opening (zero-order hold); a step more than
//!   [`STALL`] late (the process was stopped: Ctrl-Z, SIGSTOP, a debugger) moves `start`
//!   on instead of running the missed steps in a burst no controller could answer;
//! - lock-step (`control.lockstep`): after publishing step k (and `/clock` = t_k) the node
//!   waits for the command that answers it (stamped t_k, unstamped, or stamped later
//!   than t_k, e.g. with the wall clock), then advances one step. Stamps of the state
//!   topics are then simulated time. Runs are bit-identical whatever the machine's load.
//!
//! A watchdog closes the valve after `control.command_timeout` of simulated time without
//! a command; a bad opening is refused (logged at most once a second) and the last good
//! one stays. `~/reset` starts the live run again from rest with the current parameters.

use std::sync::Arc;
use std::time::Duration;

use futures::{pin_mut, FutureExt, Stream, StreamExt};
use ros2_client::builtin_interfaces::Time;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{MessageTypeName, Publisher, QosProfile, Server, Subscription};
use tokio::sync::{mpsc, oneshot};
use tokio::time::Instant;

use super::common::{Common, Logger};
use super::endpoints::{command_qos, topic, trigger_server};
use super::state::StateTopics;
use super::throttle::Throttle;
use crate::interfaces::messages::*;
use crate::params::table::{ControlSource, Settings};
use crate::scenario::live_run::{check_opening, LiveRun};
use crate::sim::options::SimOptions;

/// `/clock`: reliable (so rclpy's default subscription matches too), keep_last(1), so a
/// slow reader never holds the simulation back.
fn clock_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

type ResetReply = oneshot::Sender<TriggerResponse>;

/// A `~/valve_command` sample as read.
type ValveItem = ros2_client::ReadResult<(ValveCommand, ros2_client::MessageInfo)>;

/// The `~/valve_command` samples.
type Valves<'a> = dyn Stream<Item = ValveItem> + Unpin + 'a;

/// The `~/reset` requests, for the live loop.
type Resets = mpsc::UnboundedReceiver<ResetReply>;

/// The live run's endpoints and the reset requests between its loops.
pub struct LiveBridge {
    common: Arc<Common>,
    state: Arc<StateTopics>,
    valve: Subscription<ValveCommand>,
    reset: Server<TriggerRequest, TriggerResponse>,
    /// Created only when the node starts in lock-step: `/clock` exists only then.
    clock: Option<Publisher<Clock>>,
    resets: mpsc::UnboundedSender<ResetReply>,
    reset_rx: tokio::sync::Mutex<Resets>,
}

impl LiveBridge {
    /// Creates the endpoints on `node` (`/clock` when the settings now say lock-step).
    pub fn new(
        node: &mut ros2_client::Node,
        common: Arc<Common>,
        state: Arc<StateTopics>,
    ) -> Result<Self, String> {
        let err = |what: &str, e: &dyn std::fmt::Display| format!("cannot create {what}: {e}");
        let identity = common.identity();
        let settings = common.snapshot();
        let (full, t) = topic(
            node,
            identity,
            "~/valve_command",
            (PACKAGE, "ValveCommand"),
            &command_qos(),
        )?;
        let valve = node
            .create_subscription(&t, None)
            .map_err(|e| err(&full, &e))?;
        let reset = trigger_server(node, identity, "~/reset")?;
        let clock = if settings.node.lockstep {
            let n = ros2_client::Name::new("/", "clock").map_err(|e| err("/clock", &e))?;
            let t = node
                .create_topic(
                    &n,
                    MessageTypeName::new("rosgraph_msgs", "Clock"),
                    &clock_qos(),
                )
                .map_err(|e| err("/clock", &e))?;
            Some(
                node.create_publisher(&t, None)
                    .map_err(|e| err("/clock", &e))?,
            )
        } else {
            None
        };
        let (resets, reset_rx) = mpsc::unbounded_channel();
        Ok(LiveBridge {
            common,
            state,
            valve,
            reset,
            clock,
            resets,
            reset_rx: tokio::sync::Mutex::new(reset_rx),
        })
    }

    fn log(&self) -> &Logger {
        self.common.log()
    }

    /// Serves `~/reset`: each request is handed to the live loop, answered when the run
    /// has restarted.
    pub async fn reset_loop(&self) {
        let stopped = || TriggerResponse {
            success: false,
            message: "the live loop has stopped".into(),
        };
        self.common
            .serve_trigger(&self.reset, "~/reset", || async {
                let (tx, rx) = oneshot::channel();
                if self.resets.send(tx).is_ok() {
                    rx.await.unwrap_or_else(|_| stopped())
                } else {
                    stopped()
                }
            })
            .await
    }

    /// Runs the live leg while `control.source` is external; restarts it at each reset.
    pub async fn live_loop(&self) {
        let stream = self.valve.async_stream();
        pin_mut!(stream);
        let mut resets = self.reset_rx.lock().await;
        let mut pending: Option<ResetReply> = None;
        loop {
            let settings = self.common.snapshot();
            let started = self.start_live(&settings);
            let reply = |message: String, success: bool| TriggerResponse { success, message };
            let run = match started {
                Ok(r) => r,
                Err(reason) => {
                    self.common.set_live(false);
                    if let Some(tx) = pending.take() {
                        let _ = tx.send(reply(reason, false));
                    } else if settings.node.control_source == ControlSource::External {
                        self.log()
                            .error(&format!("the live run cannot start: {reason}"));
                    }
                    // Wait for the next reset; valve commands meanwhile are not used.
                    loop {
                        tokio::select! {
                            r = resets.recv() => match r {
                                Some(tx) => { pending = Some(tx); break; }
                                None => return,
                            },
                            c = stream.next() => if c.is_none() { return },
                        }
                    }
                    continue;
                }
            };
            self.common.set_live(true);
            let run_id = self.common.jumps_done() + 1;
            self.common.set_jumps_done(run_id);
            let mode = if settings.node.lockstep {
                "lock-step: one step per ~/valve_command, /clock is simulated time"
            } else {
                "free-running, paced by real_time_factor"
            };
            let msg = format!(
                "live run {run_id}: the valve follows ~/valve_command at {} Hz ({mode}), \
                 from rest at t = 0",
                settings.node.state_rate_hz
            );
            self.log().info(&msg);
            if let Some(tx) = pending.take() {
                let _ = tx.send(reply(format!("reset: {msg}"), true));
            }
            match self
                .drive(run, &settings, run_id, &mut stream, &mut resets)
                .await
            {
                Stop::Reset(tx) => pending = Some(tx),
                Stop::Closed => return,
            }
        }
    }

    /// The live run for `settings`, or why there is none.
    fn start_live(&self, settings: &Settings) -> Result<LiveRun, String> {
        let node = &settings.node;
        if node.control_source != ControlSource::External {
            return Err(
                "control.source is internal: the jump controller drives the valve on ~/jump \
                 commands (set control.source to external, then call ~/reset)"
                    .into(),
            );
        }
        if node.lockstep && self.clock.is_none() {
            return Err(
                "control.lockstep was false when the node started, so it has no /clock \
                 publisher: restart the node with -p control.lockstep:=true"
                    .into(),
            );
        }
        LiveRun::new(settings, node.state_rate_hz, &SimOptions::default())
    }

    /// Steps `run` until a reset (or the end of the loops).
    async fn drive<'a>(
        &self,
        run: LiveRun,
        settings: &'a Settings,
        run_id: u32,
        stream: &'a mut Valves<'a>,
        resets: &'a mut Resets,
    ) -> Stop {
        let node = &settings.node;
        let valve = Valve {
            u: 0.0,
            last: None,
            tripped: false,
            last_refusal_log: None,
            refused_since_log: 0,
        };
        // Commands sent before this run started answer nothing in it.
        while let Some(Some(_)) = stream.next().now_or_never() {}
        self.common.configure_recorder();
        let mut d = Drive {
            stream,
            resets,
            run,
            settings,
            run_id,
            valve,
            start: Instant::now(),
            pending_noted: false,
            waiting_noted: false,
            failed: false,
            hop_lines: Throttle::new(HOP_LINES_PER_SECOND),
        };
        self.publish_live(&d.run.sample(), run_id, node.lockstep)
            .await;
        loop {
            let t = d.run.time();
            if let Some(stop) = self.await_step(&mut d, t).await {
                return stop;
            }
            let u = self.watchdog(&mut d.valve, t, node.command_timeout);
            if d.failed {
                // Held after a failure until a reset.
                return d.resets.recv().await.map_or(Stop::Closed, Stop::Reset);
            }
            self.step(&mut d, u).await;
            let changed = live_relevant(&self.common.snapshot()) != live_relevant(settings);
            if !d.pending_noted && changed {
                d.pending_noted = true;
                self.log()
                    .info("parameter change pending: the live run takes it at the next ~/reset");
            }
        }
    }

    /// Waits until the step from `t` is due, taking the valve commands that arrive
    /// meanwhile: lock-step, for the command that answers it; free-running, until its
    /// wall-clock time; unpaced, not at all. A reset (or the end of the loops) instead.
    async fn await_step(&self, d: &mut Drive<'_>, t: f64) -> Option<Stop> {
        let node = &d.settings.node;
        if node.lockstep {
            self.await_answer(d, t).await
        } else if node.real_time_factor > 0.0 {
            self.await_deadline(d, t).await
        } else {
            // As fast as possible: take what has arrived, let the other loops run.
            if let Some(r) = d.resets.recv().now_or_never() {
                return Some(r.map_or(Stop::Closed, Stop::Reset));
            }
            while let Some(c) = d.stream.next().now_or_never() {
                match c {
                    None => return Some(Stop::Closed),
                    Some(c) => {
                        self.take_command(c, t, &mut d.valve, None);
                    }
                }
            }
            if d.run.steps() % 16 == 15 {
                tokio::task::yield_now().await;
            }
            None
        }
    }

    /// Lock-step: waits for the command that answers the step at `t`.
    async fn await_answer(&self, d: &mut Drive<'_>, t: f64) -> Option<Stop> {
        let timeout = d.settings.node.lockstep_timeout;
        let limit = Duration::from_secs_f64(timeout);
        let mut deadline = Instant::now() + limit;
        loop {
            tokio::select! {
                biased;
                input = next_input(d.resets, d.stream) => match input {
                    Err(stop) => return Some(stop),
                    Ok(c) => if self.take_command(c, t, &mut d.valve, Some(t)) { return None },
                },
                _ = tokio::time::sleep_until(deadline) => {
                    if d.valve.last.is_none() {
                        // No controller heard yet (it may have joined after this
                        // state went out): say it again and keep waiting, so the
                        // run starts with its first command.
                        if !d.waiting_noted {
                            d.waiting_noted = true;
                            self.log().info(&format!(
                                "lock-step: waiting for the first ~/valve_command \
                                 (t = {t:.6} s is republished every {timeout} s)"));
                        }
                        self.publish_live(&d.run.sample(), d.run_id, true).await;
                        deadline = Instant::now() + limit;
                        continue;
                    }
                    self.log().warn(&format!(
                        "lock-step: no ~/valve_command for t = {t:.6} s within {timeout} s; \
                         holding the last opening {}", d.valve.u));
                    return None;
                }
            }
        }
    }

    /// Free-running: waits for the wall-clock time of the step from `t` (a stall moves
    /// the schedule on).
    async fn await_deadline(&self, d: &mut Drive<'_>, t: f64) -> Option<Stop> {
        let rtf = d.settings.node.real_time_factor;
        let mut deadline = d.start + Duration::from_secs_f64((t + d.run.period()) / rtf);
        let late = Instant::now().saturating_duration_since(deadline);
        if late > STALL {
            d.start += late;
            deadline += late;
            self.log().warn(&format!(
                "free-running: the node did not run for {:.3} s (stopped, or starved \
                 of CPU); simulated time goes on from t = {t:.6} s without catching up",
                late.as_secs_f64()
            ));
        }
        loop {
            tokio::select! {
                biased;
                input = next_input(d.resets, d.stream) => match input {
                    Err(stop) => return Some(stop),
                    Ok(c) => { self.take_command(c, t, &mut d.valve, None); }
                },
                _ = tokio::time::sleep_until(deadline) => return None,
            }
        }
    }

    /// One step with the opening `u`: its state, and the JumpResult of each hop that
    /// took off in it; a failure holds the run until a reset.
    async fn step(&self, d: &mut Drive<'_>, u: f64) {
        let lockstep = d.settings.node.lockstep;
        let run_id = d.run_id;
        let log = self.log();
        match d.run.step(u) {
            Ok(out) => {
                self.publish_live(&out.sample, run_id, lockstep).await;
                for (h, periods) in &out.takeoffs {
                    let header = self.live_header(out.sample.sample.time, lockstep);
                    // No command: mode, target and hops 0; a sample each period.
                    let mut r = JumpResult::of_hop(h, 0, None, run_id, header);
                    r.sample_count = u32::try_from(*periods).unwrap_or(u32::MAX);
                    r.message = r.description();
                    r.message = format!("live run {run_id}, hop {}: {}", r.hop, r.message);
                    if let Some(line) = d.hop_lines.line(Instant::now().into_std(), &r.message) {
                        log.info(&line);
                    }
                    self.state.publish_result(r).await;
                }
                if let Some(line) = d.hop_lines.flush(Instant::now().into_std(), "hop lines") {
                    log.info(&format!("live run {run_id}: {line}"));
                }
                if d.run.is_over() && out.takeoffs.len() == 1 {
                    log.info(&format!(
                        "live run {run_id}: the load has left; call ~/reset to start again"
                    ));
                }
            }
            Err(e) => {
                log.error(&format!(
                    "live run {run_id} stopped: {e}; call ~/reset to start again"
                ));
                d.failed = true;
            }
        }
    }

    /// Takes one valve command read at simulated time `t`; in lock-step (`step` = t_k)
    /// returns whether it answers step k.
    fn take_command(&self, item: ValveItem, t: f64, valve: &mut Valve, step: Option<f64>) -> bool {
        let cmd = match item {
            Ok((cmd, _)) => cmd,
            Err(e) => {
                self.log().warn(&format!(
                    "skipped a ~/valve_command message that could not be read: {e}"
                ));
                return false;
            }
        };
        if let Some(tk) = step {
            // Unstamped, stamped with t_k, or later (a wall-clock stamp): it answers
            // step k. Stamped with an earlier step's time: a late answer, not used.
            let s = cmd.header.stamp.to_nanos();
            if s != 0 && s < stamp(tk).to_nanos() {
                return false;
            }
        }
        match check_opening(cmd.opening) {
            Ok(u) => {
                valve.u = u;
                valve.last = Some(t);
                true
            }
            Err(reason) => {
                valve.refused_since_log += 1;
                let now = Instant::now();
                let due = valve
                    .last_refusal_log
                    .is_none_or(|l| now.duration_since(l) >= Duration::from_secs(1));
                if due {
                    self.log().warn(&format!(
                        "~/valve_command refused: {reason}; keeping the last good opening {} \
                         ({} refused since the last line)",
                        valve.u, valve.refused_since_log
                    ));
                    valve.last_refusal_log = Some(now);
                    valve.refused_since_log = 0;
                }
                // A refused command still answers its lock-step step (with the old
                // opening): the controller has spoken.
                step.is_some()
            }
        }
    }

    /// The opening for the next step: the last good one, or closed after
    /// `timeout` of simulated time without a command (said once each way).
    fn watchdog(&self, valve: &mut Valve, t: f64, timeout: f64) -> f64 {
        let silent = valve.last.is_none_or(|l| t - l > timeout + 1e-12);
        if silent && !valve.tripped && t >= timeout - 1e-12 {
            valve.tripped = true;
            self.log().warn(&format!(
                "watchdog: no ~/valve_command for {timeout} s of simulated time (t = {t:.4} s): \
                 valve closed"
            ));
        } else if !silent && valve.tripped {
            valve.tripped = false;
            self.log().info(&format!(
                "watchdog: ~/valve_command is back at t = {t:.4} s: the valve follows it again"
            ));
        }
        self.common.set_tripped(valve.tripped);
        if valve.tripped || valve.last.is_none() {
            0.0
        } else {
            valve.u
        }
    }

    fn live_header(&self, t: f64, lockstep: bool) -> Header {
        if lockstep {
            Header {
                stamp: stamp(t),
                frame_id: self.common.identity().name.clone(),
            }
        } else {
            self.common.header()
        }
    }

    /// The state topics of one live sample (and `/clock` in lock-step).
    async fn publish_live(&self, s: &crate::sim::outcome::HopSample, run_id: u32, lockstep: bool) {
        let t = s.sample.time;
        if lockstep {
            if let Some(c) = &self.clock {
                if let Err(e) = c.async_publish(Clock { clock: stamp(t) }).await {
                    self.log().error(&format!("cannot publish /clock: {e:?}"));
                }
            }
        }
        let header = self.live_header(t, lockstep);
        if let Some(e) = self.state.publish_sample(s, run_id, &header).await.first() {
            self.log().error(&format!(
                "live run {run_id}: state not sent at t = {t}: {e}"
            ));
        }
    }
}
/// What comes first for a live run: a reset (or the end of the loops), or a valve
/// command.
async fn next_input(resets: &mut Resets, stream: &mut Valves<'_>) -> Result<ValveItem, Stop> {
    tokio::select! {
        biased;
        r = resets.recv() => Err(r.map_or(Stop::Closed, Stop::Reset)),
        c = stream.next() => c.ok_or(Stop::Closed),
    }
}

/// Simulated time as a stamp.
fn stamp(t: f64) -> Time {
    Time::from_nanos((t * 1e9).round() as i64)
}

/// The settings that a live run fixes at its start (recording and the joint-state rate
/// apply as they change).
fn live_relevant(s: &Settings) -> Settings {
    let mut s = s.clone();
    s.node.record_path.clear();
    s.node.record_split_per_jump = false;
    s.node.record_max_bag_size = 0.0;
    s.node.record_max_bag_duration = 0.0;
    s.node.record_sync = false;
    s.node.joint_state_rate_hz = 0.0;
    s
}

/// Hop lines of a live run on `/rosout` at most per wall-clock second (the rest counted).
const HOP_LINES_PER_SECOND: u32 = 5;

/// Free-running: a step this late is a stall (a stopped process), not scheduling jitter
/// (a few ms even on a loaded machine), and the schedule moves on by it.
const STALL: Duration = Duration::from_millis(100);

/// Why a live run stopped driving.
enum Stop {
    /// `~/reset`: answer once the run has restarted.
    Reset(ResetReply),
    /// The loops are going down.
    Closed,
}

/// The valve command state of one live run.
struct Valve {
    /// Last good opening.
    u: f64,
    /// Simulated time the last good command arrived at.
    last: Option<f64>,
    /// The watchdog has closed the valve.
    tripped: bool,
    /// Wall time of the last refusal logged.
    last_refusal_log: Option<Instant>,
    refused_since_log: u32,
}

/// One live run being driven, its inputs, and what it keeps from step to step.
struct Drive<'a> {
    stream: &'a mut Valves<'a>,
    resets: &'a mut Resets,
    run: LiveRun,
    settings: &'a Settings,
    run_id: u32,
    valve: Valve,
    /// Free-running: the wall time of t = 0 (moved on by a stall).
    start: Instant,
    /// "parameter change pending" has been said.
    pending_noted: bool,
    /// Lock-step: "waiting for the first ~/valve_command" has been said.
    waiting_noted: bool,
    /// A step failed: the run is held until a reset.
    failed: bool,
    /// A bouncing leg can take off many times a second: its hop lines are throttled
    /// (every hop still has its JumpResult).
    hop_lines: Throttle,
}
