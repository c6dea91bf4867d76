//! The jump controller on the compressible leg ([`crate::sim::compressible_leg`]; any
//! `fidelity.*` effect on, [`crate::scenario::hop::simulate_hops`] dispatches here).
//!
//! Target modes: with compressible oil (and a spool) closing the valve does not stop the
//! push at once, so each hop's cutoff velocity is found by shooting from that hop's own
//! start state (secant inside a bracket) on the takeoff velocity or the apex height. The
//! trials are snapshots of the running simulation: the full-effort push is recorded step
//! by step once, and each trial resumes inside the step where it parts from it.

use crate::numerics::control::Tolerances;
use crate::numerics::events::find_root;
use crate::numerics::rosenbrock::RosStep;
use crate::scenario::build::{Build, Start};
use crate::sim::compressible_leg::{Command, CompressibleLeg, LegStepper, K, N, V, VB};
use crate::sim::driver::{Record, Simulation, Status};
use crate::sim::leg::Target;
use crate::sim::options::SimOptions;
use crate::sim::outcome::LegEvent as Report;
use crate::sim::outcome::{Phase, Run};
use crate::sim::{SimError, EVENT_TIME_TOL};

/// The compressible leg's simulation.
type CSim = Simulation<CompressibleLeg, LegStepper, N, K>;

/// A step of a recorded push and the simulation as it was at the step's start.
struct Snapshot {
    sim: CSim,
    step: RosStep<N>,
    t_end: f64,
}

/// The simulation at the instant a full-effort push first reaches `vc`, with the valve
/// just cut: where a trial push with that cutoff parts from the recorded one. `None` when
/// the push never gets that fast.
fn cut_point(rec: &[Snapshot], vc: f64) -> Option<CSim> {
    for snap in rec {
        let v0 = snap.sim.state()[V];
        let v1 = snap.step.eval(snap.t_end)[V];
        if v0 < vc && v1 >= vc && snap.sim.ctx().phase == Phase::Stance {
            let t = find_root(
                |t| snap.step.eval(t)[V] - vc,
                snap.step.t0,
                snap.t_end,
                EVENT_TIME_TOL,
            );
            let mut r = snap.sim.snapshot();
            r.resume_at(t, snap.step.eval(t), |_, ctx| {
                ctx.v_cut = Some(vc);
                ctx.cut_done = true;
                ctx.cmd = Command::Hold(0.0);
            });
            return Some(r);
        }
    }
    None
}

/// Where a trial stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Until {
    Takeoff,
    Apex,
}

/// Advances a trial to its takeoff (or apex), or to the end of its run; says whether it
/// stopped there (rather than ended).
fn run_until(sim: &mut CSim, until: Until, t_limit: f64) -> Result<bool, SimError> {
    let mut rec = Record::default();
    let st = sim.advance(t_limit, &mut rec, |r| match until {
        Until::Takeoff => matches!(r, Report::Takeoff(_) | Report::HopDone(_)),
        Until::Apex => matches!(r, Report::Apex(_) | Report::HopDone(_)),
    })?;
    match st {
        Status::Reached => Err(SimError::Timeout(t_limit)),
        Status::Stopped => Ok(!rec.reports.iter().any(|r| matches!(r, Report::HopDone(_)))),
        Status::Ended => Ok(false),
    }
}

/// Shooting tolerances: takeoff velocity to 1e-4 of the target, apex height to 0.02 mm.
const VELOCITY_RTOL: f64 = 1e-4;
const HEIGHT_ATOL: f64 = 2e-5;
const MAX_SHOTS: usize = 40;

/// The cutoff velocity that makes this push reach `target`, by trial pushes from the
/// run's current state; `None` (full effort) when even that falls short.
///
/// Trial pushes stop at takeoff. For an apex height the apex is predicted there from the
/// ballistic centre of mass, z_b = Z_cm + (m_f/M)*x:
///   h = v_cm^2/(2g) + (m_f/M)*(x_ref - x_to),  v_cm = (m*vb + m_f*vf)/M,
/// exact once the flight position loop has settled at x_ref before the apex (measured
/// within ~1e-7 m). The first hop's one trial to the real apex corrects the goal for
/// what is left (the loop's transient).
///
/// `hint` is the previous hop's cutoff and goal correction: consecutive hops start from
/// nearly the same state, so it saves most of the trials.
fn cutoff_for(
    run: &CSim,
    target: Target,
    opts: &SimOptions,
    t_limit: f64,
    hint: &mut Option<(f64, f64)>,
    slope: &mut Option<f64>,
) -> Result<Option<f64>, SimError> {
    if target == Target::MaxEffort {
        return Ok(None);
    }
    let push = FullPush::record(run, opts, t_limit)?;
    match target {
        Target::MaxEffort => Ok(None),
        Target::Velocity(v) => {
            let guess = hint.map_or(v, |(vc, _)| vc);
            let vc = shoot(v, VELOCITY_RTOL * v, guess, 1.0, slope, |vc| {
                let r = push.trial(vc, Until::Takeoff)?;
                Ok((r.ctx().hop.takeoff_velocity, r.ctx().cut_done))
            })?;
            *hint = vc.map(|c| (c, 0.0));
            Ok(vc)
        }
        Target::Height(h) => cutoff_for_height(run.model(), h, &push, hint, slope),
    }
}

