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

use serde::Serialize;

use crate::params::actuator::ActuatorParams;
use crate::params::leg::LegParams;
use crate::sim::compressible_leg::CompressibleLeg;
use crate::sim::driver::Simulation;
use crate::sim::hybrid::{peak, Peaks};
use crate::sim::leg::{HopResult, HopSample, LegReport};
use crate::sim::options::SimOptions;
use crate::sim::outcome::{
    AccumulatorSetting, EndReason, EnergyAudit, Sample, SwitchEvent, SwitchKind,
};
use crate::sim::paper_leg::PaperLeg;
use crate::sim::SimError;

/// The outcome of one jump.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JumpSummary {
    /// The push: its takeoff (velocity, kinetic energy, time and extension at separation,
    /// why it ended), supply work and peaks (power, chamber and gas pressures).
    pub push: HopResult,
    pub accumulator: AccumulatorSetting,
    pub energy: EnergyAudit,
    /// Largest oil volume held by the accumulator (m^3)
    pub peak_oil_volume: f64,
    /// Time the accumulator first gave back all its oil (s), if it did.
    pub accumulator_empty_time: Option<f64>,
    pub events: Vec<SwitchEvent>,
    pub steps: usize,
}

/// A simulated jump: its summary and (when asked for) its trace.
#[derive(Debug, Clone, PartialEq)]
pub struct Jump {
    pub summary: JumpSummary,
    pub trace: Vec<Sample>,
}

/// Simulates one jump of the actuator from rest with the valve held at
/// `opts.valve_opening`.
pub fn simulate(params: &ActuatorParams, opts: &SimOptions) -> Result<Jump, SimError> {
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
            &rec.reports,
            sim.peaks(),
            energy,
            sim.steps(),
            rec.samples,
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
        &rec.reports,
        sim.peaks(),
        energy,
        sim.steps(),
        rec.samples,
    ))
}

/// The jump's summary from a horizontal one-hop run of either leg model.
fn jump_of(
    params: &ActuatorParams,
    reports: &[LegReport],
    peaks: &Peaks,
    energy: EnergyAudit,
    steps: usize,
    samples: Vec<HopSample>,
) -> Jump {
    let mut events = Vec::new();
    let mut push_result = None;
    for r in reports {
        match r {
            LegReport::Switch(e) => events.push(*e),
            LegReport::HopDone(h) => {
                events.push(SwitchEvent {
                    time: h.takeoff_time,
                    kind: match h.takeoff_reason {
                        EndReason::Separation => SwitchKind::Separation,
                        EndReason::StrokeEnd => SwitchKind::StrokeEnd,
                        EndReason::ValveCutoff => SwitchKind::ValveCutoff,
                    },
                    position: h.takeoff_extension,
                    velocity: h.takeoff_velocity,
                });
                push_result = Some(*h);
            }
            LegReport::Takeoff(_) | LegReport::Apex(_) => {}
        }
    }
    let push = push_result.expect("a horizontal run ends with its push");
    Jump {
        summary: JumpSummary {
            push,
            accumulator: AccumulatorSetting::of(&params.accumulator),
            energy,
            peak_oil_volume: peaks[peak::OIL],
            accumulator_empty_time: events
                .iter()
                .find(|e| e.kind == SwitchKind::AccumulatorEmpty)
                .map(|e| e.time),
            events,
            steps,
        },
        trace: samples.into_iter().map(|s| s.sample).collect(),
    }
}

/// A jump together with its work amplification: kinetic energy over that of the same
/// settings without accumulator (1 when the accumulator is off).
#[derive(Debug, Clone, PartialEq)]
pub struct JumpReport {
    pub jump: Jump,
    pub baseline_kinetic_energy: f64,
    pub work_amplification: f64,
}

/// Simulates the jump and its no-accumulator baseline.
pub fn simulate_with_baseline(
    params: &ActuatorParams,
    opts: &SimOptions,
) -> Result<JumpReport, SimError> {
    let jump = simulate(params, opts)?;
    // The baseline is the paper's jump without accumulator: valve open, no cutoff.
    let base_opts = SimOptions {
        sample_rate: None,
        ..*opts
    };
    let baseline = if params.accumulator.enabled {
        simulate(&params.without_accumulator(), &base_opts)?
            .summary
            .push
            .kinetic_energy
    } else {
        jump.summary.push.kinetic_energy
    };
    let work_amplification = jump.summary.push.kinetic_energy / baseline;
    Ok(JumpReport {
        jump,
        baseline_kinetic_energy: baseline,
        work_amplification,
    })
}
