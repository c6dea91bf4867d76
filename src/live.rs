//! A live run: the leg stepped one control period at a time with its valve under an
//! external command (zero-order hold over each period), as a simulated robot that a
//! user's own controller drives. Plain Rust: the node ([`crate::node::live`]) paces it,
//! feeds it the commands and publishes what it returns.
//!
//! The run is the paper-fidelity leg ([`PaperLeg`]) that the jump controller runs, with
//! two additions that only a live run needs:
//! - rest: in stance at v = 0, a valve command that cannot lift the load (closed or
//!   reversed valve, or a push below the weight) leaves the leg where it is. The oil is
//!   incompressible and the leg massless, so a closed valve is a hydraulic lock and the
//!   load sits on it (at x = 0: on the end stop). Only time advances.
//! - no end: where the jump's run ends (the vertical leg too weak to push again, or
//!   bottomed out) the live run goes on from that state in stance. The horizontal load
//!   leaves for good at separation; the run then holds its last state until a reset.

use std::ops::Range;

use crate::actuator::{hop_report, HopReport};
use crate::config::Settings;
use crate::hop::{simulate_hops, HopResult, HopSample, Orientation, Phase, Target};
use crate::integrator::Dopri5;
use crate::model::AccumulatorMode;
use crate::sim::leg::LegReport;
use crate::sim::paper::{self, PaperLeg};
use crate::sim::{Record, SimOptions, Simulation, Status};
use crate::ActuatorParams;

type PSim = Simulation<PaperLeg, Dopri5<{ paper::N }>, { paper::N }, { paper::K }>;

/// Largest |u| of a valve command.
pub const MAX_OPENING: f64 = 1.0;

/// Checks an external valve opening: finite and in [-1, 1].
pub fn check_opening(u: f64) -> Result<f64, String> {
    if !u.is_finite() {
        return Err(format!("opening {u} is not a finite number"));
    }
    if u.abs() > MAX_OPENING {
        return Err(format!("opening {u} is outside [-1, 1]"));
    }
    Ok(u)
}

/// What one control period produced.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOut {
    /// The state at the period's end.
    pub sample: HopSample,
    /// A report for every takeoff in the period (vertical: each hop's takeoff,
    /// horizontal: the one separation).
    pub takeoffs: Vec<HopReport>,
}

/// A live run of the leg.
#[derive(Debug, Clone)]
pub struct LiveRun {
    sim: PSim,
    params: ActuatorParams,
    vertical: bool,
    /// Control period (s).
    dt: f64,
    /// Periods done: the time is `k * dt`, so it never drifts.
    k: u64,
    /// Step at which the current push started (the report's sample range).
    push_start: u64,
    /// The load has left (horizontal): the run holds its state until a reset.
    over: bool,
    /// Kinetic energy of the same leg's max-effort push without accumulator (J): the
    /// work amplification's denominator.
    baseline: f64,
}

