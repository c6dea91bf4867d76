//! A live run: the leg stepped one control period at a time with its valve under an
//! external command (zero-order hold over each period), as a simulated robot that a
//! user's own controller drives. Plain Rust: the node ([`crate::node::live_bridge`]) paces it,
//! feeds it the commands and publishes what it returns.
//!
//! The run is the leg the jump controller runs, on the model the settings select: the
//! paper-fidelity leg ([`PaperLeg`], DOP853) or, with any `fidelity.*` effect, seal
//! friction or gas heat exchange on, the compressible leg ([`CompressibleLeg`], RODAS3).
//! A live run adds what only it needs:
//! - rest (paper leg): in stance at v = 0, a valve command that cannot lift the load
//!   (closed or reversed valve, or a push below the weight) leaves the leg where it is.
//!   The oil is incompressible and the leg massless, so a closed valve is a hydraulic
//!   lock and the load sits on it (at x = 0: on the end stop). Only time advances. The
//!   compressible leg needs no such rule: its oil is a spring and its end stops hold it.
//! - flight (paper leg): the massless leg can be retracted or held, not extended (the
//!   free piston would put the foot back on the ground at once); the compressible leg's
//!   foot has mass and follows any opening.
//! - no end: where the jump's run ends (the vertical leg too weak to push again, or
//!   bottomed out) the live run goes on from that state in stance. The horizontal load
//!   leaves for good at separation; the run then holds its last state until a reset.

use std::ops::Range;

use crate::model::paper_actuator::AccumulatorMode;
use crate::numerics::stepper::{StepControl, Stepper};
use crate::params::actuator::ActuatorParams;
use crate::params::leg::Orientation;
use crate::params::table::{spec, Settings};
use crate::scenario::build::{resumed, Build, Engine};
use crate::scenario::hop::baseline_kinetic_energy;
use crate::sim::compressible_leg::{self as comp, CompressibleLeg};
use crate::sim::driver::{Frozen, Record, Simulation, Status};
use crate::sim::hybrid::HybridModel;
use crate::sim::options::SimOptions;
use crate::sim::outcome::LegEvent;
use crate::sim::outcome::{AccumulatorSetting, EnergyAudit};
use crate::sim::outcome::{Hop, HopSample, Phase, Run};
use crate::sim::paper_leg::{self, PaperLeg};
use crate::sim::SimError;

/// What a live run needs of a leg model beyond [`HybridModel`]: where its state keeps
/// the supply work, and the rules of the module docs.
trait LiveLeg<const N: usize, const K: usize>:
    HybridModel<N, K, Report = LegEvent, Sample = HopSample> + Copy
{
    fn supply_energy(y: &nalgebra::SVector<f64, N>) -> f64;
    fn phase(ctx: &Self::Ctx) -> Phase;
    fn supply_at_push(ctx: &Self::Ctx) -> f64;
    /// The energy balance's residual (J).
    fn residual(&self, y: &nalgebra::SVector<f64, N>, ctx: &Self::Ctx) -> f64;
    /// In stance at rest, the command `u` cannot move the leg (paper leg only).
    fn rests(&self, y: &nalgebra::SVector<f64, N>, ctx: &Self::Ctx, u: f64) -> bool;
    /// The state after `dt` of stance creep under a valve too nearly closed for the
    /// load's inertia to matter, if this period is one (paper leg only).
    fn creep(
        &self,
        y: &nalgebra::SVector<f64, N>,
        ctx: &Self::Ctx,
        dt: f64,
    ) -> Option<nalgebra::SVector<f64, N>>;
    /// The opening that acts in flight when `u` is commanded.
    fn flight_opening(u: f64) -> f64;
    /// The next hop's push from (t, y), at rest in stance.
    fn rearm(&self, t: f64, y: &mut nalgebra::SVector<f64, N>, ctx: &mut Self::Ctx);
}

