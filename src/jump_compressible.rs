//! One jump of the compressible model ([`crate::model::compressible`]), integrated by
//! RODAS3 with event location on its dense output. [`crate::jump::simulate`] calls this
//! when any fidelity effect is on; the outputs are the same types as the paper model's.
//! The Jacobian is analytic ([`CompressibleActuator::jacobian_columns`]), so a step costs
//! three right-hand side evaluations (RODAS3's stages 3 and 4 and f(y1), which also
//! gives the step's events and the next step's Jacobian).
//!
//! Events (each when its function falls from > 0 to <= 0), located to `EVENT_TIME_TOL`:
//! - stroke end: L - x;
//! - separation: net push F - B*v (armed once it has been positive: the jump starts
//!   from rest with zero chamber pressures);
//! - the accumulator starts holding oil (P0 - p_a) or gives back the last of it
//!   (p_a - P0 without throttle, V0 - V_gas with one): the right-hand side switches
//!   and the stepper restarts.

use std::cell::RefCell;

use crate::integrator::{earliest_crossing, Rosenbrock, SampleGrid, Tolerances};
use crate::jump::{
    EndReason, EnergyAudit, Jump, JumpSummary, Sample, SimError, SimOptions, SwitchEvent,
    SwitchKind, EVENT_TIME_TOL,
};
use crate::model::compressible::{idx, CompressibleActuator, Outputs, State, N, ND};
use crate::model::AccumulatorMode;
use crate::params::ActuatorParams;

/// Typical magnitudes of the state components (for the tolerances).
fn scales(sys: &CompressibleActuator) -> State {
    let x = sys.cylinder.stroke;
    let v = sys.valve.rated_flow / sys.cylinder.area_a;
    let p = sys.supply_pressure;
    let omega = sys.spool.map_or(1.0, |s| s.omega);
    let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
    let e = sys.supply_pressure * sys.cylinder.area_a * sys.cylinder.stroke;
    State::from_column_slice(&[x, v, p, p, 1.0, omega, vol, e, e, e, e, e, e, e])
}

#[inline]
fn event_functions(
    sys: &CompressibleActuator,
    y: &State,
    o: &Outputs,
    mode: AccumulatorMode,
    armed: bool,
    v_cut: Option<f64>,
) -> [f64; 4] {
    [
        sys.cylinder.stroke - y[idx::X],
        if armed { o.net_push } else { 1.0 },
        sys.accumulator_event(y[idx::P_A], y[idx::GAS_VOLUME], mode),
        v_cut.map_or(1.0, |vc| vc - y[idx::V]),
    ]
}

/// A trace sample of the compressible model at (t, y) with outputs `o`.
pub(crate) fn sample_of(
    sys: &CompressibleActuator,
    t: f64,
    y: &State,
    o: &Outputs,
    mode: AccumulatorMode,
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
        gas_volume: o.gas_volume,
        position: y[idx::X],
        velocity: v,
        acceleration: o.acceleration,
        force: o.force,
        power: o.force * v,
        valve_opening: o.opening,
        in_contact: true,
        accumulator_holding: mode == AccumulatorMode::Holding,
    }
}

/// Peak values over the step ends and two interior points of every step. The gas peaks
/// are tracked through a monotone key and converted once at the end: P_gas(V_gas) falls
/// with V_gas (throttle), V_gas(P_gas) falls with P_gas (no throttle), so the peaks of
/// P_gas and of the oil held V0 - V_gas come from the least V_gas (or largest P_gas).
#[derive(Default)]
struct Peaks {
    power: f64,
    p_a: f64,
    p_b: f64,
    /// A sample with the accumulator empty (P_gas = P0, no oil).
    empty: bool,
    /// Least V_gas of the holding samples (throttle).
    least_gas_volume: Option<f64>,
    /// Largest P_gas of the holding samples (no throttle).
    largest_gas_pressure: Option<f64>,
}

impl Peaks {
    /// At state y in `mode` (the same values as [`Outputs`]' at y).
    #[inline]
    fn update(&mut self, sys: &CompressibleActuator, y: &State, mode: AccumulatorMode) {
        let (p_a, p_b) = (y[idx::P_A].max(0.0), y[idx::P_B].max(0.0));
        self.power = self.power.max(sys.cylinder.force(p_a, p_b) * y[idx::V]);
        self.p_a = self.p_a.max(p_a);
        self.p_b = self.p_b.max(p_b);
        let Some(acc) = sys.accumulator else {
            return;
        };
        if mode != AccumulatorMode::Holding {
            self.empty = true;
        } else if sys.throttle.is_some() {
            let v = y[idx::GAS_VOLUME];
            self.least_gas_volume = Some(self.least_gas_volume.map_or(v, |l| l.min(v)));
        } else {
            // As in CompressibleActuator::gas_state.
            let pg = p_a.max(1e-3 * acc.precharge);
            self.largest_gas_pressure = Some(self.largest_gas_pressure.map_or(pg, |l| l.max(pg)));
        }
    }

