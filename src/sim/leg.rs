//! The leg and what a run of hops produces: its settings, the command's target, the
//! hop cycle's phases, one hop's result and a run's.
//!
//! Words: a *hop* is one push and, on a vertical leg, its flight and landing
//! ([`HopResult`]); a *run* is what one command or scenario produces ([`HopRun`]): its
//! hops, trace, energy audit, events, the accumulator it had and the baseline of its work
//! amplification. The paper's jump is a run of one hop on the horizontal leg. The chain:
//! the leg models report [`LegReport`]s and sample [`HopSample`]s; [`HopRun::from_reports`]
//! makes the run record; every output is a view of it: the ROS `JumpResult` message (one
//! hop's result, `crate::interfaces::messages`), the JSON and text of `hopper_sim`
//! (`crate::output`), the CSV trace (serde of [`HopSample`]).

use std::ops::Range;

use serde::Serialize;

use super::hybrid::{peak, Peaks};
use super::outcome::{AccumulatorSetting, EndReason, EnergyAudit, Sample, SwitchEvent, SwitchKind};
use crate::params::actuator::AccumulatorParams;

/// What the command asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// The paper's jump: valve open until the load leaves.
    MaxEffort,
    /// Takeoff velocity (m/s).
    Velocity(f64),
    /// Apex height above the takeoff point (m), vertical leg only.
    Height(f64),
}

/// Phase of the hop cycle (the PistonState `phase` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Stance,
    Flight,
    Landing,
}

/// A trace sample with the leg's phase and the body's height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopSample {
    pub sample: Sample,
    pub phase: Phase,
    /// Body height above its start (m).
    pub height: f64,
    /// Body vertical velocity (m/s); equals the piston velocity in stance and landing.
    pub body_velocity: f64,
}

/// One hop (or, horizontal, the one push).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopResult {
    /// 1-based.
    pub index: u32,
    /// s since the run started
    pub push_start_time: f64,
    pub takeoff_time: f64,
    pub takeoff_velocity: f64,
    pub takeoff_reason: EndReason,
    /// Leg extension at takeoff (m)
    pub takeoff_extension: f64,
    /// Body height at takeoff (m)
    pub takeoff_height: f64,
    /// J, 0.5*m*v^2 at takeoff
    pub kinetic_energy: f64,
    /// Apex above the takeoff point (m); 0 horizontal.
    pub apex_height: f64,
    pub apex_time: f64,
    /// Supply work from this push's start to the next push's start (or the end) (J).
    pub supply_energy: f64,
    /// Gas energy at takeoff (J): what the accumulator still holds.
    pub gas_energy_at_takeoff: f64,
    pub touchdown_time: Option<f64>,
    pub touchdown_velocity: Option<f64>,
    /// Largest leg force during the landing (N).
    pub peak_landing_force: Option<f64>,
    /// Gas energy gained from touchdown to the bottom of the landing (J).
    pub landing_energy_recovered: Option<f64>,
    /// Leg extension at the bottom of the landing (m).
    pub landing_bottom_extension: Option<f64>,
    /// Peaks from this push's start to the next push's start (or the end), located on
    /// the dense output: hydraulic power F*v (W), chamber and gas pressures (Pa).
    pub peak_power: f64,
    pub peak_chamber_a_pressure: f64,
    pub peak_chamber_b_pressure: f64,
    pub peak_gas_pressure: f64,
}

/// A run: what one command or scenario produces (the paper's jump is a run of one hop).
#[derive(Debug, Clone, PartialEq)]
pub struct HopRun {
    pub hops: Vec<HopResult>,
    pub trace: Vec<HopSample>,
    /// Energy audit over the whole run; `kinetic` includes the body's potential energy
    /// m*g*z relative to the start.
    pub energy: EnergyAudit,
    pub potential_energy: f64,
    /// Energy lost in plastic impacts (J): touchdowns of the foot and end stops
    /// (compressible model; 0 at paper fidelity, whose leg is massless).
    pub impact_loss: f64,
    pub end_time: f64,
    /// The located switches and each push's end, in time order.
    pub events: Vec<SwitchEvent>,
    /// Accepted integration steps.
    pub steps: usize,
    /// Largest oil volume held by the accumulator (m^3).
    pub peak_oil_volume: f64,
    pub accumulator: AccumulatorSetting,
    /// Kinetic energy of the same leg's max-effort push without accumulator (J): the
    /// work amplification's denominator, once [`HopRun::with_baseline`] gave it (NaN
    /// when it could not be computed).
    pub baseline_kinetic_energy: Option<f64>,
}

