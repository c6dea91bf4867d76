//! One jump: the paper's jump of the actuator from rest until the load leaves the piston,
//! with its events, energy audit, peaks and sampled trace. It is the horizontal, one-hop,
//! full-effort scenario of a leg model run by the engine ([`crate::sim`]): the paper
//! model ([`crate::sim::paper_leg`]) or, with any `fidelity.*` effect on, the compressible
//! one ([`crate::sim::compressible_leg`]).
//!
//! Its switches, each located on the dense output to `EVENT_TIME_TOL`:
//! - the accumulator becomes empty (V_gas reaches V0) or starts holding oil again
//!   (valve-only chamber pressure rises above P0): the right-hand side switches and the
//!   stepper restarts;
//! - the load separates (net push F - f falls to zero, or chamber A would cavitate at a
//!   switch): the jump ends, the load keeps its velocity;
//! - the stroke ends (x_p = stroke): the jump ends.

use crate::params::actuator::ActuatorParams;
use crate::params::leg::LegParams;
use crate::sim::compressible_leg::CompressibleLeg;
use crate::sim::driver::{Record, Simulation};
use crate::sim::hybrid::Peaks;
use crate::sim::leg::{HopRun, HopSample, LegReport, Phase};
use crate::sim::options::SimOptions;
use crate::sim::outcome::EnergyAudit;
use crate::sim::paper_leg::PaperLeg;
use crate::sim::SimError;

/// Simulates one jump of the actuator from rest with the valve held at
/// `opts.valve_opening`: a run of one hop (its baseline NaN; [`simulate_with_baseline`]
/// gives it).
pub fn simulate(params: &ActuatorParams, opts: &SimOptions) -> Result<HopRun, SimError> {
    params
        .check_physical()
        .map_err(SimError::InvalidParameters)?;
    let u = opts.valve_opening;
    if !(u.is_finite() && u > 0.0 && u <= 1.0) {
        return Err(SimError::InvalidOptions(format!(
            "valve opening must be in (0, 1], got {u}"
        )));
    }
    if !(opts.rtol.is_finite() && opts.rtol > 0.0 && opts.rtol < 1e-2) {
        return Err(SimError::InvalidOptions(format!(
            "rtol must be in (0, 1e-2), got {}",
            opts.rtol
        )));
    }
    if !(opts.stiff_rtol.is_finite() && opts.stiff_rtol > 0.0 && opts.stiff_rtol < 1e-2) {
        return Err(SimError::InvalidOptions(format!(
            "stiff_rtol must be in (0, 1e-2), got {}",
            opts.stiff_rtol
        )));
    }
    if let Some(rate) = opts.sample_rate {
        if !(rate.is_finite() && rate > 0.0 && rate <= 1e7) {
            return Err(SimError::InvalidOptions(format!(
                "sample rate must be in (0, 10 MHz], got {rate} Hz"
            )));
        }
    }
    // The paper's jump is the leg's horizontal, one-hop, full-effort scenario, on either
    // model.
    let leg = LegParams::default();
    if params.needs_compressible_model() {
        params
            .fidelity
            .check()
            .map_err(SimError::InvalidParameters)?;
        let model = CompressibleLeg::new(params, &leg, 1, u)?;
        let stall = model.stall_margin();
        if stall <= 0.0 {
            return Err(SimError::NoMotion(stall));
        }
        let (y, ctx) = model.initial(None);
        let stepper = model.stepper(opts.stiff_rtol, opts.max_step);
        let mut sim = Simulation::new(model, y, ctx, stepper, opts.sample_rate);
        if !opts.peaks {
            sim.without_peaks();
        }
        let rec = sim.run(opts.max_time)?;
        let (energy, _) = model.energy(sim.state(), sim.ctx());
        return Ok(jump_of(
            params,
            rec,
            energy,
            (sim.time(), sim.steps()),
            sim.peaks(),
        ));
    }
    let model = PaperLeg::new(params, &leg, 1, u);
    let (y, ctx, push) = model.initial(None);
    if push <= 0.0 {
        return Err(SimError::NoMotion(push));
    }
    let stepper = model.stepper(opts.rtol, opts.paper_max_step);
    let mut sim = Simulation::new(model, y, ctx, stepper, opts.sample_rate);
    if !opts.peaks {
        sim.without_peaks();
    }
    let rec = sim.run(opts.max_time)?;
    let (energy, _) = model.energy(sim.state(), sim.ctx());
    Ok(jump_of(
        params,
        rec,
        energy,
        (sim.time(), sim.steps()),
        sim.peaks(),
    ))
}

/// The jump's run record from a horizontal one-hop run of either leg model. The load
/// rides on the piston until it leaves: every sample is in stance at the piston's
/// position and velocity.
fn jump_of<M, const N: usize, const K: usize>(
    params: &ActuatorParams,
    rec: Record<M, N, K>,
    energy: EnergyAudit,
    end: (f64, usize),
    peaks: &Peaks,
) -> HopRun
where
    M: crate::sim::hybrid::HybridModel<N, K, Report = LegReport, Sample = HopSample>,
{
    let trace = rec
        .samples
        .into_iter()
        .map(|s| HopSample {
            sample: s.sample,
            phase: Phase::Stance,
            height: s.sample.position,
            body_velocity: s.sample.velocity,
        })
        .collect();
    HopRun::from_reports(
        &rec.reports,
        trace,
        (energy, 0.0),
        0.0,
        end,
        peaks,
        &params.accumulator,
    )
}

/// Simulates the jump and its no-accumulator baseline.
pub fn simulate_with_baseline(
    params: &ActuatorParams,
    opts: &SimOptions,
) -> Result<HopRun, SimError> {
    let jump = simulate(params, opts)?;
    // The baseline is the paper's jump without accumulator: valve open, no cutoff.
    let base_opts = SimOptions {
        sample_rate: None,
        ..*opts
    };
    let baseline = if params.accumulator.enabled {
        simulate(&params.without_accumulator(), &base_opts)?.hops[0].kinetic_energy
    } else {
        jump.hops[0].kinetic_energy
    };
    Ok(jump.with_baseline(baseline))
}
