//! One jump: the hybrid simulation of the actuator from rest until the load leaves the
//! piston, with event location at every switch, an energy audit and sampled traces.
//!
//! The jump is a sequence of smooth phases separated by events, each located on the
//! dense output to `EVENT_TIME_TOL`:
//! - the accumulator becomes empty (V_gas reaches V0) or starts holding oil again
//!   (valve-only chamber pressure rises above P0): the right-hand side switches and the
//!   stepper restarts;
//! - the load separates (net push F - f falls to zero, or chamber A would cavitate at a
//!   switch): the jump ends, the load keeps its velocity;
//! - the stroke ends (x_p = stroke): the jump ends.

use serde::Serialize;

use crate::integrator::{earliest_crossing, Dopri5, SampleGrid, Tolerances};
use crate::model::system::{idx, N};
use crate::model::{AccumulatorMode, Actuator, Outputs, State};
use crate::params::ActuatorParams;

/// Event times are located to this absolute tolerance (s).
pub const EVENT_TIME_TOL: f64 = 1e-12;

/// How to run the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Relative tolerance of the paper model's DOPRI5 stepper; absolute tolerances follow
    /// from it and the problem's scales.
    pub rtol: f64,
    /// Relative tolerance of the compressible model's RODAS3 stepper (any `fidelity.*`
    /// effect on). Third order, so it reaches the same accuracy at a looser value: at 1e-7
    /// the 40 mL jump is within 3e-7 m/s of an rtol 1e-10 run and its energy balance
    /// closes to 3e-8 of the supply, in under 1 ms.
    pub stiff_rtol: f64,
    /// Trace sample rate (Hz); `None` records no trace.
    pub sample_rate: Option<f64>,
    /// Normalised valve opening u in (0, 1], held from t = 0.
    pub valve_opening: f64,
    /// Give up if the load has not left by this time (s).
    pub max_time: f64,
    /// Largest integration step (s).
    pub max_step: f64,
    /// Close the valve when the load reaches this velocity (m/s): the jump controller's
    /// cutoff. `None` keeps the valve open until the load leaves (the paper's jump).
    pub valve_cutoff_velocity: Option<f64>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            rtol: 1e-10,
            stiff_rtol: 1e-7,
            sample_rate: None,
            valve_opening: 1.0,
            max_time: 10.0,
            max_step: 5e-3,
            valve_cutoff_velocity: None,
        }
    }
}

impl SimOptions {
    pub fn with_rate(mut self, rate: f64) -> Self {
        self.sample_rate = Some(rate);
        self
    }
}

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
    pub residual: f64,
}

/// One sampled instant of the jump (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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

/// The outcome of one jump.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JumpSummary {
    /// m/s
    pub takeoff_velocity: f64,
    /// J
    pub kinetic_energy: f64,
    /// s
    pub separation_time: f64,
    /// m
    pub separation_position: f64,
    pub end_reason: EndReason,
    pub energy: EnergyAudit,
    /// W
    pub peak_power: f64,
    /// Pa
    pub peak_chamber_a_pressure: f64,
    /// Pa
    pub peak_chamber_b_pressure: f64,
    /// Pa
    pub peak_gas_pressure: f64,
    /// Largest oil volume held by the accumulator (m^3)
    pub peak_oil_volume: f64,
    /// Time the accumulator first gave back all its oil (s), if it did.
    pub accumulator_empty_time: Option<f64>,
    pub accumulator_enabled: bool,
    /// Pa
    pub precharge_pressure: f64,
    /// m^3
    pub accumulator_volume: f64,
    pub events: Vec<SwitchEvent>,
    pub steps: usize,
}

/// A simulated jump: its summary and (when asked for) its trace.
#[derive(Debug, Clone, PartialEq)]
pub struct Jump {
    pub summary: JumpSummary,
    pub trace: Vec<Sample>,
}