impl HopResult {
    /// A hop that starts its push at `t`, with nothing measured yet.
    pub fn starting(index: u32, t: f64) -> Self {
        HopResult {
            index,
            push_start_time: t,
            takeoff_time: t,
            takeoff_velocity: 0.0,
            takeoff_reason: EndReason::Separation,
            takeoff_extension: 0.0,
            takeoff_height: 0.0,
            kinetic_energy: 0.0,
            apex_height: 0.0,
            apex_time: t,
            supply_energy: 0.0,
            gas_energy_at_takeoff: 0.0,
            touchdown_time: None,
            touchdown_velocity: None,
            peak_landing_force: None,
            landing_energy_recovered: None,
            landing_bottom_extension: None,
            peak_power: 0.0,
            peak_chamber_a_pressure: 0.0,
            peak_chamber_b_pressure: 0.0,
            peak_gas_pressure: 0.0,
        }
    }
}

/// What a leg model's events report to the caller.
#[derive(Debug, Clone, PartialEq)]
pub enum LegReport {
    /// The accumulator emptied or started holding oil, or the valve was cut off.
    Switch(SwitchEvent),
    /// The push ended (vertical leg: the flight begins).
    Takeoff(HopResult),
    /// The body is at its apex.
    Apex(HopResult),
    /// A hop is complete (horizontal: the push ended).
    HopDone(HopResult),
}

impl HopResult {
    /// The push ends at `t` with the body at rest, with no flight: a takeoff at 0 m/s
    /// and its apex where it stands (extension and height in m).
    pub fn rests_at(&mut self, t: f64, reason: EndReason, extension: f64, height: f64) {
        self.takeoff_time = t;
        self.takeoff_velocity = 0.0;
        self.takeoff_reason = reason;
        self.takeoff_extension = extension;
        self.takeoff_height = height;
        self.kinetic_energy = 0.0;
        self.apex_time = t;
        self.apex_height = 0.0;
    }

    /// The hop's peaks so far (the engine's running maxima) into its result.
    pub fn book_peaks(&mut self, peaks: &Peaks) {
        self.peak_power = peaks[peak::POWER];
        self.peak_chamber_a_pressure = peaks[peak::P_A];
        self.peak_chamber_b_pressure = peaks[peak::P_B];
        self.peak_gas_pressure = peaks[peak::P_GAS];
    }
}