impl LiveLeg<{ paper_leg::N }, { paper_leg::K }> for PaperLeg {
    fn supply_energy(y: &paper_leg::State) -> f64 {
        y[paper_leg::idx::ES]
    }
    fn phase(ctx: &paper_leg::Ctx) -> Phase {
        ctx.phase
    }
    fn supply_at_push(ctx: &paper_leg::Ctx) -> f64 {
        ctx.supply_at_push
    }
    fn residual(&self, y: &paper_leg::State, ctx: &paper_leg::Ctx) -> f64 {
        self.energy(y, ctx).0.residual
    }
    fn rests(&self, y: &paper_leg::State, ctx: &paper_leg::Ctx, u: f64) -> bool {
        if ctx.phase != Phase::Stance || y[paper_leg::idx::V] != 0.0 {
            return false;
        }
        if y[paper_leg::idx::X] >= self.sys.cylinder.stroke {
            // On the top stop (a push at the stroke's end came to rest there): a push
            // presses the load into the stop, anything less is the hydraulic lock.
            return true;
        }
        let mut core = crate::model::paper_actuator::State::zeros();
        core[0] = y[paper_leg::idx::X];
        core[2] = y[paper_leg::idx::GAS];
        let mode = self.sys.mode_for(&core, u);
        let weight = self.sys.load.mass * self.g;
        if u <= 0.0 {
            // A closed or reversed valve: only a charged accumulator can push.
            return mode != AccumulatorMode::Holding
                || self.sys.outputs(&core, mode, u).net_push <= weight;
        }
        self.sys.outputs(&core, mode, u).net_push <= weight
    }
    fn creep(
        &self,
        y: &paper_leg::State,
        ctx: &paper_leg::Ctx,
        dt: f64,
    ) -> Option<paper_leg::State> {
        PaperLeg::creep(self, y, ctx, dt)
    }
    fn flight_opening(u: f64) -> f64 {
        u.min(0.0)
    }
    fn rearm(&self, t: f64, y: &mut paper_leg::State, ctx: &mut paper_leg::Ctx) {
        // A body still moving here stops on the leg (bottomed out, or landed on a leg
        // retracted onto its stop): a plastic impact, its kinetic energy booked as lost.
        ctx.impact += self.energy(y, ctx).0.kinetic;
        y[paper_leg::idx::V] = 0.0;
        y[paper_leg::idx::VB] = 0.0;
        ctx.phase = Phase::Stance;
        ctx.hop = Hop::starting(ctx.hop.index + 1, t);
        ctx.supply_at_push = y[paper_leg::idx::ES];
        ctx.leg_locked = false;
        ctx.apex_seen = false;
        ctx.cut_done = false;
    }
}

impl LiveLeg<{ comp::N }, { comp::K }> for CompressibleLeg {
    fn supply_energy(y: &comp::St) -> f64 {
        y[comp::ES]
    }
    fn phase(ctx: &comp::Ctx) -> Phase {
        ctx.phase
    }
    fn supply_at_push(ctx: &comp::Ctx) -> f64 {
        ctx.supply_at_push
    }
    fn residual(&self, y: &comp::St, ctx: &comp::Ctx) -> f64 {
        self.energy(y, ctx).0.residual
    }
    fn rests(&self, _: &comp::St, _: &comp::Ctx, _: f64) -> bool {
        false
    }
    fn creep(&self, _: &comp::St, _: &comp::Ctx, _: f64) -> Option<comp::St> {
        // The oil's stiffness and the foot's mass make it an ODE for RODAS3.
        None
    }
    fn flight_opening(u: f64) -> f64 {
        u
    }
    fn rearm(&self, t: f64, y: &mut comp::St, ctx: &mut comp::Ctx) {
        // As on the paper leg: a body still moving stops on the leg, its kinetic energy
        // (and the foot's) booked as an impact loss.
        ctx.impact += self.kinetic(y, ctx.phase);
        y[comp::V] = 0.0;
        y[comp::VB] = 0.0;
        ctx.hop = Hop::starting(ctx.hop.index + 1, t);
        // On the bottom stop until the push exceeds the weight, as at t = 0.
        ctx.lock = if y[comp::X] <= 0.0 {
            comp::Lock::Bottom
        } else {
            comp::Lock::Free
        };
        self.start_push(y, ctx, None);
    }
}