/// Why a jump could not be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("invalid parameters: {0}")]
    InvalidParameters(String),
    #[error("invalid options: {0}")]
    InvalidOptions(String),
    #[error("the actuator cannot move the load: net push at rest is {0:.3} N")]
    NoMotion(f64),
    #[error("the load did not leave the piston within {0} s")]
    Timeout(f64),
    #[error("the integrator could not make progress at t = {t} s (step {h} s)")]
    StepFailure { t: f64, h: f64 },
}

/// Absolute tolerance scales for the state components.
fn atol(sys: &Actuator, rtol: f64) -> State {
    let x = sys.cylinder.stroke;
    let v = sys.valve.rated_flow / sys.cylinder.area_a;
    let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
    let e = sys.supply_pressure * sys.cylinder.area_a * sys.cylinder.stroke;
    State::from_column_slice(&[x, v, vol, e, e, e, e]) * rtol
}

/// Event functions; each ends or switches the phase when it falls from > 0 to <= 0.
#[inline]
fn event_functions(
    sys: &Actuator,
    y: &State,
    mode: AccumulatorMode,
    u: f64,
    v_cut: Option<f64>,
) -> [f64; 4] {
    let o = sys.outputs(y, mode, u);
    let acc = match (mode, sys.accumulator) {
        // Holding: V0 - V_gas reaches 0 when it has given back all its oil.
        (AccumulatorMode::Holding, Some(a)) => a.volume - y[idx::GAS_VOLUME],
        // Empty: P0 - p_a(valve only) reaches 0 when the chamber climbs to the precharge.
        (AccumulatorMode::Empty, Some(a)) => {
            a.precharge - sys.valve_only_chamber_a_pressure(y[idx::V], u)
        }
        _ => 1.0,
    };
    [
        sys.cylinder.stroke - y[idx::X],
        o.net_push,
        acc,
        v_cut.map_or(1.0, |vc| vc - y[idx::V]),
    ]
}

fn sample_of(
    sys: &Actuator,
    t: f64,
    y: &State,
    o: &Outputs,
    mode: AccumulatorMode,
    u: f64,
) -> Sample {
    let v = y[idx::V];
    Sample {
        time: t,
        p_supply: sys.supply_pressure,
        p_tank: sys.tank_pressure,
        p_a: o.p_a,
        p_b: o.p_b,
        p_gas: o.p_gas,
        q_valve: o.q_v,
        q_accumulator: o.q_c,
        q_a: o.q_a,
        q_b: o.q_b,
        gas_volume: y[idx::GAS_VOLUME],
        position: y[idx::X],
        velocity: v,
        acceleration: o.acceleration,
        force: o.force,
        power: o.force * v,
        valve_opening: u,
        in_contact: true,
        accumulator_holding: mode == AccumulatorMode::Holding,
    }
}

#[derive(Default)]
struct Peaks {
    power: f64,
    p_a: f64,
    p_b: f64,
    p_gas: f64,
    oil: f64,
}

impl Peaks {
    fn update(&mut self, sys: &Actuator, y: &State, o: &Outputs) {
        self.power = self.power.max(o.force * y[idx::V]);
        self.p_a = self.p_a.max(o.p_a);
        self.p_b = self.p_b.max(o.p_b);
        self.p_gas = self.p_gas.max(o.p_gas);
        if let Some(a) = sys.accumulator {
            self.oil = self.oil.max(a.oil_volume(y[idx::GAS_VOLUME]));
        }
    }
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
    if params.fidelity.any_enabled() {
        return crate::jump_compressible::simulate(params, opts);
    }
    let v_cut = opts.valve_cutoff_velocity;
    if let Some(vc) = v_cut {
        if !(vc.is_finite() && vc > 0.0) {
            return Err(SimError::InvalidOptions(format!(
                "valve cutoff velocity must be > 0 m/s, got {vc}"
            )));
        }
    }
    let sys = Actuator::from(params);
    let mut y = sys.initial_state();
    let mut t = 0.0;
    let mut mode = sys.mode_for(&y, u);
    let o0 = sys.outputs(&y, mode, u);
    if o0.net_push <= 0.0 {
        return Err(SimError::NoMotion(o0.net_push));
    }

