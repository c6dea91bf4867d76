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
use crate::scenario::build::{Build, LegModel};
use crate::scenario::hop::baseline_kinetic_energy;
use crate::sim::hybrid::{peak, Peaks};
use crate::sim::leg::{HopResult, HopSample, LegReport};
use crate::sim::options::SimOptions;
use crate::sim::outcome::{
    AccumulatorSetting, EndReason, EnergyAudit, Sample, SwitchEvent, SwitchKind,
};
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
    run(&Build::actuator_only(params, opts)?)
}

/// The paper's jump on checked settings: the leg's horizontal, one-hop, full-effort
/// scenario, on either model.
pub fn run(b: &Build) -> Result<Jump, SimError> {
    let (start, u) = (b.controlled(1, None), b.opts().valve_opening);
    // The same run on either model's simulation.
    macro_rules! jump {
        ($sim:expr) => {{
            let mut sim = $sim;
            let rec = sim.run(b.opts().max_time)?;
            let (energy, _) = sim.model().energy(sim.state(), sim.ctx());
            let (peaks, steps) = (sim.peaks(), sim.steps());
            Ok(jump_of(
                b.params(),
                &rec.reports,
                peaks,
                energy,
                steps,
                rec.samples,
            ))
        }};
    }
    match b.model() {
        LegModel::Compressible => jump!(b.compressible(start, u)?),
        LegModel::Paper => jump!(b.paper(start, u)?),
    }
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
    let b = Build::actuator_only(params, opts)?;
    let jump = run(&b)?;
    let baseline = if params.accumulator.enabled {
        baseline_kinetic_energy(&b)?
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