/// The full-effort push from a run's current state, recorded step by step: every trial
/// follows it until its cutoff and starts where it parts from it.
struct FullPush {
    /// The push, run to its takeoff or the hop's end.
    sim: CSim,
    steps: Vec<Snapshot>,
    /// Whether the push stopped at a takeoff (rather than at the hop's end).
    took_off: bool,
    t_limit: f64,
}

impl FullPush {
    /// Records the push. Trials run at up to 10x the tolerance (capped at 1e-6, where
    /// the apex is still within ~4e-7 m of a 1e-10 run: far inside the shooting
    /// tolerance); the hop itself then runs at the full tolerance.
    fn record(run: &CSim, opts: &SimOptions, t_limit: f64) -> Result<Self, SimError> {
        let mut full = run.snapshot();
        full.without_trace();
        let rtol = (10.0 * opts.stiff_rtol).min(1e-6).max(opts.stiff_rtol);
        full.stepper_mut().tol = Tolerances {
            rtol,
            atol: run.model().scales * rtol,
        };
        full.edit(|m, y, ctx| m.start_push(y, ctx, None));
        let mut rec = Vec::new();
        let mut steps = Record::default();
        let st = full.advance_observed(
            t_limit,
            &mut steps,
            |r| matches!(r, Report::Takeoff(_) | Report::HopDone(_)),
            |sim, step, t_end| {
                rec.push(Snapshot {
                    sim: sim.snapshot(),
                    step: *step,
                    t_end,
                })
            },
        )?;
        if st == Status::Reached {
            return Err(SimError::Timeout(t_limit));
        }
        let took_off = st == Status::Stopped
            && !steps
                .reports
                .iter()
                .any(|r| matches!(r, Report::HopDone(_)));
        Ok(FullPush {
            sim: full,
            steps: rec,
            took_off,
            t_limit,
        })
    }

    /// A trial push with cutoff `vc`, run to its takeoff (or apex).
    fn trial(&self, vc: f64, until: Until) -> Result<CSim, SimError> {
        match cut_point(&self.steps, vc) {
            Some(mut r) => {
                run_until(&mut r, until, self.t_limit)?;
                Ok(r)
            }
            None => {
                // Never that fast: the full-effort push itself.
                let mut r = self.sim.snapshot();
                if self.took_off && until == Until::Apex {
                    run_until(&mut r, until, self.t_limit)?;
                }
                Ok(r)
            }
        }
    }
}

/// The cutoff for an apex height `h` (see [`cutoff_for`]): shooting on the apex
/// predicted at each trial's takeoff, the first hop checked against its real apex.
fn cutoff_for_height(
    lg: &CompressibleLeg,
    h: f64,
    push: &FullPush,
    hint: &mut Option<(f64, f64)>,
    slope: &mut Option<f64>,
) -> Result<Option<f64>, SimError> {
    let predicted = |r: &CSim| {
        let y = r.state();
        let cur = &r.ctx().hop;
        let big_m = lg.m + lg.m_f;
        let vcm = (lg.m * y[VB] + lg.m_f * lg.foot_velocity(y, r.ctx().phase)) / big_m;
        let x_ref = lg.landing_extension.min(cur.takeoff_extension);
        vcm * vcm / (2.0 * lg.g) + lg.m_f / big_m * (x_ref - cur.takeoff_extension)
    };
    // The first hop checks the prediction against the real apex (it is good to ~1e-7
    // m); later hops reuse that hop's correction.
    let verified = hint.is_some();
    let (mut guess, mut goal) = hint.map_or(((2.0 * lg.g * h).sqrt(), h), |(vc, dg)| (vc, h + dg));
    for _ in 0..3 {
        let Some(vc) = shoot(goal, 0.25 * HEIGHT_ATOL, guess, 0.5, slope, |vc| {
            let r = push.trial(vc, Until::Takeoff)?;
            Ok((predicted(&r), r.ctx().cut_done))
        })?
        else {
            *hint = None;
            return Ok(None);
        };
        guess = vc;
        *hint = Some((vc, goal - h));
        if verified {
            break;
        }
        let r = push.trial(vc, Until::Apex)?;
        let cur = &r.ctx().hop;
        let miss = cur.apex_height - h;
        if miss.abs() <= HEIGHT_ATOL || cur.apex_time <= cur.takeoff_time {
            break;
        }
        goal -= miss;
        if goal <= 0.0 {
            break;
        }
    }
    Ok(Some(guess))
}