impl HopRun {
    /// A run's record from what its simulation reported and sampled, its state at the
    /// end (energy audit, potential energy, impact losses, time and steps), its peaks and
    /// the accumulator it had.
    pub fn from_reports(
        reports: &[LegReport],
        trace: Vec<HopSample>,
        (energy, potential_energy): (EnergyAudit, f64),
        impact_loss: f64,
        (end_time, steps): (f64, usize),
        peaks: &Peaks,
        accumulator: &AccumulatorParams,
    ) -> Self {
        let mut hops = Vec::new();
        let mut events = Vec::new();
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
                    hops.push(*h);
                }
                LegReport::Takeoff(_) | LegReport::Apex(_) => {}
            }
        }
        // A vertical hop is reported after its landing: its takeoff goes back in order
        // (stable: simultaneous events keep the order they were located in).
        events.sort_by(|a, b| a.time.total_cmp(&b.time));
        HopRun {
            hops,
            trace,
            energy,
            potential_energy,
            impact_loss,
            end_time,
            events,
            steps,
            peak_oil_volume: peaks[peak::OIL],
            accumulator: AccumulatorSetting::of(accumulator),
            baseline_kinetic_energy: None,
        }
    }

    /// The trace's samples without the leg's phase and the body's height and velocity.
    pub fn samples(&self) -> Vec<Sample> {
        self.trace.iter().map(|h| h.sample).collect()
    }

    /// The run with the work amplification's denominator `baseline` (J).
    pub fn with_baseline(mut self, baseline: f64) -> Self {
        self.baseline_kinetic_energy = Some(baseline);
        self
    }

    /// Hop `k`'s kinetic energy over the baseline's (NaN without a baseline).
    pub fn work_amplification(&self, k: usize) -> f64 {
        self.hops[k].kinetic_energy / self.baseline_kinetic_energy.unwrap_or(f64::NAN)
    }

    /// Time the accumulator first gave back all its oil (s), if it did.
    pub fn accumulator_empty_time(&self) -> Option<f64> {
        self.events
            .iter()
            .find(|e| e.kind == SwitchKind::AccumulatorEmpty)
            .map(|e| e.time)
    }

    /// The trace samples of hop `k`: from its push's start until the next push starts
    /// (the last hop takes the rest).
    pub fn samples_of(&self, k: usize) -> Range<usize> {
        let start = self.hops[k].push_start_time;
        let end_time = self
            .hops
            .get(k + 1)
            .map_or(f64::INFINITY, |n| n.push_start_time);
        let first = self.trace.partition_point(|s| s.sample.time < start);
        let end = self.trace.partition_point(|s| s.sample.time < end_time);
        first..end.max(first)
    }

    /// The run cut at the end of the hop in progress at `t` (s): its landing's bottom,
    /// where the next push would start. The whole run when `t` is past its last hop.
    pub fn until_hop_end(&self, t: f64) -> HopRun {
        let k = self.trace.partition_point(|s| s.sample.time <= t);
        let Some(last) =
            (0..self.hops.len()).find(|&h| self.samples_of(h).end > k.saturating_sub(1))
        else {
            return self.clone();
        };
        let end = self.samples_of(last).end;
        let t_end = self.trace[..end].last().map_or(0.0, |s| s.sample.time);
        HopRun {
            trace: self.trace[..end].to_vec(),
            hops: self.hops[..=last].to_vec(),
            events: self
                .events
                .iter()
                .filter(|e| e.time <= t_end)
                .copied()
                .collect(),
            ..self.clone()
        }
    }
}

/// The safe stop `stop` applied to `sim` now, then the run to its end (one cutoff,
/// flight and landing at most: within `opts.max_time`), and the state it ends in (at
/// rest) added to the trace after the last grid sample.
pub(crate) fn finish_stop<M, S, const N: usize, const K: usize>(
    sim: &mut super::driver::Simulation<M, S, N, K>,
    rec: &mut super::driver::Record<M, N, K>,
    opts: &super::options::SimOptions,
    stop: impl FnOnce(
        &M,
        f64,
        &mut nalgebra::SVector<f64, N>,
        &mut M::Ctx,
        &Peaks,
        &mut Vec<M::Report>,
    ) -> super::hybrid::Transition,
) -> Result<(), super::SimError>
where
    M: super::hybrid::HybridModel<N, K, Sample = HopSample> + Clone,
    S: crate::numerics::stepper::StepControl<N>
        + for<'a> crate::numerics::stepper::Stepper<N, super::driver::Frozen<'a, M, N, K>>,
{
    let t_end = sim.time() + opts.max_time;
    let status = sim.intervene(rec, stop);
    if status != super::driver::Status::Ended
        && sim.advance(t_end, rec, |_| false)? != super::driver::Status::Ended
    {
        return Err(super::SimError::Timeout(t_end));
    }
    if opts.sample_rate.is_some()
        && rec
            .samples
            .last()
            .is_some_and(|s| s.sample.time < sim.time())
    {
        rec.samples.push(sim.sample_now());
    }
    Ok(())
}
