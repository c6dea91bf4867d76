//! The actuator behind the node, as a trait (openrr style): the node talks to
//! [`Actuator`], and [`SimulatedActuator`] implements it with the physics core. A real
//! hydraulic leg would implement the same trait over its hardware interface.

use serde::Serialize;

use crate::params::leg::Orientation;
use crate::params::table::Settings;
use crate::scenario::hop::{check_target, simulate_hops, stop_hops};
use crate::scenario::jump::simulate_with_baseline;
use crate::scenario::optimize::{optimal_precharge_for_motion, OptimizeOptions};
use crate::sim::leg::Target;
use crate::sim::options::SimOptions;
use crate::sim::outcome::Run;
use crate::sim::SimError;

/// Jump modes of `JumpCommand.mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum JumpMode {
    /// The paper's jump: valve fully open from t = 0 until the load leaves.
    MaxEffort,
    /// Reach takeoff velocity `target` (m/s).
    TargetVelocity,
    /// Reach apex height `target` (m above the takeoff point), vertical leg.
    TargetHeight,
}

impl JumpMode {
    /// From the message's `uint8 mode`.
    pub fn from_code(code: u8) -> Result<Self, String> {
        match code {
            0 => Ok(JumpMode::MaxEffort),
            1 => Ok(JumpMode::TargetVelocity),
            2 => Ok(JumpMode::TargetHeight),
            c => Err(format!(
                "unknown mode {c} (MODE_MAX_EFFORT=0, MODE_TARGET_VELOCITY=1, MODE_TARGET_HEIGHT=2)"
            )),
        }
    }

    pub fn code(self) -> u8 {
        match self {
            JumpMode::MaxEffort => 0,
            JumpMode::TargetVelocity => 1,
            JumpMode::TargetHeight => 2,
        }
    }
}

/// Most hop cycles one command may ask for.
pub const MAX_HOPS: u32 = 100;

/// A jump command whose fields make sense on their own (what the settings allow is
/// checked when it runs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JumpRequest {
    pub mode: JumpMode,
    /// m/s or m, by mode.
    pub target: f64,
    /// Hop cycles (1 = a single jump).
    pub hops: u32,
    pub auto_precharge: bool,
    /// Trace sample rate (Hz).
    pub sample_rate: f64,
}

impl JumpRequest {
    /// Checks a command's fields; the reason comes back to the user as it is.
    pub fn new(
        mode: u8,
        target: f64,
        hops: u32,
        auto_precharge: bool,
        sample_rate: f64,
    ) -> Result<Self, String> {
        let mode = JumpMode::from_code(mode)?;
        if !target.is_finite() {
            return Err(format!("target must be a finite number, got {target}"));
        }
        if mode != JumpMode::MaxEffort && target <= 0.0 {
            let unit = if mode == JumpMode::TargetHeight {
                "m"
            } else {
                "m/s"
            };
            return Err(format!(
                "target must be > 0 {unit} for {mode:?}, got {target}"
            ));
        }
        if hops > MAX_HOPS {
            return Err(format!(
                "hops = {hops}: at most {MAX_HOPS} hop cycles per command"
            ));
        }
        Ok(JumpRequest {
            mode,
            target,
            hops: hops.max(1),
            auto_precharge,
            sample_rate,
        })
    }

    pub fn target(&self) -> Target {
        match self.mode {
            JumpMode::MaxEffort => Target::MaxEffort,
            JumpMode::TargetVelocity => Target::Velocity(self.target),
            JumpMode::TargetHeight => Target::Height(self.target),
        }
    }
}

