//! The run record: what a run produces, shared by every model.
//!
//! Words: a *hop* is one push and, on a vertical leg, its flight and landing
//! ([`Hop`]); a *run* is what one command or scenario produces ([`Run`]): its
//! hops, trace ([`HopSample`]: the actuator's [`Sample`], the phase and the body), energy
//! audit ([`EnergyAudit`]), located switches ([`SwitchEvent`]), the accumulator it had
//! ([`AccumulatorSetting`]) and the baseline of its work amplification. The paper's jump
//! is a run of one hop on the horizontal leg. The chain: the leg models report
//! [`LegEvent`]s and sample [`HopSample`]s; [`Run::from_reports`] makes the run
//! record; every output is a view of it: the ROS `JumpResult` message (one hop's result,
//! `crate::interfaces::messages`), the JSON and text of `hopper_sim` (`crate::output`),
//! the CSV trace (serde of [`HopSample`]).

use std::ops::Range;

use serde::Serialize;

use super::hybrid::{peak, Peaks};
use crate::params::actuator::AccumulatorParams;

/// Why the jump ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The piston could no longer push the load.
    Separation,
    /// The piston reached the end of its stroke.
    StrokeEnd,
    /// The controller closed the valve at the commanded takeoff velocity; with an ideal
    /// valve and incompressible oil the piston stops there and the load leaves.
    ValveCutoff,
}

impl EndReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            EndReason::Separation => "separation",
            EndReason::StrokeEnd => "stroke_end",
            EndReason::ValveCutoff => "valve_cutoff",
        }
    }
}

/// The accumulator a run had, as its results report it: connected or not, with its
/// precharge and size (both 0 when it is disconnected).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AccumulatorSetting {
    #[serde(rename = "accumulator_enabled")]
    pub enabled: bool,
    /// Pa
    pub precharge_pressure: f64,
    /// m^3
    #[serde(rename = "accumulator_volume")]
    pub volume: f64,
}

impl AccumulatorSetting {
    pub fn of(acc: &AccumulatorParams) -> Self {
        let (precharge_pressure, volume) = if acc.enabled {
            (acc.precharge_pressure, acc.volume)
        } else {
            (0.0, 0.0)
        };
        AccumulatorSetting {
            enabled: acc.enabled,
            precharge_pressure,
            volume,
        }
    }
}

/// A located switch of the hybrid system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SwitchEvent {
    /// s
    pub time: f64,
    pub kind: SwitchKind,
    /// m
    pub position: f64,
    /// m/s
    pub velocity: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchKind {
    AccumulatorEmpty,
    AccumulatorCharging,
    Separation,
    StrokeEnd,
    ValveCutoff,
}

/// Where the energy from the supply went (J). `residual` = supply minus the rest: the
/// integration error, to be compared with the supply work.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct EnergyAudit {
    pub supply: f64,
    pub tank: f64,
    pub throttling: f64,
    pub friction: f64,
    pub gas_stored: f64,
    pub kinetic: f64,
    /// Accumulator inlet throttle loss (compressible model only).
    pub inlet_throttling: f64,
    /// Internal leakage loss (compressible model only).
    pub leakage: f64,
    /// Compressibility work of the oil, integral of sum p*(V/beta_eff)*dp over the chambers
    /// (compressible model only): what the oil holds compressed at the end, less what it
    /// gave back expanding in a larger volume than it was compressed in; may be < 0.
    pub oil_compression: f64,
    /// Piston seal friction loss, integral of F_f(v)*v (compressible model only; 0 while
    /// `cylinder.coulomb_friction` = `stribeck_friction` = 0). `friction` is the viscous B*v^2.
    pub seal_friction: f64,
    /// Heat the accumulator gas gave its shell, integral of Q_w (compressible model with
    /// `accumulator.thermal_time_constant` > 0 only); `gas_stored` is then the gas's
    /// recoverable gauge energy m_g*c_v*(T - T0) - p_atm*(V0 - V_gas).
    pub gas_heat: f64,
    pub residual: f64,
}

/// One sampled instant of the jump (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Sample {
    /// s since the jump started
    pub time: f64,
    pub p_supply: f64,
    pub p_tank: f64,
    pub p_a: f64,
    pub p_b: f64,
    pub p_gas: f64,
    /// q_v (m^3/s)
    pub q_valve: f64,
    /// q_c (m^3/s), > 0 when the accumulator gives oil
    pub q_accumulator: f64,
    /// q_a (m^3/s)
    pub q_a: f64,
    /// q_b (m^3/s)
    pub q_b: f64,
    /// V_gas (m^3)
    pub gas_volume: f64,
    /// m
    pub position: f64,
    /// m/s
    pub velocity: f64,
    /// m/s^2
    pub acceleration: f64,
    /// N
    pub force: f64,
    /// F*v (W)
    pub power: f64,
    /// u (-)
    pub valve_opening: f64,
    pub in_contact: bool,
    pub accumulator_holding: bool,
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
pub struct Hop {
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
pub struct Run {
    pub hops: Vec<Hop>,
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
    /// work amplification's denominator, once [`Run::with_baseline`] gave it (NaN
    /// when it could not be computed).
    pub baseline_kinetic_energy: Option<f64>,
}

impl Hop {
    /// A hop that starts its push at `t`, with nothing measured yet.
    pub fn starting(index: u32, t: f64) -> Self {
        Hop {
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
pub enum LegEvent {
    /// The accumulator emptied or started holding oil, or the valve was cut off.
    Switch(SwitchEvent),
    /// The push ended (vertical leg: the flight begins).
    Takeoff(Hop),
    /// The body is at its apex.
    Apex(Hop),
    /// A hop is complete (horizontal: the push ended).
    HopDone(Hop),
}

impl Hop {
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

impl Run {
    /// A run's record from what its simulation reported and sampled, its state at the
    /// end (energy audit, potential energy, impact losses, time and steps), its peaks and
    /// the accumulator it had.
    pub fn from_reports(
        reports: &[LegEvent],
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
                LegEvent::Switch(e) => events.push(*e),
                LegEvent::HopDone(h) => {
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
                LegEvent::Takeoff(_) | LegEvent::Apex(_) => {}
            }
        }
        // A vertical hop is reported after its landing: its takeoff goes back in order
        // (stable: simultaneous events keep the order they were located in).
        events.sort_by(|a, b| a.time.total_cmp(&b.time));
        Run {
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
    pub fn until_hop_end(&self, t: f64) -> Run {
        let k = self.trace.partition_point(|s| s.sample.time <= t);
        let Some(last) =
            (0..self.hops.len()).find(|&h| self.samples_of(h).end > k.saturating_sub(1))
        else {
            return self.clone();
        };
        let end = self.samples_of(last).end;
        let t_end = self.trace[..end].last().map_or(0.0, |s| s.sample.time);
        Run {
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