    let tol = Tolerances {
        rtol: opts.rtol,
        atol: atol(&sys, opts.rtol),
    };
    let mut stepper = Dopri5::<N>::new(tol, opts.max_step);
    let mut trace = Vec::new();
    let mut grid = SampleGrid::new(opts.sample_rate);
    if let Some(rate) = opts.sample_rate {
        // Rough size: the paper's jumps last ~0.1 s.
        trace.reserve((0.15 * rate) as usize + 1);
        trace.push(sample_of(&sys, 0.0, &y, &o0, mode, u));
    }
    let mut peaks = Peaks::default();
    peaks.update(&sys, &y, &o0);
    let mut events = Vec::new();
    let mut empty_time = None;

    let end_reason = loop {
        let m = mode;
        let mut rhs = |_t: f64, y: &State| sys.derivative(y, m, u);
        let step = stepper
            .step(&mut rhs, t, &y, opts.max_time)
            .map_err(|f| SimError::StepFailure { t: f.t, h: f.h })?;

        // Earliest event in this step.
        let g0 = event_functions(&sys, &step.y0, m, u, v_cut);
        let g1 = event_functions(&sys, &step.y1, m, u, v_cut);
        // A phase that starts exactly on its boundary (the accumulator has just begun to
        // take oil at V0) can leave it again within the first step; earliest_crossing
        // brackets that from inside the step.
        let hit = earliest_crossing(
            step.t0,
            step.t1(),
            &g0,
            &g1,
            |tt, i| event_functions(&sys, &step.eval(tt), m, u, v_cut)[i],
            EVENT_TIME_TOL,
        );
        let t_end = hit.map_or(step.t1(), |(te, _)| te);

        // Samples on the uniform grid inside this step.
        if let Some(g) = grid.as_mut() {
            g.until(t_end, |ts| {
                let ys = step.eval(ts);
                let o = sys.outputs(&ys, m, u);
                trace.push(sample_of(&sys, ts, &ys, &o, m, u));
            });
        }

        // Peaks from the step's dense output, so they do not depend on whether (or how
        // finely) a trace is sampled: a quantity that is higher inside the step than at
        // its ends has its maximum located by golden-section search.
        {
            let quantities = |tt: f64| {
                let yp = step.eval(tt);
                let o = sys.outputs(&yp, m, u);
                [o.force * yp[idx::V], o.p_a, o.p_b, o.p_gas]
            };
            // A maximum inside the step shows as a midpoint above both ends, or as an end
            // whose value rises on the way in (a maximum between that end and the midpoint,
            // which the midpoint alone misses). Golden-section search locates it on that
            // half of the step (or on the whole step when the midpoint is highest).
            let (a, b) = (step.t0, t_end);
            let eps = 1e-6 * (b - a);
            let (qa, qb, qm) = (quantities(a), quantities(b), quantities(0.5 * (a + b)));
            // The slope at an end is only probed when that end is at or above the peak so
            // far: a maximum near the end of a step must then be the new peak.
            let so_far = [peaks.power, peaks.p_a, peaks.p_b, peaks.p_gas];
            let (mut qa_in, mut qb_in) = (None, None);
            for k in 0..4 {
                let bracket = if qm[k] > qa[k].max(qb[k]) {
                    Some((a, b))
                } else if qb[k] > qa[k] && qb[k] >= so_far[k] {
                    let q_in = *qb_in.get_or_insert_with(|| quantities(b - eps));
                    (q_in[k] > qb[k]).then_some((0.5 * (a + b), b))
                } else if qa[k] > qb[k] && qa[k] >= so_far[k] {
                    let q_in = *qa_in.get_or_insert_with(|| quantities(a + eps));
                    (q_in[k] > qa[k]).then_some((a, 0.5 * (a + b)))
                } else {
                    None
                };
                if let Some((lo, hi)) = bracket {
                    let tp =
                        crate::search::golden_max(|tt| quantities(tt)[k], lo, hi, 1e-4 * (b - a));
                    let yp = step.eval(tp);
                    peaks.update(&sys, &yp, &sys.outputs(&yp, m, u));
                }
            }
        }
        t = t_end;
        y = step.truncated_state(t_end);
        peaks.update(&sys, &y, &sys.outputs(&y, m, u));
        let Some((_, which)) = hit else {
            if t >= opts.max_time {
                return Err(SimError::Timeout(opts.max_time));
            }
            continue;
        };
        let push = |events: &mut Vec<SwitchEvent>, y: &State, kind| {
            events.push(SwitchEvent {
                time: t,
                kind,
                position: y[idx::X],
                velocity: y[idx::V],
            })
        };
        match which {
            0 => {
                y[idx::X] = sys.cylinder.stroke;
                push(&mut events, &y, SwitchKind::StrokeEnd);
                break EndReason::StrokeEnd;
            }
            1 => {
                push(&mut events, &y, SwitchKind::Separation);
                break EndReason::Separation;
            }
            3 => {
                push(&mut events, &y, SwitchKind::ValveCutoff);
                break EndReason::ValveCutoff;
            }
            _ => {
                if mode == AccumulatorMode::Holding {
                    // Exactly empty: gas back at V0 and P0.
                    if let Some(a) = sys.accumulator {
                        y[idx::GAS_VOLUME] = a.volume;
                    }
                    mode = AccumulatorMode::Empty;
                    empty_time.get_or_insert(t);
                    push(&mut events, &y, SwitchKind::AccumulatorEmpty);
                    // If the valve alone cannot keep chamber A above zero, or cannot push,
                    // the load leaves here.
                    let o = sys.outputs(&y, mode, u);
                    if o.net_push <= 0.0 {
                        push(&mut events, &y, SwitchKind::Separation);
                        break EndReason::Separation;
                    }
                } else {
                    mode = AccumulatorMode::Holding;
                    push(&mut events, &y, SwitchKind::AccumulatorCharging);
                }
                stepper.reset();
            }
        }
    };

