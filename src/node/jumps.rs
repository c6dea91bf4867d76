//! Jump commands: `~/jump` (hopper_actuator/msg/JumpCommand) in, and the jump loop that
//! runs them and `~/hop` goals (src/node/action.rs) one at a time, publishing each run
//! on the state topics (src/node/state.rs) on the wall clock; `~/optimize_precharge`.

use std::sync::Arc;
use std::time::Duration;

use futures::{pin_mut, StreamExt};
use ros2_client::action::GoalEndStatus;
use ros2_client::{Server, ServiceMapping, ServiceTypeName, Subscription};
use tokio::sync::mpsc;
use tokio::time::Instant;

use super::action::{HopAction, StopCause};
use super::common::{Common, Job, Logger};
use super::diagnostics::{RunStats, Stats};
use super::endpoints::{command_qos, ros_name, service_qos, topic};
use super::parameters::ParameterServer;
use super::reply::ReaderWait;
use super::ros_args::NameKind;
use super::state::StateTopics;
use crate::interfaces::messages::*;
use crate::params::table::{spec, ParamValue, Settings};
use crate::scenario::actuator::{Actuator, ActuatorError, JumpRequest};
use crate::scenario::optimize::{optimal_precharge_for_leg, OptimizeOptions};
use crate::scenario::safe_stop;
use crate::sim::options::SimOptions;
use crate::sim::outcome::{HopSample, Run};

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

/// What the publication of a run did.
struct Published {
    /// The JumpResults of the hops done.
    results: Vec<JumpResult>,
    /// Stopped early: why, at which simulated time (s).
    stopped: Option<(StopCause, f64)>,
    /// The last state published.
    last: Option<HopSample>,
}

impl Published {
    /// What the run of jump `jump_id` (of `hops` hops) did, in one line.
    fn message(&self, jump_id: u32, hops: u32) -> String {
        let done = self.results.len();
        match self.stopped {
            Some((cause, t)) => {
                let by = match cause {
                    StopCause::Cancel => "cancelled",
                    StopCause::Service => "stopped by ~/stop",
                };
                let rest = self.last.map_or(String::new(), |s| {
                    format!(
                        "; at rest at t = {:.4} s, x = {:.4} m, height {:.4} m, valve closed",
                        s.sample.time, s.sample.position, s.height
                    )
                });
                format!("jump {jump_id} {by} at t = {t:.4} s: {done} of {hops} hop(s) done{rest}")
            }
            None => format!("jump {jump_id}: {done} of {hops} hop(s) done"),
        }
    }
}

/// `~/jump` and `~/optimize_precharge`, and the jump loop.
pub struct JumpCommands {
    common: Arc<Common>,
    stats: Arc<Stats>,
    state: Arc<StateTopics>,
    actuator: Arc<dyn Actuator>,
    jump_sub: Subscription<JumpCommand>,
    optimize: Server<OptimizePrechargeRequest, OptimizePrechargeResponse>,
}

impl JumpCommands {
    /// Creates the endpoints on `node`.
    pub fn new(
        node: &mut ros2_client::Node,
        common: Arc<Common>,
        stats: Arc<Stats>,
        state: Arc<StateTopics>,
        actuator: Arc<dyn Actuator>,
    ) -> Result<Self, String> {
        let err = |what: &str, e: &dyn std::fmt::Display| format!("cannot create {what}: {e}");
        let identity = common.identity();
        let (_, t) = topic(
            node,
            identity,
            "~/jump",
            (PACKAGE, "JumpCommand"),
            &command_qos(),
        )?;
        let jump_sub = node
            .create_subscription(&t, None)
            .map_err(|e| err("~/jump", &e))?;

        let (full, n) = ros_name(identity, "~/optimize_precharge", NameKind::Service)?;
        let optimize = node
            .create_server(
                ServiceMapping::Enhanced,
                &n,
                &ServiceTypeName::new(PACKAGE, "OptimizePrecharge"),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| err(&full, &e))?;
        Ok(JumpCommands {
            common,
            stats,
            state,
            actuator,
            jump_sub,
            optimize,
        })
    }

    fn log(&self) -> &Logger {
        self.common.log()
    }

    async fn refuse(&self, reason: String) {
        self.stats.count_refusal(&reason);
        self.log().warn(&format!("jump command refused: {reason}"));
        self.state
            .publish_result(JumpResult::refused(&reason, self.common.header()))
            .await;
    }