/// Why an actuator did not run a command: the caller answers a refusal differently from
/// a failure (the node refuses the one with a warning and reports the other as an error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActuatorError {
    /// The command cannot run as given (a target above the reachable maximum names the
    /// maximum; auto_precharge without an accumulator).
    #[error("{0}")]
    Refused(String),
    /// The optimiser behind auto_precharge failed.
    #[error("auto_precharge: {0}")]
    AutoPrecharge(SimError),
    /// The simulation of an admissible command failed (a timeout, a step failure).
    #[error(transparent)]
    Simulation(SimError),
    /// Any other actuator's own failure (hardware, a lost connection, a task that died).
    #[error("{0}")]
    Failed(String),
}

impl ActuatorError {
    /// A simulation's error as the actuator's: bad settings or options, and a load the
    /// actuator cannot move, are refusals of the command; a timeout or a step failure is
    /// a failure of its run.
    fn of_simulation(e: SimError) -> Self {
        match e {
            SimError::InvalidParameters(_)
            | SimError::InvalidOptions(_)
            | SimError::NoMotion(_) => ActuatorError::Refused(e.to_string()),
            SimError::Timeout(_) | SimError::StepFailure { .. } => ActuatorError::Simulation(e),
        }
    }
}

/// Something that can jump.
pub trait Actuator: Send + Sync {
    /// Runs a command with `settings` and returns its sampled trace and results, or why it
    /// cannot run.
    fn jump(&self, settings: &Settings, request: &JumpRequest) -> Result<Run, ActuatorError>;

    /// The run of `request` (which [`Actuator::jump`] gave as `run`) stopped safely at
    /// `t_stop` (s since its start): the trace from the start and the hops completed,
    /// the trace after `t_stop` being how the stop goes on. By default the run goes on
    /// to the bottom of the current hop's landing and ends there.
    fn stop(
        &self,
        _settings: &Settings,
        _request: &JumpRequest,
        run: &Run,
        t_stop: f64,
    ) -> Result<Run, ActuatorError> {
        Ok(run.until_hop_end(t_stop))
    }
}

/// The physics core as an actuator.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimulatedActuator {
    pub options: SimOptions,
}

impl Actuator for SimulatedActuator {
    fn jump(&self, settings: &Settings, request: &JumpRequest) -> Result<Run, ActuatorError> {
        let opts = SimOptions {
            sample_rate: Some(request.sample_rate),
            ..self.options
        };
        let mut params = settings.actuator;
        let leg = settings.leg;
        let target = request.target();
        if request.auto_precharge {
            if !params.accumulator.enabled {
                return Err(ActuatorError::Refused(
                    "auto_precharge needs accumulator.enabled = true".into(),
                ));
            }
            let best = optimal_precharge_for_motion(
                &params,
                &leg,
                target,
                &opts,
                &OptimizeOptions::default(),
            )
            .map_err(ActuatorError::AutoPrecharge)?;
            params.accumulator.precharge_pressure = best.precharge;
        }
        let paper_jump = request.mode == JumpMode::MaxEffort
            && request.hops == 1
            && leg.orientation == Orientation::Horizontal;
        if paper_jump {
            // The paper's jump, at whatever fidelity the settings ask for.
            return simulate_with_baseline(&params, &opts).map_err(ActuatorError::of_simulation);
        }
        check_target(&params, &leg, target, &opts).map_err(ActuatorError::Refused)?;
        let run = simulate_hops(&params, &leg, target, request.hops, &opts)
            .map_err(ActuatorError::of_simulation)?;
        Ok(run.with_baseline(baseline_energy(&params, &leg, &opts)))
    }

    fn stop(
        &self,
        settings: &Settings,
        request: &JumpRequest,
        run: &Run,
        t_stop: f64,
    ) -> Result<Run, ActuatorError> {
        let mut params = settings.actuator;
        if request.auto_precharge {
            // The precharge the command ran with (the optimiser's, in every report).
            if !run.hops.is_empty() {
                params.accumulator.precharge_pressure = run.accumulator.precharge_pressure;
            }
        }
        let opts = SimOptions {
            sample_rate: Some(request.sample_rate),
            ..self.options
        };
        let stopped = stop_hops(
            &params,
            &settings.leg,
            request.target(),
            request.hops,
            &opts,
            t_stop,
        )
        .map_err(ActuatorError::of_simulation)?;
        Ok(stopped.with_baseline(baseline_energy(&params, &settings.leg, &opts)))
    }
}