impl LiveRun {
    /// The leg at rest at x = 0 (valve closed), stepped at `rate_hz`.
    pub fn new(settings: &Settings, rate_hz: f64, opts: &SimOptions) -> Result<Self, String> {
        let params = settings.actuator;
        let leg = settings.leg;
        settings.validate()?;
        if params.needs_compressible_model() {
            return Err(
                "control.source external runs the paper-fidelity leg: switch the fidelity.* \
                 effects off (and cylinder friction / accumulator.thermal_time_constant to 0)"
                    .into(),
            );
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(format!("state_rate_hz must be > 0, got {rate_hz}"));
        }
        let baseline = simulate_hops(
            &params.without_accumulator(),
            &leg,
            Target::MaxEffort,
            1,
            &SimOptions {
                sample_rate: None,
                ..*opts
            },
        )
        .map(|b| b.hops[0].kinetic_energy)
        .unwrap_or(f64::NAN);
        // The jump controller's opening is never used: the valve is external from t = 0.
        let model = PaperLeg::new(&params, &leg, u32::MAX, 1.0);
        let (y, ctx, _) = model.initial(None);
        let mut sim = Simulation::new(model, y, ctx, model.stepper(opts.rtol, opts.max_step), None);
        sim.without_trace();
        sim.set_valve(Some(0.0));
        Ok(LiveRun {
            sim,
            params,
            vertical: leg.orientation == Orientation::Vertical,
            dt: 1.0 / rate_hz,
            k: 0,
            push_start: 0,
            over: false,
            baseline,
        })
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// Control period (s).
    pub fn period(&self) -> f64 {
        self.dt
    }

    /// Periods done.
    pub fn steps(&self) -> u64 {
        self.k
    }

    /// The load has left for good (horizontal leg after separation).
    pub fn is_over(&self) -> bool {
        self.over
    }

    /// The state now, stamped with the run's time.
    pub fn sample(&self) -> HopSample {
        let mut s = self.sim.sample_now();
        s.sample.time = self.time();
        s
    }

    /// The leg cannot move this period: stance at rest with a command that cannot lift
    /// the load (see the module docs).
    fn rests(&self, u: f64) -> bool {
        let y = self.sim.state();
        let ctx = self.sim.ctx();
        if ctx.phase != Phase::Stance || y[paper::idx::V] != 0.0 {
            return false;
        }
        let m = self.sim.model();
        let mut core = crate::model::State::zeros();
        core[0] = y[paper::idx::X];
        core[2] = y[paper::idx::GAS];
        let mode = m.sys.mode_for(&core, u);
        if u <= 0.0 {
            // A closed or reversed valve: only a charged accumulator can push.
            return mode != AccumulatorMode::Holding
                || m.sys.outputs(&core, mode, u).net_push <= m.sys.load.mass * m.g;
        }
        m.sys.outputs(&core, mode, u).net_push <= m.sys.load.mass * m.g
    }

    /// One control period with the valve at `u` (checked with [`check_opening`]).
    pub fn step(&mut self, u: f64) -> Result<StepOut, String> {
        let u = check_opening(u)?;
        let t1 = (self.k + 1) as f64 * self.dt;
        let mut takeoffs = Vec::new();
        if self.over || self.rests(u) {
            let y = *self.sim.state();
            self.sim.set_valve(Some(u));
            self.sim.resume_at(t1, y, |_, _| {});
        } else {
            loop {
                // In flight the massless leg can be retracted or held, not extended: the
                // free piston would put the foot back on the ground at once (the jump
                // controller holds a short leg for the same reason).
                let u_eff = if self.sim.ctx().phase == Phase::Flight {
                    u.min(0.0)
                } else {
                    u
                };
                self.sim.set_valve(Some(u_eff));
                let mut rec = Record::default();
                let status = self
                    .sim
                    .advance(t1, &mut rec, |r| matches!(r, LegReport::Takeoff(_)))
                    .map_err(|e| format!("the live run failed at t = {:.6} s: {e}", self.time()))?;
                for r in &rec.reports {
                    self.on_report(r, &mut takeoffs);
                }
                match status {
                    Status::Reached => break,
                    Status::Stopped => continue,
                    Status::Ended if !self.vertical => {
                        self.over = true;
                        break;
                    }
                    Status::Ended => self.rearm(),
                }
            }
        }
        self.k += 1;
        Ok(StepOut {
            sample: self.sample(),
            takeoffs,
        })
    }

    fn on_report(&mut self, r: &LegReport, takeoffs: &mut Vec<HopReport>) {
        let (h, done) = match r {
            LegReport::Takeoff(h) => (h, false),
            // Horizontal: the push's end is its takeoff.
            LegReport::HopDone(h) if !self.vertical => (h, true),
            LegReport::HopDone(h) => {
                self.push_start = self.k + 1;
                let _ = h;
                return;
            }
            _ => return,
        };
        let mut h: HopResult = *h;
        if !done {
            // The hop's supply work and peaks so far (booked at its end otherwise).
            h.supply_energy = self.sim.state()[paper::idx::ES] - self.sim.ctx().supply_at_push;
            h.book_peaks(self.sim.peaks());
        }
        let residual = self
            .sim
            .model()
            .energy(self.sim.state(), self.sim.ctx())
            .0
            .residual;
        let samples: Range<usize> = self.push_start as usize..(self.k + 1) as usize;
        takeoffs.push(hop_report(
            &h,
            samples,
            self.baseline,
            residual,
            &self.params,
        ));
    }

    /// Continues a vertical run that the jump would end here (too weak to push again,
    /// or bottomed out): from the same state, in stance, at rest, the next hop's push.
    fn rearm(&mut self) {
        let model = *self.sim.model();
        let t = self.sim.time();
        let mut y = *self.sim.state();
        y[paper::idx::V] = 0.0;
        y[paper::idx::VB] = 0.0;
        let mut ctx = self.sim.ctx().clone();
        let index = ctx.hop.index + 1;
        ctx.phase = Phase::Stance;
        ctx.hop = HopResult::starting(index, t);
        ctx.supply_at_push = y[paper::idx::ES];
        ctx.leg_locked = false;
        ctx.apex_seen = false;
        let stepper = self.sim.stepper_mut().clone();
        let mut sim = Simulation::new(model, y, ctx, stepper, None);
        sim.without_trace();
        sim.resume_at(t, y, |_, _| {});
        self.sim = sim;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jump::simulate;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn openings_are_checked() {
        assert!(check_opening(1.0).is_ok());
        assert!(check_opening(-1.0).is_ok());
        assert!(check_opening(1.0001).unwrap_err().contains("outside"));
        assert!(check_opening(f64::NAN).unwrap_err().contains("finite"));
        assert!(check_opening(f64::INFINITY).is_err());
    }

    #[test]
    fn a_closed_valve_keeps_the_load_at_rest() {
        for vertical in [false, true] {
            let mut s = Settings::default();
            if vertical {
                s.leg.orientation = Orientation::Vertical;
            }
            let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
            for _ in 0..100 {
                let out = run.step(0.0).unwrap();
                assert_eq!(out.sample.sample.position, 0.0);
                assert!(out.takeoffs.is_empty());
            }
            assert!((run.time() - 0.1).abs() < 1e-12);
            assert!(run.step(2.0).is_err());
        }
    }

    #[test]
    fn full_opening_from_outside_is_the_paper_jump() {
        let s = Settings::default();
        let whole = simulate(&s.actuator, &SimOptions::default())
            .unwrap()
            .summary;
        let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
        let mut got = Vec::new();
        while got.is_empty() {
            got = run.step(1.0).unwrap().takeoffs;
            assert!(run.time() < 1.0);
        }
        let h = &got[0];
        // The same stepping as tests/engine.rs: 1e-9.
        assert!(rel(h.takeoff_velocity, whole.takeoff_velocity) < 1e-9);
        assert!((h.separation_time - whole.separation_time).abs() < 1e-9);
        assert!((h.takeoff_velocity - 1.1518).abs() < 1e-3);
        // Amplification against the push without accumulator, as the jump reports it.
        assert!(h.work_amplification > 1.0, "{}", h.work_amplification);
        // The load has left: the run holds.
        assert!(run.step(1.0).unwrap().takeoffs.is_empty());
        assert!(run.is_over());
    }

    #[test]
    fn the_vertical_leg_hops_under_an_open_close_controller() {
        // Open until takeoff, closed in flight and landing, open again at rest: the
        // jump controller's max-effort hops, commanded from outside.
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
        let mut hops = Vec::new();
        let mut u = 1.0;
        for _ in 0..3000 {
            let out = run.step(u).unwrap();
            hops.extend(out.takeoffs.clone());
            let x = &out.sample;
            u = match x.phase {
                Phase::Stance if x.body_velocity >= 0.0 => 1.0,
                // Retract to the landing extension, then hold.
                Phase::Flight if x.sample.position > s.leg.landing_extension => -1.0,
                _ => 0.0,
            };
        }
        assert!(hops.len() >= 3, "{}", hops.len());
        for h in &hops {
            assert!(h.takeoff_velocity > 0.5, "{h:?}");
        }
    }

    #[test]
    fn a_pd_controller_holds_the_leg_at_50_mm() {
        // launch_scripts/valve_controller.py pd with its default gains, at 1 kHz.
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
        let (kp, kd) = (20.0, 0.5);
        let mut x = run.sample().sample;
        let mut worst_late: f64 = 0.0;
        for k in 0..1000 {
            let u = (kp * (0.05 - x.position) - kd * x.velocity).clamp(-1.0, 1.0);
            x = run.step(u).unwrap().sample.sample;
            if k >= 500 {
                worst_late = worst_late.max((x.position - 0.05).abs());
            }
        }
        // Measured: 1.1e-4 m worst over the last 0.5 s, 7.8e-8 m at 1 s.
        assert!(worst_late < 1e-3, "{worst_late}");
        assert!((x.position - 0.05).abs() < 1e-4, "{}", x.position);
    }
}