    /// (peak P_gas, peak oil volume held).
    fn gas(&self, sys: &CompressibleActuator) -> (f64, f64) {
        let Some(acc) = sys.accumulator else {
            return (0.0, 0.0);
        };
        let (mut p_gas, mut oil) = (0.0f64, 0.0f64);
        if self.empty {
            p_gas = acc.precharge;
        }
        let holding = match (self.least_gas_volume, self.largest_gas_pressure) {
            (Some(v), _) => Some((acc.gas_pressure(v), v)),
            (None, Some(pg)) => Some((pg, acc.gas_volume_at(pg))),
            _ => None,
        };
        if let Some((pg, v)) = holding {
            p_gas = p_gas.max(pg);
            oil = oil.max(acc.volume - v);
        }
        (p_gas, oil)
    }
}

/// The outputs `o` of the last right-hand side evaluation, at `y`.
struct LastOutputs {
    valid: bool,
    y: State,
    o: Outputs,
}

/// Most accumulator switches in one jump before the run is declared chattering.
const MAX_SWITCHES: usize = 10_000;

/// The jump with compressible oil; `params` and `opts` are already checked.
pub(crate) fn simulate(params: &ActuatorParams, opts: &SimOptions) -> Result<Jump, SimError> {
    let mut sys = CompressibleActuator::new(params, opts.valve_opening);
    // The controller's cutoff: armed until the load first reaches this velocity.
    let mut v_cut = opts.valve_cutoff_velocity;
    // Stalled, fully pressurised: can the actuator push at all?
    let stall = sys.cylinder.force(sys.supply_pressure, sys.tank_pressure);
    if stall <= 0.0 {
        return Err(SimError::NoMotion(stall));
    }
    let mut y = sys.initial_state();
    let mut t = 0.0;
    let mut mode = sys.mode_for(&y);
    let o0 = sys.outputs(&y, mode);
    let mut armed = o0.net_push > 0.0;

    let sc = scales(&sys);
    let tol = Tolerances {
        rtol: opts.stiff_rtol,
        atol: sc * opts.stiff_rtol,
    };
    // The outputs of the last right-hand side evaluation: after an accepted step that is
    // f(y1), which gives this step's events and the next step's Jacobian without
    // another evaluation. Written in place (Outputs is large); invalidated at events,
    // where y, the mode or the system change.
    let last = RefCell::new(LastOutputs {
        valid: false,
        y: State::zeros(),
        o: Outputs::default(),
    });
    let mut stepper = Rosenbrock::<N, ND>::new(tol, opts.max_step);
    let mut trace = Vec::new();
    let mut grid = SampleGrid::new(opts.sample_rate);
    if let Some(rate) = opts.sample_rate {
        trace.reserve((0.15 * rate) as usize + 1);
        trace.push(sample_of(&sys, 0.0, &y, &o0, mode));
    }
    let mut peaks = Peaks::default();
    peaks.update(&sys, &y, mode);
    let mut events = Vec::new();
    let mut empty_time = None;
    let mut switches = 0usize;
    let mut g_prev: Option<[f64; 4]> = None;

    let end_reason = loop {
        let m = mode;
        let mut rhs = |_t: f64, y: &State| {
            let mut c = last.borrow_mut();
            c.o = sys.outputs(y, m);
            c.y = *y;
            c.valid = true;
            sys.derivative_from(y, &c.o, m)
        };
        // The Jacobian is analytic: no right-hand side evaluations.
        let mut jac = |_f: &mut _, _t: f64, y: &State, _f0: &State| {
            let mut j = nalgebra::SMatrix::<f64, N, ND>::zeros();
            let c = last.borrow();
            if c.valid && c.y == *y {
                sys.jacobian_columns(y, &c.o, m, &mut j);
            } else {
                sys.jacobian_columns(y, &sys.outputs(y, m), m, &mut j);
            }
            j
        };
        let step = stepper
            .step(&mut rhs, &mut jac, t, &y, opts.max_time)
            .map_err(|f| SimError::StepFailure { t: f.t, h: f.h })?;

        // Earliest event in this step; g at the start is the last step's g at its end.
        let g0 = match g_prev {
            Some(g) => g,
            None => event_functions(&sys, &step.y0, &sys.outputs(&step.y0, m), m, armed, v_cut),
        };
        let (g1, push1) = {
            let c = last.borrow();
            let o1 = if c.valid && c.y == step.y1 {
                c.o
            } else {
                sys.outputs(&step.y1, m)
            };
            (
                event_functions(&sys, &step.y1, &o1, m, armed, v_cut),
                o1.net_push,
            )
        };
        // A phase that starts on its boundary is bracketed from inside the step.
        let hit = earliest_crossing(
            step.t0,
            step.t1(),
            &g0,
            &g1,
            |tt, i| {
                let ys = step.eval(tt);
                event_functions(&sys, &ys, &sys.outputs(&ys, m), m, armed, v_cut)[i]
            },
            EVENT_TIME_TOL,
        );
        let t_end = hit.map_or(step.t1(), |(te, _)| te);

        if let Some(g) = grid.as_mut() {
            g.until(t_end, |ts| {
                let ys = step.eval(ts);
                let o = sys.outputs(&ys, m);
                trace.push(sample_of(&sys, ts, &ys, &o, m));
            });
        }

        // Peaks at the step's end and inside it, independent of the trace's sampling.
        for frac in [1.0 / 3.0, 2.0 / 3.0] {
            let yp = step.eval(step.t0 + frac * (t_end - step.t0));
            peaks.update(&sys, &yp, m);
        }
        t = t_end;
        g_prev = None;
        if hit.is_none() {
            y = step.y1;
            peaks.update(&sys, &y, m);
            if !armed && push1 > 0.0 {
                armed = true;
            } else {
                g_prev = Some(g1);
            }
        } else {
            y = step.truncated_state(t_end);
            peaks.update(&sys, &y, m);
            armed |= sys.outputs(&y, m).net_push > 0.0;
        }
        let Some((_, which)) = hit else {
            if t >= opts.max_time {
                return Err(SimError::Timeout(opts.max_time));
            }
            continue;
        };
        last.borrow_mut().valid = false;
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
                // The controller closes the valve (through the spool's dynamics when
                // they are on); the push goes on until the load separates.
                push(&mut events, &y, SwitchKind::ValveCutoff);
                v_cut = None;
                sys = CompressibleActuator::new(params, 0.0);
                stepper.reset();
            }
            _ => {
                let a = sys
                    .accumulator
                    .expect("accumulator events need an accumulator");
                switches += 1;
                if switches > MAX_SWITCHES {
                    return Err(SimError::StepFailure {
                        t,
                        h: stepper.next_step_size(),
                    });
                }
                if mode == AccumulatorMode::Holding {
                    // Exactly empty: gas back at V0 (and chamber A at P0 without throttle).
                    if sys.throttle.is_some() {
                        y[idx::GAS_VOLUME] = a.volume;
                    } else {
                        y[idx::P_A] = a.precharge;
                    }
                    mode = AccumulatorMode::Empty;
                    empty_time.get_or_insert(t);
                    push(&mut events, &y, SwitchKind::AccumulatorEmpty);
                } else {
                    // Starts taking oil at p_a = P0 with the gas at V0.
                    y[idx::P_A] = a.precharge;
                    y[idx::GAS_VOLUME] = a.volume;
                    mode = AccumulatorMode::Holding;
                    push(&mut events, &y, SwitchKind::AccumulatorCharging);
                }
                stepper.reset();
            }
        }
    };

    let v = y[idx::V];
    let kinetic = sys.load.kinetic_energy(v);
    let gas = sys.gas_energy(&y, mode);
    let energy = EnergyAudit {
        supply: y[idx::E_SUPPLY],
        tank: y[idx::E_TANK],
        throttling: y[idx::E_VALVE],
        friction: y[idx::E_FRICTION],
        gas_stored: gas,
        kinetic,
        inlet_throttling: y[idx::E_INLET],
        leakage: y[idx::E_LEAKAGE],
        oil_compression: y[idx::E_COMPRESSION],
        residual: y[idx::E_SUPPLY]
            - (y[idx::E_TANK]
                + y[idx::E_VALVE]
                + y[idx::E_FRICTION]
                + y[idx::E_INLET]
                + y[idx::E_LEAKAGE]
                + y[idx::E_COMPRESSION]
                + gas
                + kinetic),
    };
    let acc = params.accumulator;
    let peak_gas = peaks.gas(&sys);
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
            peak_gas_pressure: peak_gas.0,
            peak_oil_volume: peak_gas.1,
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