/// Kinetic energy (J) of the same leg's max-effort push without accumulator: the work
/// amplification's denominator (NaN when it cannot be computed).
fn baseline_energy(
    params: &crate::params::actuator::ActuatorParams,
    leg: &crate::params::leg::LegParams,
    opts: &SimOptions,
) -> f64 {
    crate::scenario::build::Build::new(params, leg, opts)
        .and_then(|b| crate::scenario::hop::baseline_kinetic_energy(&b))
        .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close_over, plausible, within};
    use crate::sim::outcome::Phase;

    #[test]
    fn requests() {
        assert!(JumpRequest::new(0, 0.0, 0, false, 1000.0).is_ok());
        assert_eq!(JumpRequest::new(0, 0.0, 0, false, 1000.0).unwrap().hops, 1);
        assert!(JumpRequest::new(7, 0.0, 0, false, 1000.0)
            .unwrap_err()
            .contains("unknown mode 7"));
        assert!(JumpRequest::new(1, f64::NAN, 0, false, 1000.0).is_err());
        assert!(JumpRequest::new(1, 0.0, 0, false, 1000.0)
            .unwrap_err()
            .contains("> 0 m/s"));
        assert!(JumpRequest::new(2, -1.0, 0, false, 1000.0)
            .unwrap_err()
            .contains("> 0 m"));
        assert!(JumpRequest::new(0, 0.0, 1000, false, 1000.0).is_err());
    }

    #[test]
    fn simulated_runs() {
        let act = SimulatedActuator::default();
        let mut s = Settings::default();
        // The paper's jump.
        let r = act
            .jump(&s, &JumpRequest::new(0, 0.0, 1, false, 1000.0).unwrap())
            .unwrap();
        assert_eq!(r.hops.len(), 1);
        close_over(
            "the paper's jump against 1.1518 m/s (m/s, its last digit)",
            r.hops[0].takeoff_velocity,
            1.1518,
            1.0,
            5e-5,
        );
        assert_eq!(r.samples_of(0), 0..r.trace.len());
        // A target above the reachable maximum says the maximum.
        let err = act
            .jump(&s, &JumpRequest::new(1, 3.0, 1, false, 1000.0).unwrap())
            .unwrap_err();
        // A refusal, not a failure: the node answers it with a warning.
        assert!(
            matches!(&err, ActuatorError::Refused(m) if m.contains("reachable maximum")),
            "{err:?}"
        );
        // auto_precharge without an accumulator is refused too, and so is a load the
        // actuator cannot lift (2 t on the vertical leg); a run that times out failed.
        let mut no_acc = s.clone();
        no_acc.actuator.accumulator.enabled = false;
        let err = act
            .jump(&no_acc, &JumpRequest::new(0, 0.0, 1, true, 1000.0).unwrap())
            .unwrap_err();
        assert!(matches!(err, ActuatorError::Refused(_)), "{err:?}");
        let mut heavy = s.clone();
        heavy.leg.orientation = Orientation::Vertical;
        heavy.actuator.load.mass = 2000.0;
        let err = act
            .jump(&heavy, &JumpRequest::new(0, 0.0, 2, false, 1000.0).unwrap())
            .unwrap_err();
        assert!(
            matches!(&err, ActuatorError::Refused(m) if m.contains("cannot move the load")),
            "{err:?}"
        );
        let short = SimulatedActuator {
            options: SimOptions {
                max_time: 0.01,
                ..SimOptions::default()
            },
        };
        let err = short
            .jump(
                &Settings::default(),
                &JumpRequest::new(0, 0.0, 1, false, 1000.0).unwrap(),
            )
            .unwrap_err();
        assert!(
            matches!(err, ActuatorError::Simulation(SimError::Timeout(_))),
            "{err:?}"
        );
        // Three hops of the vertical leg, each with its own report and samples.
        s.leg.orientation = Orientation::Vertical;
        let r = act
            .jump(&s, &JumpRequest::new(2, 0.03, 3, false, 1000.0).unwrap())
            .unwrap();
        assert_eq!(r.hops.len(), 3);
        let mut apex: f64 = 0.0;
        for (k, h) in r.hops.iter().enumerate() {
            assert_eq!(h.index, k as u32 + 1);
            apex = apex.max((h.apex_height - 0.03).abs());
            assert!(!r.samples_of(k).is_empty());
            assert!(h.landing_energy_recovered.unwrap_or(0.0) > 0.0);
        }
        // The cutoff is located exactly: measured 3.2e-13 m.
        within("three hops to 30 mm, worst (m)", apex, 4e-12);
        assert_eq!(r.samples_of(2).end, r.trace.len());
        // Auto precharge picks one for the motion.
        let r = act
            .jump(&s, &JumpRequest::new(2, 0.03, 1, true, 1000.0).unwrap())
            .unwrap();
        close_over(
            "auto precharge: apex against 30 mm (m)",
            r.hops[0].apex_height,
            0.03,
            1.0,
            1.7e-13,
        );
        assert_ne!(
            r.accumulator.precharge_pressure,
            s.actuator.accumulator.precharge_pressure
        );
    }

    /// A 3-hop vertical command stopped at `t`.
    fn stopped_at(frac: impl Fn(&Run) -> f64) -> (Run, Run) {
        stopped_with(Settings::default(), frac)
    }

    /// [`stopped_at`] with the settings `s` (vertical leg).
    fn stopped_with(mut s: Settings, frac: impl Fn(&Run) -> f64) -> (Run, Run) {
        let act = SimulatedActuator::default();
        s.leg.orientation = Orientation::Vertical;
        let req = JumpRequest::new(2, 0.03, 3, false, 1000.0).unwrap();
        let full = act.jump(&s, &req).unwrap();
        let t = frac(&full);
        (full.clone(), act.stop(&s, &req, &full, t).unwrap())
    }

    #[test]
    fn a_stop_in_flight_lands_on_the_closed_valve() {
        // Mid-flight of hop 2: between its takeoff and the apex.
        let (full, stopped) = stopped_at(|r| {
            let h = &r.hops[1];
            h.takeoff_time + 0.3 * (r.trace[r.samples_of(1).end - 1].sample.time - h.takeoff_time)
        });
        assert_eq!(stopped.hops.len(), 2);
        // Hop 1 was over before the stop: the same (measured: bit for bit; hop 2's apex
        // 3.2e-13 m off the target).
        let (a, b) = (&full.hops[0], &stopped.hops[0]);
        let stop = |q: &str| format!("a stop in flight: {q}");
        close_over(
            &stop("hop 1 takeoff velocity (m/s)"),
            b.takeoff_velocity,
            a.takeoff_velocity,
            1.0,
            2e-15,
        );
        close_over(
            &stop("hop 1 apex (m)"),
            b.apex_height,
            a.apex_height,
            1.0,
            2e-15,
        );
        // Hop 2 took off as before and landed with its leg held where it took off.
        let (a, b) = (&full.hops[1], &stopped.hops[1]);
        close_over(
            &stop("hop 2 takeoff velocity (m/s)"),
            b.takeoff_velocity,
            a.takeoff_velocity,
            1.0,
            2e-15,
        );
        close_over(
            &stop("hop 2 apex against 30 mm (m)"),
            a.apex_height,
            0.03,
            1.0,
            4e-12,
        );
        assert!(b.landing_energy_recovered.unwrap_or(0.0) > 0.0);
        // The gas took the landing without a pressure above the full run's worst
        // (a longer leg lands over a longer stroke).
        let worst = full
            .hops
            .iter()
            .map(|h| h.peak_gas_pressure)
            .fold(0.0, f64::max);
        assert!(
            b.peak_gas_pressure <= worst * 1.05,
            "{} vs {worst}",
            b.peak_gas_pressure
        );
        // It ends at rest on the ground, the valve closed, no third push.
        let end = stopped.trace.last().unwrap();
        assert_eq!(end.phase, Phase::Landing);
        assert_eq!(end.sample.velocity, 0.0);
        assert_eq!(end.sample.valve_opening, 0.0);
        assert!(end.sample.time < full.trace.last().unwrap().sample.time);
        assert_eq!(stopped.samples_of(1).end, stopped.trace.len());
    }

    #[test]
    fn a_stop_in_stance_cuts_the_push() {
        // 10 ms into hop 2's push.
        let (full, stopped) = stopped_at(|r| r.trace[r.samples_of(1).start].sample.time + 0.01);
        assert_eq!(stopped.hops.len(), 2);
        let h = &stopped.hops[1];
        assert_eq!(h.takeoff_reason.as_str(), "valve_cutoff");
        assert!(h.takeoff_velocity > 0.0 && h.takeoff_velocity < full.hops[1].takeoff_velocity);
        close_over(
            "a stop in stance: the cutoff at the stop (s)",
            h.takeoff_time,
            full.trace[full.samples_of(1).start].sample.time + 0.01,
            1.0,
            2e-15,
        );
        assert_eq!(stopped.trace.last().unwrap().sample.velocity, 0.0);
        // At t = 0 the load is at rest: nothing happens.
        let (_, at_rest) = stopped_at(|_| 0.0);
        assert!(at_rest.hops.is_empty());
        assert_eq!(at_rest.trace.len(), 1);
        // After the end: the whole run.
        let (full, late) = stopped_at(|r| r.trace.last().unwrap().sample.time + 1.0);
        assert_eq!(late.hops.len(), full.hops.len());
    }

    #[test]
    fn a_stop_cuts_the_papers_jump() {
        let act = SimulatedActuator::default();
        let s = Settings::default();
        let req = JumpRequest::new(0, 0.0, 1, false, 1000.0).unwrap();
        let full = act.jump(&s, &req).unwrap();
        let stopped = act.stop(&s, &req, &full, 0.03).unwrap();
        assert_eq!(stopped.hops.len(), 1);
        let h = &stopped.hops[0];
        assert_eq!(h.takeoff_reason.as_str(), "valve_cutoff");
        close_over(
            "the paper's jump stopped: the cutoff at 30 ms (s)",
            h.takeoff_time,
            0.03,
            1.0,
            2e-15,
        );
        assert!(h.takeoff_velocity > 0.1 && h.takeoff_velocity < full.hops[0].takeoff_velocity);
        // Until the stop the trace is the paper's jump's (the same engine and steps).
        let k = stopped.trace.partition_point(|x| x.sample.time < 0.03);
        let mut worst: f64 = 0.0;
        for (a, b) in full.trace[..k].iter().zip(&stopped.trace[..k]) {
            assert_eq!(a.sample.time, b.sample.time);
            worst = worst.max((a.sample.velocity - b.sample.velocity).abs());
        }
        // Measured 5.9e-13 m/s: the stop's run takes other steps near the stop.
        within(
            "the paper's jump stopped: the trace until the stop (m/s)",
            worst,
            6e-12,
        );
    }

    /// Compressible oil and the 150 Hz spool.
    fn compressible() -> Settings {
        let mut s = Settings::default();
        s.actuator.fidelity = crate::params::fidelity::FidelityParams::compressible();
        s.actuator.fidelity.spool.enabled = true;
        s
    }

    #[test]
    fn a_stop_at_rest_on_the_compressible_leg_ends_the_run_at_once() {
        // At t = 0 the load is at rest on the bottom stop: nothing happens, as on the
        // paper leg.
        let (_, at_rest) = stopped_with(compressible(), |_| 0.0);
        assert!(at_rest.hops.is_empty());
        assert_eq!(at_rest.trace.len(), 1);
    }

    #[test]
    fn a_stop_on_the_compressible_leg_lands_on_the_closed_valve() {
        // Mid-flight of hop 2.
        let (full, stopped) = stopped_with(compressible(), |r| {
            let h = &r.hops[1];
            h.takeoff_time + 0.3 * (r.trace[r.samples_of(1).end - 1].sample.time - h.takeoff_time)
        });
        assert_eq!(stopped.hops.len(), 2);
        let (mut dv, mut dt): (f64, f64) = (0.0, 0.0);
        for (a, b) in full.hops.iter().zip(&stopped.hops).take(2) {
            // Until the stop: the same run (same engine, same controller, same steps).
            dv = dv.max((a.takeoff_velocity - b.takeoff_velocity).abs());
            dt = dt.max((a.takeoff_time - b.takeoff_time).abs());
        }
        let stop = |q: &str| format!("a stop on the compressible leg: {q}");
        // Measured: bit for bit; hop 2's apex 1.3e-6 m off the target.
        within(&stop("takeoff velocities until the stop (m/s)"), dv, 2e-15);
        within(&stop("takeoff times until the stop (s)"), dt, 2e-15);
        close_over(
            &stop("hop 2 apex against 30 mm (m)"),
            full.hops[1].apex_height,
            0.03,
            1.0,
            1.3e-5,
        );
        let h = &stopped.hops[1];
        assert!(h.landing_energy_recovered.unwrap_or(0.0) > 0.0, "{h:?}");
        let end = stopped.trace.last().unwrap();
        assert_eq!(end.phase, Phase::Landing);
        assert_eq!(end.sample.velocity, 0.0);
        // The spool has closed behind the command (150 Hz: within a few ms).
        plausible(
            "the spool's opening at rest after the stop",
            end.sample.valve_opening.abs(),
            0.0,
            1e-3,
        );
        assert!(end.sample.time < full.trace.last().unwrap().sample.time);
        // The landing on the closed valve stays below the supply pressure.
        assert!(h.peak_gas_pressure < s_supply(), "{}", h.peak_gas_pressure);

        // 10 ms into hop 2's push: the cutoff comes at once, the body flies off slower.
        let (full, stopped) = stopped_with(compressible(), |r| {
            r.trace[r.samples_of(1).start].sample.time + 0.01
        });
        assert_eq!(stopped.hops.len(), 2);
        let h = &stopped.hops[1];
        let t_stop = full.trace[full.samples_of(1).start].sample.time + 0.01;
        assert_eq!(h.takeoff_reason.as_str(), "valve_cutoff");
        assert!(h.takeoff_time >= t_stop, "{} {t_stop}", h.takeoff_time);
        assert!(h.takeoff_velocity < full.hops[1].takeoff_velocity);
        assert_eq!(stopped.trace.last().unwrap().sample.velocity, 0.0);
    }

    fn s_supply() -> f64 {
        Settings::default().actuator.supply_pressure
    }

    #[test]
    fn until_hop_end_keeps_the_hop_in_progress() {
        let act = SimulatedActuator::default();
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        let req = JumpRequest::new(2, 0.03, 3, false, 1000.0).unwrap();
        let full = act.jump(&s, &req).unwrap();
        let t = full.trace[full.samples_of(1).start + 5].sample.time;
        let cut = full.until_hop_end(t);
        assert_eq!(cut.hops, full.hops[..2]);
        assert_eq!(cut.trace.len(), full.samples_of(1).end);
        assert_eq!(full.until_hop_end(1e9), full);
    }
}
