//! The jump controller and the vertical hopping leg (paper fidelity: incompressible oil,
//! massless piston and leg). With any `fidelity.*` effect on, [`simulate_hops`] runs
//! [`crate::scenario::hop_compressible`] instead (foot mass, compressible chambers).
//!
//! Controller: the valve is fully open from t = 0, so the accumulator stores and returns
//! energy exactly as in the paper, and it closes when the load reaches the takeoff
//! velocity the command asks for (`sqrt(2*g*h)` for an apex height h). A closed 4-way
//! valve blocks chamber B, so the piston stops and the load leaves at that velocity:
//! the amplification is used, not throttled away, and the oil left in the accumulator
//! is kept for the landing.
//!
//! Vertical leg, one hop cycle:
//! - stance: foot on the ground, body height z = leg extension x, m*a = F - B*v - m*g;
//!   takeoff when the push F - B*v falls to zero, at the stroke end, or at valve cutoff;
//! - flight: the body is ballistic; the massless piston moves at the speed where its
//!   hydraulic force balances friction (F(v_p) = B*v_p, solved by bisection), with the
//!   valve reversed until the leg is retracted to `landing_extension`, then the valve
//!   closes (a leg that took off shorter stays as it is, so the foot stays clear);
//! - landing: kinematic ground contact at touchdown (foot height z - x reaches 0): the
//!   massless leg takes the body's velocity with no impulse. The valve stays closed, so
//!   chamber A's oil can only go into the accumulator: the stiffening air spring stops
//!   the body (the paper's third advantage). Without accumulator the leg lands through
//!   the valve to tank instead (an orifice damper). At the bottom (v = 0) the next push
//!   starts.
//!
//! Ground contact is kinematic (rigid ground, massless foot) rather than a spring-damper:
//! with a massless leg a ground spring would only add a stiff mode that says nothing
//! about the actuator, and touchdown stays an exactly located event.

use crate::params::actuator::ActuatorParams;
use crate::scenario::build::{Build, LegModel, PaperSim};
use crate::sim::driver::{Record, Status};
use crate::sim::options::SimOptions;
use crate::sim::paper_leg::PaperLeg;
use crate::sim::SimError;

use crate::params::leg::{LegParams, Orientation};
use crate::sim::leg::Target;
use crate::sim::outcome::Run;

/// The takeoff velocity the controller closes the valve at, or `None` for max effort.
fn cutoff_velocity(target: Target, leg: &LegParams) -> Result<Option<f64>, String> {
    let check = |x: f64, what: &str| {
        if !(x.is_finite() && x > 0.0) {
            Err(format!(
                "target {what} must be a finite number > 0, got {x}"
            ))
        } else {
            Ok(())
        }
    };
    match target {
        Target::MaxEffort => Ok(None),
        Target::Velocity(v) => {
            check(v, "velocity (m/s)")?;
            Ok(Some(v))
        }
        Target::Height(h) => {
            check(h, "height (m)")?;
            if leg.orientation != Orientation::Vertical {
                return Err("MODE_TARGET_HEIGHT needs leg.orientation = vertical".into());
            }
            Ok(Some((2.0 * leg.gravity * h).sqrt()))
        }
    }
}

/// Largest takeoff velocity (m/s) the actuator reaches from rest with the valve fully
/// open, and the apex height it gives (m; 0 horizontal).
pub fn reachable_maximum(
    params: &ActuatorParams,
    leg: &LegParams,
    opts: &SimOptions,
) -> Result<(f64, f64), SimError> {
    reachable(&Build::new(params, leg, opts)?)
}

fn reachable(b: &Build) -> Result<(f64, f64), SimError> {
    let run = run_hops(&b.untraced(), Target::MaxEffort, 1, f64::INFINITY)?;
    let v = run.hops[0].takeoff_velocity;
    Ok((v, run.hops[0].apex_height))
}

/// Kinetic energy (J) of the same leg's max-effort first push without accumulator: the
/// work amplification's denominator, computed here only.
pub fn baseline_kinetic_energy(b: &Build) -> Result<f64, SimError> {
    let run = run_hops(
        &b.without_accumulator().untraced(),
        Target::MaxEffort,
        1,
        f64::INFINITY,
    )?;
    Ok(run.hops[0].kinetic_energy)
}

