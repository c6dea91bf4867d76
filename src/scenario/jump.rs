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
use crate::scenario::build::{Build, LegModel};
use crate::scenario::hop::baseline_kinetic_energy;
use crate::sim::driver::Record;
use crate::sim::hybrid::Peaks;
use crate::sim::options::SimOptions;
use crate::sim::outcome::EnergyAudit;
use crate::sim::outcome::{HopSample, LegEvent, Phase, Run};
use crate::sim::SimError;

/// Simulates one jump of the actuator from rest with the valve held at
/// `opts.valve_opening`: a run of one hop (its baseline NaN; [`simulate_with_baseline`]
/// gives it).
pub fn simulate(params: &ActuatorParams, opts: &SimOptions) -> Result<Run, SimError> {
    run(&Build::actuator_only(params, opts)?)
}

/// The paper's jump on checked settings: the leg's horizontal, one-hop, full-effort
/// scenario, on either model.
pub fn run(b: &Build) -> Result<Run, SimError> {
    let (start, u) = (b.controlled(1, None), b.opts().valve_opening);
    // The same run on either model's simulation.
    macro_rules! jump {
        ($sim:expr) => {{
            let mut sim = $sim;
            let rec = sim.run(b.opts().max_time)?;
            let (energy, _) = sim.model().energy(sim.state(), sim.ctx());
            Ok(jump_of(
                b.params(),
                rec,
                energy,
                (sim.time(), sim.steps()),
                sim.peaks(),
            ))
        }};
    }
    match b.model() {
        LegModel::Compressible => jump!(b.compressible(start, u)?),
        LegModel::Paper => jump!(b.paper(start, u)?),
    }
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
) -> Run
where
    M: crate::sim::hybrid::HybridModel<N, K, Report = LegEvent, Sample = HopSample>,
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
    Run::from_reports(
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
pub fn simulate_with_baseline(params: &ActuatorParams, opts: &SimOptions) -> Result<Run, SimError> {
    let b = Build::actuator_only(params, opts)?;
    let jump = run(&b)?;
    let baseline = if params.accumulator.enabled {
        baseline_kinetic_energy(&b)?
    } else {
        jump.hops[0].kinetic_energy
    };
    Ok(jump.with_baseline(baseline))
}