/// `$body` with `$sim` bound to the engine's simulation, whichever model it runs.
macro_rules! on_engine {
    ($engine:expr, $sim:ident => $body:expr) => {
        match $engine {
            Engine::Paper($sim) => $body,
            Engine::Compressible($sim) => $body,
        }
    };
}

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
    /// Every takeoff in the period (vertical: each hop's takeoff, horizontal: the one
    /// separation), as the run's record at that takeoff: its one hop, the supply work and
    /// energy residual so far (the rest of the audit 0), the peaks, the accumulator and
    /// the baseline (no trace: a live run keeps none); and the control periods of its push.
    pub takeoffs: Vec<(Run, usize)>,
}

/// A live run of the leg.
#[derive(Debug, Clone)]
pub struct LiveRun {
    engine: Engine,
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

/// What a period's takeoff reports need besides the simulation.
struct Books<'a> {
    params: &'a ActuatorParams,
    vertical: bool,
    baseline: f64,
    /// This period's index.
    k: u64,
    push_start: &'a mut u64,
    takeoffs: Vec<(Run, usize)>,
}

impl LiveRun {
    /// The leg at rest at x = 0 (valve closed), stepped at `rate_hz`, on the model the
    /// settings select.
    pub fn new(settings: &Settings, rate_hz: f64, opts: &SimOptions) -> Result<Self, String> {
        let b = Build::from_settings(settings, opts).map_err(|e| e.detail())?;
        spec("state_rate_hz")
            .expect("state_rate_hz is in the table")
            .check(rate_hz)
            .map_err(|e| e.to_string())?;
        let (params, leg) = (*b.params(), *b.leg());
        let baseline = baseline_kinetic_energy(&b).unwrap_or(f64::NAN);
        let engine = b.external(u32::MAX, 0.0).map_err(|e| e.to_string())?;
        Ok(LiveRun {
            engine,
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

    /// The run is on the compressible model.
    pub fn is_compressible(&self) -> bool {
        matches!(self.engine, Engine::Compressible(_))
    }

    /// The run's supply work so far and its energy balance's residual (J).
    pub fn energy(&self) -> (f64, f64) {
        fn of<L, S, const N: usize, const K: usize>(sim: &Simulation<L, S, N, K>) -> (f64, f64)
        where
            L: LiveLeg<N, K>,
            S: StepControl<N> + for<'a> Stepper<N, Frozen<'a, L, N, K>>,
        {
            let residual = sim.model().residual(sim.state(), sim.ctx());
            (L::supply_energy(sim.state()), residual)
        }
        on_engine!(&self.engine, sim => of(sim.as_ref()))
    }

    /// The state now, stamped with the run's time.
    pub fn sample(&self) -> HopSample {
        let mut s = on_engine!(&self.engine, sim => sim.sample_now());
        s.sample.time = self.time();
        s
    }

    /// One control period with the valve at `u` (checked with [`check_opening`]).
    pub fn step(&mut self, u: f64) -> Result<StepOut, String> {
        let u = check_opening(u)?;
        let t1 = (self.k + 1) as f64 * self.dt;
        let mut books = Books {
            params: &self.params,
            vertical: self.vertical,
            baseline: self.baseline,
            k: self.k,
            push_start: &mut self.push_start,
            takeoffs: Vec::new(),
        };
        let over = &mut self.over;
        let time = self.k as f64 * self.dt;
        on_engine!(&mut self.engine, sim => period(sim.as_mut(), u, t1, over, &mut books))
            .map_err(|e| format!("the live run failed at t = {time:.6} s: {e}"))?;
        let takeoffs = books.takeoffs;
        self.k += 1;
        Ok(StepOut {
            sample: self.sample(),
            takeoffs,
        })
    }
}

/// One control period of `sim` with the valve at `u`, to `t1`.
fn period<L, S, const N: usize, const K: usize>(
    sim: &mut Simulation<L, S, N, K>,
    u: f64,
    t1: f64,
    over: &mut bool,
    books: &mut Books,
) -> Result<(), SimError>
where
    L: LiveLeg<N, K>,
    S: StepControl<N> + for<'a> Stepper<N, Frozen<'a, L, N, K>>,
{
    if *over || sim.model().rests(sim.state(), sim.ctx(), u) {
        let y = *sim.state();
        sim.set_valve(Some(u));
        sim.resume_at(t1, y, |_, _| {});
        return Ok(());
    }
    if L::phase(sim.ctx()) == Phase::Stance {
        sim.set_valve(Some(u));
        if let Some(y1) = sim.model().creep(sim.state(), sim.ctx(), t1 - sim.time()) {
            sim.resume_at(t1, y1, |_, _| {});
            return Ok(());
        }
    }
    // A period ends on its time or at rest; a model that ends its run again and again
    // without time advancing would hold the node here for ever.
    for _ in 0..MAX_RESTARTS {
        let u_eff = if L::phase(sim.ctx()) == Phase::Flight {
            L::flight_opening(u)
        } else {
            u
        };
        sim.set_valve(Some(u_eff));
        let mut rec = Record::default();
        let status = sim.advance(t1, &mut rec, |r| matches!(r, LegEvent::Takeoff(_)))?;
        for r in &rec.reports {
            on_report(sim, r, books);
        }
        match status {
            Status::Reached => return Ok(()),
            Status::Stopped => continue,
            Status::Ended if !books.vertical => {
                *over = true;
                return Ok(());
            }
            Status::Ended => {
                rearm(sim);
                // At rest (the rest rule, or too weak to push): nothing moves this period.
                if sim.model().rests(sim.state(), sim.ctx(), u) {
                    let y = *sim.state();
                    sim.set_valve(Some(u));
                    sim.resume_at(t1, y, |_, _| {});
                    return Ok(());
                }
            }
        }
    }
    Err(SimError::StepFailure {
        t: sim.time(),
        h: 0.0,
    })
}

/// Restarts of a run (a rest, a leg too weak to push) allowed in one control period.
const MAX_RESTARTS: usize = 1000;

fn on_report<L, S, const N: usize, const K: usize>(
    sim: &Simulation<L, S, N, K>,
    r: &LegEvent,
    books: &mut Books,
) where
    L: LiveLeg<N, K>,
    S: StepControl<N> + for<'a> Stepper<N, Frozen<'a, L, N, K>>,
{
    let (h, done) = match r {
        LegEvent::Takeoff(h) => (h, false),
        // Horizontal: the push's end is its takeoff.
        LegEvent::HopDone(h) if !books.vertical => (h, true),
        LegEvent::HopDone(_) => {
            *books.push_start = books.k + 1;
            return;
        }
        _ => return,
    };
    let mut h: Hop = *h;
    if !done {
        // The hop's supply work and peaks so far (booked at its end otherwise).
        h.supply_energy = L::supply_energy(sim.state()) - L::supply_at_push(sim.ctx());
        h.book_peaks(sim.peaks());
    }
    let energy = EnergyAudit {
        supply: L::supply_energy(sim.state()),
        residual: sim.model().residual(sim.state(), sim.ctx()),
        ..EnergyAudit::default()
    };
    let periods: Range<usize> = *books.push_start as usize..(books.k + 1) as usize;
    let run = Run {
        hops: vec![h],
        trace: Vec::new(),
        energy,
        potential_energy: 0.0,
        impact_loss: 0.0,
        end_time: sim.time(),
        events: Vec::new(),
        steps: sim.steps(),
        peak_oil_volume: sim.peaks()[crate::sim::hybrid::peak::OIL],
        accumulator: AccumulatorSetting::of(&books.params.accumulator),
        baseline_kinetic_energy: Some(books.baseline),
    };
    books.takeoffs.push((run, periods.len()));
}

/// Continues a vertical run that the jump would end here (too weak to push again, or
/// bottomed out): from the same state, in stance, at rest, the next hop's push.
fn rearm<L, S, const N: usize, const K: usize>(sim: &mut Simulation<L, S, N, K>)
where
    L: LiveLeg<N, K>,
    S: StepControl<N> + for<'a> Stepper<N, Frozen<'a, L, N, K>>,
{
    let model = *sim.model();
    let t = sim.time();
    let mut y = *sim.state();
    let mut ctx = sim.ctx().clone();
    model.rearm(t, &mut y, &mut ctx);
    let stepper = sim.stepper_mut().clone();
    *sim = resumed(model, t, y, ctx, stepper);
}

#[cfg(test)]
mod books_tests;
#[cfg(test)]
mod pd_hold_tests;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, close_over, plausible, rel_err as rel, within};
    use crate::scenario::jump::simulate;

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
            close(
                "the clock after 100 periods of 1 ms",
                run.time(),
                0.1,
                2e-15,
            );
            assert!(run.step(2.0).is_err());
        }
    }

    fn vertical(all_effects: Option<bool>) -> Settings {
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        if let Some(all) = all_effects {
            s.actuator.fidelity = if all {
                crate::scenario::cases::all_effects()
            } else {
                crate::params::fidelity::FidelityParams::compressible()
            };
        }
        s
    }

    /// Full opening from outside until the first takeoff, against the run to completion:
    /// the takeoff, and the relative velocity and absolute time differences.
    fn full_opening(s: &Settings) -> (Run, f64, f64) {
        let opts = SimOptions::default();
        let whole = simulate(&s.actuator, &opts).unwrap().hops[0];
        let mut run = LiveRun::new(s, 1000.0, &opts).unwrap();
        let model = crate::scenario::build::LegModel::of(&s.actuator);
        assert_eq!(
            run.is_compressible(),
            model == crate::scenario::build::LegModel::Compressible
        );
        let mut got = Vec::new();
        while got.is_empty() {
            got = run.step(1.0).unwrap().takeoffs;
            assert!(run.time() < 1.0);
        }
        // The load has left: the run holds.
        assert!(run.step(1.0).unwrap().takeoffs.is_empty());
        assert!(run.is_over());
        let h = got[0].0.clone();
        let dv = rel(h.hops[0].takeoff_velocity, whole.takeoff_velocity);
        let dt = (h.hops[0].takeoff_time - whole.takeoff_time).abs();
        (h, dv, dt)
    }

    /// The takeoffs of 3 s under an open/close controller: open until takeoff, retract to
    /// the landing extension in flight, closed otherwise (the jump controller's
    /// max-effort hops, commanded from outside).
    fn open_close_hops(s: &Settings) -> Vec<Run> {
        let mut run = LiveRun::new(s, 1000.0, &SimOptions::default()).unwrap();
        let mut hops = Vec::new();
        let mut u = 1.0;
        for _ in 0..3000 {
            let out = run.step(u).unwrap();
            hops.extend(out.takeoffs.iter().map(|t| t.0.clone()));
            let x = &out.sample;
            u = match x.phase {
                Phase::Stance if x.body_velocity >= 0.0 => 1.0,
                Phase::Flight if x.sample.position > s.leg.landing_extension => -1.0,
                _ => 0.0,
            };
        }
        hops
    }

    /// launch_scripts/valve_controller.py pd with its default gains at 1 kHz for 1 s:
    /// the worst |x - 50 mm| over the last 0.5 s, and at 1 s (m).
    fn pd_errors(s: &Settings) -> (f64, f64) {
        let mut run = LiveRun::new(s, 1000.0, &SimOptions::default()).unwrap();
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
        (worst_late, (x.position - 0.05).abs())
    }

    #[test]
    fn full_opening_from_outside_is_the_paper_jump() {
        let (h, dv, dt) = full_opening(&Settings::default());
        // The same stepping as tests/engine.rs: measured 2.5e-11, 2.6e-12 s.
        within(
            "paper, full opening from outside: takeoff velocity (relative)",
            dv,
            3e-10,
        );
        within(
            "paper, full opening from outside: takeoff time (s)",
            dt,
            3e-11,
        );
        close_over(
            "the paper's jump against 1.1518 m/s (m/s, its last digit)",
            h.hops[0].takeoff_velocity,
            1.1518,
            1.0,
            5e-5,
        );
        // Amplification against the push without accumulator, as the jump reports it.
        assert!(h.work_amplification(0) > 1.0, "{}", h.work_amplification(0));
    }

    #[test]
    fn full_opening_from_outside_is_the_compressible_jump() {
        for all in [false, true] {
            let mut s = Settings::default();
            s.actuator.fidelity = vertical(Some(all)).actuator.fidelity;
            let (h, dv, dt) = full_opening(&s);
            // RODAS3 restarted at every 1 ms period takes other steps than the run to
            // completion: the two agree to its tolerance (stiff_rtol 1e-7), not to 1e-12.
            // Measured: velocity 5.7e-9 (compressible oil only) and 7.8e-8 (every effect);
            // time 3.9e-10 s, 4.1e-9 s; residual 1.3e-8, 2.5e-8 of the supply.
            let (name, [bv, bt, be]) = if all {
                ("all effects", [8e-7, 4e-8, 3e-7])
            } else {
                ("compressible", [6e-8, 4e-9, 1.3e-7])
            };
            let what = |q: &str| format!("{name}, full opening from outside: {q}");
            within(&what("takeoff velocity (relative)"), dv, bv);
            within(&what("takeoff time (s)"), dt, bt);
            within(
                &what("energy residual (of the supply)"),
                (h.energy.residual / h.hops[0].supply_energy).abs(),
                be,
            );
        }
    }

    #[test]
    fn the_vertical_leg_hops_under_an_open_close_controller() {
        for model in [None, Some(true)] {
            let hops = open_close_hops(&vertical(model));
            assert!(hops.len() >= 3, "{model:?}: {}", hops.len());
            for h in &hops {
                assert!(h.hops[0].takeoff_velocity > 0.5, "{h:?}");
            }
        }
    }

    /// The valve fully open for `pulse` periods, then closed for `secs` s of 1 kHz
    /// periods (a watchdog's close after one command): the takeoffs, the last takeoff's
    /// time, and the run.
    fn pulse_then_closed(s: &Settings, pulse: u32, secs: f64) -> (Vec<Run>, f64, LiveRun) {
        let mut run = LiveRun::new(s, 1000.0, &SimOptions::default()).unwrap();
        let mut hops = Vec::new();
        let mut last = 0.0;
        for k in 0..(secs * 1000.0) as u32 {
            let out = run.step(if k < pulse { 1.0 } else { 0.0 }).unwrap();
            if !out.takeoffs.is_empty() {
                last = run.time();
            }
            hops.extend(out.takeoffs.into_iter().map(|t| t.0));
        }
        (hops, last, run)
    }

    #[test]
    fn a_bouncing_leg_comes_to_rest() {
        for model in [None, Some(false), Some(true)] {
            let s = vertical(model);
            let (hops, last, mut run) = pulse_then_closed(&s, 51, 20.0);
            // The gas spring bounces the leg on its closed valve; each bounce loses energy
            // to B*v^2 (and, compressible, the foot's touchdown), so the takeoffs fall
            // until one is slower than leg.rest_velocity, which ends in contact.
            assert!(!hops.is_empty(), "{model:?}: no hop at all");
            assert!(hops.len() < 200, "{model:?}: {} hops", hops.len());
            for w in hops.windows(2) {
                let (a, b) = (w[0].hops[0].takeoff_velocity, w[1].hops[0].takeoff_velocity);
                assert!(b < a, "{model:?}: the bounces grow, {a} -> {b}");
            }
            let slowest = hops.last().unwrap().hops[0].takeoff_velocity;
            assert!(slowest >= s.leg.rest_velocity, "{model:?}: {slowest}");
            // At rest for the last half of the run: no takeoff, no motion, in stance.
            assert!(last < 10.0, "{model:?}: a hop at {last} s");
            let x0 = run.sample();
            let (mut speed, mut drift): (f64, f64) = (0.0, 0.0);
            for _ in 0..100 {
                let x = run.step(0.0).unwrap();
                assert!(x.takeoffs.is_empty());
                assert_eq!(x.sample.phase, Phase::Stance, "{model:?}");
                speed = speed.max(x.sample.sample.velocity.abs());
                drift = drift.max((x.sample.sample.position - x0.sample.position).abs());
            }
            // Every effect includes the leakage past the piston: the closed leg then creeps
            // (measured 6.5e-4 m/s, extending: A leaks into the smaller B), the others hold
            // still (0 and 5.4e-25 m/s).
            let what = |q: &str| format!("{model:?} at rest: {q}");
            if model == Some(true) {
                plausible(&what("the leak's creep (m/s)"), speed, 0.0, 2e-3);
                plausible(&what("its travel in 0.1 s (m)"), drift, 0.0, 2e-4);
            } else {
                within(&what("speed (m/s)"), speed, 2e-15);
                within(&what("travel in 0.1 s (m)"), drift, 2e-15);
            }
            // The rest rule's settle is booked: the audit still closes (measured 2.4e-12,
            // 1.4e-7, 2.9e-7 of the supply).
            let (supply, residual) = run.energy();
            let bound = if model.is_none() { 3e-11 } else { 1.5e-6 };
            within(
                &what("energy residual (of the supply)"),
                (residual / supply).abs(),
                bound,
            );
            eprintln!(
                "{model:?}: {} hops, {:.4} -> {:.4} m/s, the last at {last:.3} s; at rest at x = {:.6} m, v = {:.2e} m/s",
                hops.len(),
                hops[0].hops[0].takeoff_velocity,
                slowest,
                x0.sample.position,
                run.sample().sample.velocity
            );
        }
    }

    #[test]
    fn a_standing_opening_comes_to_rest_on_the_top_stop() {
        // `ros2 topic pub -r 1000 ... "{opening: 0.2}"` on the vertical leg held at 50 mm:
        // the leg extends to its stroke's end and bounces there on the gas, ever lower,
        // until the rest rule holds it on the top stop (this once hung the node: the
        // run restarted at the stop for ever within one period).
        for model in [None, Some(false)] {
            let s = vertical(model);
            let stroke = s.actuator.cylinder.stroke;
            let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
            // 1 s of the docs' PD (launch_scripts/valve_controller.py pd) first.
            let mut x = run.sample().sample;
            for _ in 0..1000 {
                let u = (20.0 * (0.05 - x.position) - 0.5 * x.velocity).clamp(-1.0, 1.0);
                x = run.step(u).unwrap().sample.sample;
            }
            plausible(
                &format!("{model:?}: the PD's |x - 50 mm| after 1 s (m)"),
                (x.position - 0.05).abs(),
                0.0,
                1e-3,
            );
            let (mut hops, mut at_top, mut last_takeoff) = (0, None, 0.0);
            for k in 1..=6000 {
                let out = run.step(0.2).unwrap();
                if !out.takeoffs.is_empty() {
                    last_takeoff = k as f64 * 1e-3;
                }
                hops += out.takeoffs.len();
                if at_top.is_none() && out.sample.sample.position >= stroke {
                    at_top = Some(k as f64 * 1e-3);
                }
            }
            let x = run.sample().sample;
            let what = |q: &str| format!("{model:?} on the top stop: {q}");
            // Measured: on it exactly (3.6e-14 of the stroke compressible), at rest.
            let bound = if model.is_none() { 2e-15 } else { 4e-13 };
            close_over(
                &what("position (of the stroke)"),
                x.position,
                stroke,
                stroke,
                bound,
            );
            within(&what("speed (m/s)"), x.velocity.abs(), 2e-15);
            assert!(hops < 500, "{model:?}: {hops}");
            // docs/node.md: at the top stop within a second, at rest within 5 s.
            let at_top = at_top.unwrap();
            assert!(at_top < 1.0, "{model:?}: {at_top}");
            assert!(last_takeoff < 5.0, "{model:?}: {last_takeoff}");
            eprintln!(
                "{model:?}: from 50 mm, at the top stop after {at_top:.3} s, {hops} hops, \
                 the last {last_takeoff:.3} s after the opening, then at rest on the top stop"
            );
        }
    }

    #[test]
    fn a_pd_controller_holds_with_its_commands_late() {
        // Free-running, a controller's command reaches the node a period or two after
        // the state it answers. The PD still holds, and the rest rule leaves the open
        // valve's slow creep alone (it once made such a run restart its leg dozens of
        // times a period, too slow for 1 kHz).
        for delay in [1usize, 2] {
            let mut run = LiveRun::new(&vertical(None), 1000.0, &SimOptions::default()).unwrap();
            let mut sent = vec![0.0; delay];
            let mut x = run.sample().sample;
            let mut worst_late: f64 = 0.0;
            for k in 0..1000 {
                sent.push((20.0 * (0.05 - x.position) - 0.5 * x.velocity).clamp(-1.0, 1.0));
                x = run.step(sent[k]).unwrap().sample.sample;
                if k >= 750 {
                    worst_late = worst_late.max((x.position - 0.05).abs());
                }
            }
            eprintln!("delay {delay}: worst {worst_late:.3e} m over the last 0.25 s");
            plausible(
                &format!("PD with commands {delay} periods late: |x - 50 mm| (m)"),
                worst_late,
                0.0,
                1e-3,
            );
        }
    }

    #[test]
    fn the_rest_rule_off_keeps_bouncing() {
        // Without the rest rule the same pulse bounces on and on (the defect it cures).
        let mut s = vertical(None);
        s.leg.rest_velocity = 0.0;
        let (hops, last, _) = pulse_then_closed(&s, 51, 6.0);
        assert!(hops.len() > 200, "{}", hops.len());
        assert!(last > 5.9, "{last}");
    }

    #[test]
    fn a_pd_controller_holds_the_leg_at_50_mm() {
        // The docs' PD holds within 1 mm: a control spec, not an accuracy. Measured:
        // 1.1e-4 m worst over the last 0.5 s, 7.8e-8 m at 1 s.
        let (worst_late, end) = pd_errors(&vertical(None));
        plausible(
            "paper leg, PD: |x - 50 mm| over the last 0.5 s (m)",
            worst_late,
            0.0,
            1e-3,
        );
        plausible("paper leg, PD: |x - 50 mm| at 1 s (m)", end, 0.0, 1e-4);
        // The compressible leg with every effect: 3.6e-4 m and 2.9e-4 m. The leakage
        // past the piston needs a standing opening, which a P gain of 20 buys with
        // that much error.
        let (worst_late, end) = pd_errors(&vertical(Some(true)));
        plausible(
            "all effects, PD: |x - 50 mm| over the last 0.5 s (m)",
            worst_late,
            0.0,
            1e-3,
        );
        plausible("all effects, PD: |x - 50 mm| at 1 s (m)", end, 0.0, 1e-3);
    }
}