    let v = y[idx::V];
    let kinetic = sys.load.kinetic_energy(v);
    let gas = sys.gas_energy(&y);
    let (supply, tank, throttling, friction) = (
        y[idx::E_SUPPLY],
        y[idx::E_TANK],
        y[idx::E_THROTTLE],
        y[idx::E_FRICTION],
    );
    let energy = EnergyAudit {
        supply,
        tank,
        throttling,
        friction,
        gas_stored: gas,
        kinetic,
        residual: supply - (tank + throttling + friction + gas + kinetic),
        ..EnergyAudit::default()
    };
    let acc = params.accumulator;
    Ok(Jump {
        summary: JumpSummary {
            takeoff_velocity: v,
            kinetic_energy: kinetic,
            separation_time: t,
            separation_position: y[idx::X],
            end_reason,
            energy,
            peak_power: peaks.power,
            peak_chamber_a_pressure: peaks.p_a,
            peak_chamber_b_pressure: peaks.p_b,
            peak_gas_pressure: peaks.p_gas,
            peak_oil_volume: peaks.oil,
            accumulator_empty_time: empty_time,
            accumulator_enabled: acc.enabled,
            precharge_pressure: if acc.enabled {
                acc.precharge_pressure
            } else {
                0.0
            },
            accumulator_volume: if acc.enabled { acc.volume } else { 0.0 },
            events,
            steps: stepper.accepted,
        },
        trace,
    })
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
        valve_cutoff_velocity: None,
        ..*opts
    };
    let baseline = if params.accumulator.enabled {
        simulate(&params.without_accumulator(), &base_opts)?
            .summary
            .kinetic_energy
    } else {
        jump.summary.kinetic_energy
    };
    let work_amplification = jump.summary.kinetic_energy / baseline;
    Ok(JumpReport {
        jump,
        baseline_kinetic_energy: baseline,
        work_amplification,
    })
}