    /// Admits each `~/jump` command by the queue rule ([`Common::admit`]) and hands it
    /// to the jump loop; refuses it with the reason otherwise.
    pub async fn command_loop(&self, jobs: mpsc::UnboundedSender<Job>) {
        let stream = self.jump_sub.async_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            let cmd = match item {
                Ok((cmd, _info)) => cmd,
                Err(e) => {
                    // The reader has already moved past the bad sample.
                    self.log().warn(&format!(
                        "skipped a ~/jump message that could not be read: {e}"
                    ));
                    continue;
                }
            };
            self.log().debug(&format!("jump command: {cmd:?}"));
            self.record_command(&cmd);
            let admitted = self
                .common
                .admit(cmd.mode, cmd.target, cmd.hops, cmd.auto_precharge);
            let (request, settings) = match admitted {
                Ok(a) => a,
                Err(reason) => {
                    self.refuse(reason).await;
                    continue;
                }
            };
            if jobs.send(Job::new(request, settings, None)).is_err() {
                self.common.run_over();
                return;
            }
        }
    }

    /// Applies the current record.* settings (a changed path starts a new bag) and
    /// records the command. A jump that is not recorded is said at its result.
    fn record_command(&self, cmd: &JumpCommand) {
        self.common.configure_recorder();
        let log = self.log();
        log.notes(log.recorder().command(cmd));
    }

    /// Runs each job (of `~/jump` or of a `~/hop` goal of `hop`) to its end.
    pub async fn jump_loop(&self, mut jobs: mpsc::UnboundedReceiver<Job>, hop: &HopAction) {
        while let Some(job) = jobs.recv().await {
            self.run_jump(job, hop).await;
            self.common.run_over();
        }
    }

    async fn run_jump(&self, mut job: Job, hop: &HopAction) {
        hop.stopper().begin();
        let actuator = Arc::clone(&self.actuator);
        let settings = job.settings().clone();
        let request = job.request();
        let outcome = tokio::task::spawn_blocking(move || actuator.jump(&settings, &request))
            .await
            .unwrap_or_else(|e| {
                Err(ActuatorError::Failed(format!(
                    "the simulation task failed: {e}"
                )))
            });
        let run = match outcome {
            Ok(r) => r,
            Err(e) => return self.cannot_run(e, job, hop).await,
        };
        let jump_id = self.common.jumps_done() + 1;
        let published = self.publish_run(run, &mut job, jump_id, hop).await;
        self.common.set_jumps_done(jump_id);
        let message = published.message(jump_id, request.hops);
        if published.stopped.is_some() {
            self.log().info(&message);
        }
        hop.stopper().finish(&message);
        if let Some(goal) = job.into_goal() {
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
            hop.finish_goal(goal.handle(), status, outcome);
        }
    }

    /// The job's run could not be computed: refused (or failed) with the reason.
    async fn cannot_run(&self, e: ActuatorError, job: Job, hop: &HopAction) {
        let reason = format!("the jump cannot be run: {e}");
        if let ActuatorError::Refused(_) = e {
            self.refuse(reason.clone()).await;
        } else {
            // An admissible command whose run failed: an error, not a refusal
            // (it is not counted as one on /diagnostics).
            self.log().error(&reason);
            self.state
                .publish_result(JumpResult::refused(&reason, self.common.header()))
                .await;
        }
        hop.stopper().finish(&format!("nothing to stop: {reason}"));
        if let Some(goal) = job.into_goal() {
            let outcome = HopOutcome {
                success: false,
                message: reason,
                hops: Vec::new(),
            };
            hop.finish_goal(goal.handle(), GoalEndStatus::Aborted, outcome);
        }
    }

    /// Publishes each sample at `start + time / rtf` (absolute deadlines: no drift), and
    /// each hop's JumpResult right after that hop's last sample; rtf = 0 publishes as fast
    /// as the writers take them. A stop (cancel, ~/stop) between two samples replaces the
    /// rest of the run by its safe stop from the simulated time reached
    /// ([`Actuator::stop`]), published on the same clock.
    async fn publish_run(
        &self,
        mut run: Run,
        job: &mut Job,
        jump_id: u32,
        hop: &HopAction,
    ) -> Published {
        let rtf = job.settings().node.real_time_factor;
        let request = job.request();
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
                if let Some(cause) = hop.stopper().requested() {
                    let clock = (rtf > 0.0).then(|| start.elapsed().as_secs_f64() * rtf);
                    (run, k) = self.stop_run(run, job, cause, clock, &mut out).await;
                    stats.stopped = true;
                    continue;
                }
            }
            let s = run.trace[k];
            // Hops whose samples are all out (none for a hop with no samples of its own).
            while next_hop < run.hops.len() && run.samples_of(next_hop).end <= k {
                let r = self.publish_hop(&run, next_hop, &request, jump_id).await;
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
            for e in self
                .state
                .publish_sample(&s, jump_id, &self.common.header())
                .await
            {
                failures += 1;
                first_error.get_or_insert(e);
            }
            stats.sample(&s);
            if let Some(goal) = job.goal_mut() {
                hop.feedback(goal, &s, jump_id, next_hop as u32 + 1).await;
            }
            out.last = Some(s);
            k += 1;
        }
        for h in next_hop..run.hops.len() {
            let r = self.publish_hop(&run, h, &request, jump_id).await;
            stats.hop(&r);
            out.results.push(r);
        }
        self.stats.set_last_run(stats);
        if let Some(e) = first_error {
            self.log().error(&format!(
                "jump {jump_id}: {failures} state messages not sent; first: {e}"
            ));
        }
        out
    }

    /// A stop (`cause`) asked for after what `out` has published: the rest of `run`
    /// becomes its safe stop from the simulated time reached (the replay `clock`, or what
    /// is out when unpaced; not before what is out). The stopped run, and the index of
    /// its sample to go on with.
    async fn stop_run(
        &self,
        run: Run,
        job: &Job,
        cause: StopCause,
        clock: Option<f64>,
        out: &mut Published,
    ) -> (Run, usize) {
        let published = out.last.map(|s| s.sample.time);
        let t_stop = safe_stop::stop_time(published, clock);
        let run = self.stopped_run(run, job, t_stop).await;
        out.stopped = Some((cause, t_stop));
        // Go on after the last sample out (the stop's trace is the same before t_stop).
        let k = safe_stop::resume_index(&run.trace, published);
        (run, k)
    }

    /// `run` stopped safely at `t_stop` (the engine's continuation; the run to the end of
    /// the current hop if that fails).
    async fn stopped_run(&self, run: Run, job: &Job, t_stop: f64) -> Run {
        let actuator = Arc::clone(&self.actuator);
        let settings = job.settings().clone();
        let request = job.request();
        let t0 = std::time::Instant::now();
        let mut cut = run.clone();
        cut.trace.clear();
        cut.hops.clear();
        let (run, outcome) = tokio::task::spawn_blocking(move || {
            let stopped = actuator.stop(&settings, &request, &run, t_stop);
            (run, stopped)
        })
        .await
        .unwrap_or_else(|e| {
            (
                cut,
                Err(ActuatorError::Failed(format!("the stop task failed: {e}"))),
            )
        });
        match outcome {
            Ok(stopped) => {
                self.log().debug(&format!(
                    "safe stop at t = {t_stop:.4} s computed in {:.1} ms",
                    t0.elapsed().as_secs_f64() * 1e3
                ));
                stopped
            }
            Err(e) => {
                self.log().error(&format!(
                    "the safe stop at t = {t_stop:.4} s could not be simulated ({e}); \
                     the run ends with the current hop"
                ));
                run.until_hop_end(t_stop)
            }
        }
    }

    /// Publishes hop `k` of `run`'s JumpResult.
    async fn publish_hop(
        &self,
        run: &Run,
        k: usize,
        request: &JumpRequest,
        jump_id: u32,
    ) -> JumpResult {
        let result = JumpResult::of_hop(run, k, Some(request), jump_id, self.common.header());
        self.log().info(&result.message);
        self.state.publish_result(result.clone()).await;
        result
    }

    /// Answers each `~/optimize_precharge` request (applied through `params` when asked).
    pub async fn optimize_loop(&self, params: &ParameterServer) {
        let stream = self.optimize.receive_request_stream();
        pin_mut!(stream);
        while let Some(item) = stream.next().await {
            match item {
                Ok((id, req)) => {
                    let resp = self.optimize_precharge(req, params).await;
                    let (wait, sent) = self.common.gate().send(&self.optimize, id, resp).await;
                    if wait == ReaderWait::TimedOut {
                        self.log().warn(&format!(
                            "~/optimize_precharge: the client's reply reader was not \
                             discovered within {} s; replied anyway, it may not arrive",
                            self.common.gate().wait_limit().as_secs_f64()
                        ));
                    }
                    if let Err(e) = sent {
                        self.log()
                            .error(&format!("cannot answer ~/optimize_precharge: {e}"));
                    }
                }
                Err(e) => self.log().warn(&format!(
                    "skipped an ~/optimize_precharge request that could not be read: {e}"
                )),
            }
        }
    }

    async fn optimize_precharge(
        &self,
        req: OptimizePrechargeRequest,
        params: &ParameterServer,
    ) -> OptimizePrechargeResponse {
        let fail = |message: String| OptimizePrechargeResponse {
            success: false,
            message,
            ..Default::default()
        };
        let settings = self.common.snapshot();
        let volume = match optimize_volume(&settings, req.volume) {
            Ok(v) => v,
            Err(reason) => {
                self.log()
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
                self.log()
                    .warn(&format!("~/optimize_precharge failed: {e}"));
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
            match params.set_internal(changes).await {
                Ok(()) => resp.message.push_str("; applied"),
                Err(reason) => {
                    resp.success = false;
                    resp.message = format!("{}; not applied: {reason}", resp.message);
                }
            }
        }
        if resp.success {
            self.log()
                .info(&format!("~/optimize_precharge: {}", resp.message));
        } else {
            self.log()
                .warn(&format!("~/optimize_precharge: {}", resp.message));
        }
        resp
    }
}