/// Checks a target against what the actuator can reach, before any jump; the error
/// says the reachable maximum (and, with fidelity effects, the smallest hop).
pub fn check_target(
    params: &ActuatorParams,
    leg: &LegParams,
    target: Target,
    opts: &SimOptions,
) -> Result<(), String> {
    let Some(v_cut) = cutoff_velocity(target, leg)? else {
        return Ok(());
    };
    let b = Build::new(params, leg, opts).map_err(|e| e.to_string())?;
    let (v_max, h_max) = reachable(&b).map_err(|e| e.to_string())?;
    // Heights against the reachable apex (with a foot mass the apex is not v^2/(2g)).
    let too_high = match target {
        Target::Height(h) => h > h_max,
        _ => v_cut > v_max,
    };
    if b.model() == LegModel::Compressible && !too_high {
        // Spool lag and oil compliance: even a cutoff at once gives a small hop.
        let (v_min, h_min) =
            crate::scenario::hop_compressible::smallest_hop(&b).map_err(|e| e.to_string())?;
        match target {
            Target::Height(h) if h < h_min - 1e-3 => {
                return Err(format!(
                    "target apex height {h:.4} m is below the smallest hop {h_min:.4} m the valve can make with these settings (spool lag and oil compliance)"
                ))
            }
            Target::Velocity(v) if v < v_min * (1.0 - 0.01) => {
                return Err(format!(
                    "target takeoff velocity {v:.4} m/s is below the smallest push {v_min:.4} m/s the valve can make with these settings (spool lag and oil compliance)"
                ))
            }
            _ => {}
        }
    }
    if too_high {
        return Err(match target {
            Target::Height(h) => format!(
                "target apex height {h:.4} m is above the reachable maximum {h_max:.4} m with these settings"
            ),
            _ => format!(
                "target takeoff velocity {v_cut:.4} m/s is above the reachable maximum {v_max:.4} m/s with these settings"
            ),
        });
    }
    Ok(())
}

/// Simulates `hops` hop cycles (1 for a single jump; horizontal allows only 1) with the
/// controller aiming at `target`. `max_time` bounds each hop.
pub fn simulate_hops(
    params: &ActuatorParams,
    leg: &LegParams,
    target: Target,
    hops: u32,
    opts: &SimOptions,
) -> Result<Run, SimError> {
    run_hops(&Build::new(params, leg, opts)?, target, hops, f64::INFINITY)
}

/// [`simulate_hops`] on checked settings, stopped at `t_stop` (s; infinite: the whole
/// run) as [`stop_hops`] says.
fn run_hops(b: &Build, target: Target, hops: u32, t_stop: f64) -> Result<Run, SimError> {
    let leg = b.leg();
    let vertical = leg.orientation == Orientation::Vertical;
    let hops = hops.max(1);
    if !vertical && hops > 1 {
        return Err(SimError::scenario(
            "continuous hopping needs leg.orientation = vertical",
        ));
    }
    let v_cut = cutoff_velocity(target, leg).map_err(SimError::scenario)?;
    if b.model() == LegModel::Compressible {
        return crate::scenario::hop_compressible::stop_hops(b, target, hops, t_stop);
    }
    let mut sim = b.paper(b.controlled(hops, v_cut), b.opts().valve_opening)?;
    let mut rec = Record::default();
    if t_stop.is_finite() {
        if sim.advance(t_stop, &mut rec, |_| false)? == Status::Reached {
            crate::sim::leg::finish_stop(
                &mut sim,
                &mut rec,
                b.opts(),
                |m, t, y, ctx, peaks, reports| m.stop(t, y, ctx, peaks, reports),
            )?;
        }
        return Ok(hop_run(b.params(), &sim, rec));
    }
    let t_limit = b.opts().max_time * hops as f64;
    if sim.advance(t_limit, &mut rec, |_| false)? != Status::Ended {
        return Err(SimError::Timeout(t_limit));
    }
    Ok(hop_run(b.params(), &sim, rec))
}

/// The run `sim` has made, from what it recorded.
fn hop_run(
    params: &ActuatorParams,
    sim: &PaperSim,
    rec: Record<PaperLeg, { crate::sim::paper_leg::N }, { crate::sim::paper_leg::K }>,
) -> Run {
    let end = sim.model().energy(sim.state(), sim.ctx());
    let (impact, t) = (sim.ctx().impact, (sim.time(), sim.steps()));
    Run::from_reports(
        &rec.reports,
        rec.samples,
        end,
        impact,
        t,
        sim.peaks(),
        &params.accumulator,
    )
}

/// [`simulate_hops`] stopped safely at `t_stop` (s): the run as it went
/// until then, and from there the leg's safe stop ([`PaperLeg::stop`], on the compressible
/// model [`crate::sim::compressible_leg::CompressibleLeg::stop`]: the valve closes,
/// a vertical leg finishes its flight and lands on the closed valve, no further push).
/// The hops are those completed, the last one cut at `t_stop` if it was pushing. A
/// `t_stop` after the run's end gives the whole run.
pub fn stop_hops(
    params: &ActuatorParams,
    leg: &LegParams,
    target: Target,
    hops: u32,
    opts: &SimOptions,
    t_stop: f64,
) -> Result<Run, SimError> {
    if !(t_stop.is_finite() && t_stop >= 0.0) {
        return Err(SimError::scenario(format!(
            "stop time must be a finite number >= 0 s, got {t_stop}"
        )));
    }
    run_hops(&Build::new(params, leg, opts)?, target, hops, t_stop)
}