/// Solves achieved(vc) = goal to `tol` for the cutoff vc, from `guess`: the second point
/// from the last search's secant slope `slope` (or, in the first search, from
/// achieved ~ vc^(1/power)), then secant steps inside a bracket [lo, hi]
/// (bisection when a step leaves it). `achieved` also says whether the cutoff happened;
/// `None` when full effort falls short. Unconverged (a jump in achieved(vc), e.g. between
/// no liftoff and a minimum hop), the closest cutoff above the goal.
fn shoot<F>(
    goal: f64,
    tol: f64,
    guess: f64,
    power: f64,
    slope: &mut Option<f64>,
    mut achieved: F,
) -> Result<Option<f64>, SimError>
where
    F: FnMut(f64) -> Result<(f64, bool), SimError>,
{
    let mut lo: (f64, f64) = (0.0, -goal);
    let mut hi: Option<(f64, f64)> = None;
    let mut prev: Option<(f64, f64)> = None;
    let mut vc = guess;
    for _ in 0..MAX_SHOTS {
        let (a, cut) = achieved(vc)?;
        let f = a - goal;
        if f.abs() <= tol {
            return Ok(Some(vc));
        }
        if f < 0.0 {
            if !cut {
                // Full effort falls short: nothing to cut.
                return Ok(None);
            }
            lo = (vc, f);
        } else {
            hi = Some((vc, f));
            if vc - lo.0 <= 1e-9 {
                // Even the earliest cutoff overshoots: the smallest push there is.
                return Ok(Some(vc));
            }
        }
        if let Some((cp, fp)) = prev {
            let s = (vc - cp) / (f - fp);
            if s.is_finite() && s > 0.0 {
                *slope = Some(s);
            }
        }
        // The secant's slope: from this search's last two shots, or the last search's.
        let secant = slope.map(|s| vc - f * s);
        prev = Some((vc, f));
        let model = vc * (goal / a.max(1e-3 * goal)).powf(power);
        let next = secant.unwrap_or(model);
        vc = match hi {
            None => next.max(vc * 1.01).min(vc * 2.0),
            Some((ch, _)) => {
                if next > lo.0 && next < ch {
                    next
                } else {
                    0.5 * (lo.0 + ch)
                }
            }
        };
    }
    Ok(Some(hi.map_or(vc, |(ch, _)| ch)))
}

/// The smallest first hop the controller can make (takeoff velocity m/s, apex height m):
/// the valve opens and is cut off at once. Spool lag and the oil's compliance make it
/// larger than zero; targets below it cannot be reached.
pub(crate) fn smallest_hop(b: &Build) -> Result<(f64, f64), SimError> {
    let start = Start {
        hops: 1,
        v_cut: Some(1e-9),
        sample_rate: None,
        peaks: true,
        needs_motion: false,
    };
    let mut sim = b.compressible(start, b.opts().valve_opening)?;
    let until = if sim.model().vertical {
        Until::Apex
    } else {
        Until::Takeoff
    };
    run_until(&mut sim, until, b.opts().max_time)?;
    let cur = &sim.ctx().hop;
    Ok((cur.takeoff_velocity, cur.apex_height))
}

/// [`crate::scenario::hop::stop_hops`] on the compressible model: the run until `t_stop` (s), then
/// [`CompressibleLeg::stop`] (the valve closes and stays closed, a vertical leg lands on
/// it, no further push). An infinite `t_stop` is the whole run.
pub(crate) fn stop_hops(
    b: &Build,
    target: Target,
    hops: u32,
    t_stop: f64,
) -> Result<Run, SimError> {
    let opts = b.opts();
    let t_limit = opts.max_time * hops as f64;
    let mut sim = b.compressible(b.controlled(hops, None), opts.valve_opening)?;
    let model = *sim.model();
    let mut rec = Record::default();
    let (mut hint, mut slope) = (None, None);
    loop {
        // Each push's cutoff from its own start state: the controller as an input source.
        let v_cut = cutoff_for(&sim, target, opts, t_limit, &mut hint, &mut slope)?;
        sim.edit(|_, _, ctx| ctx.v_cut = v_cut);
        let until = t_stop.min(t_limit);
        match sim.advance(until, &mut rec, |r| matches!(r, Report::HopDone(_)))? {
            Status::Reached if until < t_limit => {
                crate::sim::leg::finish_stop(&mut sim, &mut rec, opts, |m, _, y, ctx, _, _| {
                    m.stop(y, ctx)
                })?;
                break;
            }
            Status::Reached => return Err(SimError::Timeout(t_limit)),
            Status::Stopped => continue,
            Status::Ended => break,
        }
    }
    let end = model.energy(sim.state(), sim.ctx());
    Ok(Run::from_reports(
        &rec.reports,
        rec.samples,
        end,
        sim.ctx().impact,
        (sim.time(), sim.steps()),
        sim.peaks(),
        &b.params().accumulator,
    ))
}
