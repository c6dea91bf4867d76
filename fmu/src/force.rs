//! Variant 2, the actuator as a force element (the paper's own split: the hydraulics in
//! one tool, the mechanics in another). The piston's position and velocity come from the
//! mechanical side and are held over a communication step (FMI 3.0 co-simulation inputs
//! are piecewise constant); the FMU integrates what the paper's hydraulics keep as state,
//! the accumulator's gas volume (its pressure follows P*V^n = const), and the supply,
//! tank and throttling energies, with the accumulator's switch located inside the step.
//!
//! ```text
//! y = [V_gas, E_supply, E_tank, E_throttle]
//! holding: dV_gas/dt = q_c(v, V_gas, u) (eq. 11); the energies take p_s q_s, p_t q_t and
//!   the two metering edges' dp*q
//! event: holding V0 - V_gas (empty), empty P0 - p_a(valve only) (charging)
//! ```

use hopper_actuator::model::paper_actuator::{AccumulatorMode, Outputs, PaperActuator};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::sim::hybrid::{peak, HybridModel, Peaks, Transition};
use hopper_actuator::sim::outcome::{Sample, SwitchEvent, SwitchKind};
use hopper_actuator::sim::SimError;
use nalgebra::SVector;

pub const N: usize = 4;
pub const K: usize = 1;
pub type State = SVector<f64, N>;
const GAS: usize = 0;
const ES: usize = 1;
const ET: usize = 2;
const ETH: usize = 3;

/// The only event: the accumulator empties or starts holding oil.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AccumulatorSwitch;

/// The held inputs and the accumulator's mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Ctx {
    pub mode: AccumulatorMode,
    /// Valve opening (-).
    pub u: f64,
    /// Piston position (m) and velocity (m/s) from the mechanical side.
    pub x: f64,
    pub v: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct ForceElement {
    pub sys: PaperActuator,
}

impl ForceElement {
    pub fn new(params: &ActuatorParams) -> Self {
        ForceElement {
            sys: PaperActuator::from(params),
        }
    }

    /// At x = v = 0 with the gas at V0, valve at `u`.
    pub fn initial(&self, u: f64) -> (State, Ctx) {
        let mut y = State::zeros();
        y[GAS] = self.sys.accumulator.map_or(0.0, |a| a.volume);
        let mut ctx = Ctx {
            mode: AccumulatorMode::Disabled,
            u,
            x: 0.0,
            v: 0.0,
        };
        ctx.mode = self.sys.mode_for(&Self::core(&y, &ctx), u);
        (y, ctx)
    }

    /// The paper model's state (x, v, V_gas).
    fn core(y: &State, ctx: &Ctx) -> hopper_actuator::model::paper_actuator::State {
        use hopper_actuator::model::paper_actuator::idx;
        let mut s = hopper_actuator::model::paper_actuator::State::zeros();
        s[idx::X] = ctx.x;
        s[idx::V] = ctx.v;
        s[idx::GAS_VOLUME] = y[GAS];
        s
    }

    /// New kinematic inputs from the mechanical side: the mode follows them.
    pub fn set_kinematics(&self, y: &State, ctx: &mut Ctx, x: f64, v: f64) {
        ctx.x = x;
        ctx.v = v;
        ctx.mode = self.sys.mode_for(&Self::core(y, ctx), ctx.u);
    }

    /// Gas energy (J).
    pub fn gas_energy(&self, y: &State) -> f64 {
        self.sys
            .accumulator
            .map_or(0.0, |a| a.stored_energy(y[GAS]))
    }

    /// Supply, tank and throttling work so far (J).
    pub fn energies(y: &State) -> [f64; 3] {
        [y[ES], y[ET], y[ETH]]
    }
}

impl HybridModel<N, K> for ForceElement {
    type Ctx = Ctx;
    type Event = AccumulatorSwitch;
    type Outputs = Outputs;
    type Sample = Sample;
    type Report = SwitchEvent;

    const EVENTS: [AccumulatorSwitch; K] = [AccumulatorSwitch];

    fn outputs(&self, y: &State, ctx: &Ctx) -> Outputs {
        self.sys.outputs(&Self::core(y, ctx), ctx.mode, ctx.u)
    }

    fn rhs(&self, _y: &State, o: &Outputs, ctx: &Ctx) -> State {
        let mut d = State::zeros();
        if ctx.mode == AccumulatorMode::Holding {
            d[GAS] = o.q_c;
        }
        d[ES] = o.supply_power;
        d[ET] = o.tank_power;
        d[ETH] = o.throttle_power;
        d
    }

    fn events(&self, y: &State, _o: &Outputs, ctx: &Ctx) -> [f64; K] {
        [match (ctx.mode, self.sys.accumulator) {
            (AccumulatorMode::Holding, Some(a)) => a.volume - y[GAS],
            (AccumulatorMode::Empty, Some(a)) => {
                a.precharge - self.sys.valve_only_chamber_a_pressure(ctx.v, ctx.u)
            }
            _ => 1.0,
        }]
    }

    fn on_event(
        &self,
        _event: AccumulatorSwitch,
        t: f64,
        y: &mut State,
        ctx: &mut Ctx,
        _peaks: &mut Peaks,
        reports: &mut Vec<SwitchEvent>,
    ) -> Result<Transition, SimError> {
        let kind = if ctx.mode == AccumulatorMode::Holding {
            // Exactly empty: the gas back at V0 and P0.
            if let Some(a) = self.sys.accumulator {
                y[GAS] = a.volume;
            }
            ctx.mode = AccumulatorMode::Empty;
            SwitchKind::AccumulatorEmpty
        } else {
            ctx.mode = AccumulatorMode::Holding;
            SwitchKind::AccumulatorCharging
        };
        reports.push(SwitchEvent {
            time: t,
            kind,
            position: ctx.x,
            velocity: ctx.v,
        });
        Ok(Transition::Continue)
    }

    /// The element's state as a trace sample: the load moves with the piston (no
    /// acceleration output: the position and velocity are inputs).
    fn sample(&self, t: f64, y: &State, o: &Outputs, ctx: &Ctx) -> Sample {
        Sample {
            time: t,
            p_supply: self.sys.supply_pressure,
            p_tank: self.sys.tank_pressure,
            p_a: o.p_a,
            p_b: o.p_b,
            p_gas: o.p_gas,
            q_valve: o.q_v,
            q_accumulator: o.q_c,
            q_a: o.q_a,
            q_b: o.q_b,
            gas_volume: if self.sys.accumulator.is_some() {
                y[GAS]
            } else {
                0.0
            },
            position: ctx.x,
            velocity: ctx.v,
            acceleration: 0.0,
            force: o.force,
            power: o.force * ctx.v,
            valve_opening: ctx.u,
            in_contact: true,
            accumulator_holding: ctx.mode == AccumulatorMode::Holding,
        }
    }

    const TRACKS_PEAKS: bool = false;

    fn peak_quantities(&self, _y: &State, _o: &Outputs, _ctx: &Ctx) -> Peaks {
        [f64::NEG_INFINITY; peak::COUNT]
    }

    fn set_valve(&self, y: &State, ctx: &mut Ctx, u: Option<f64>) -> bool {
        let u = u.unwrap_or(ctx.u);
        if u == ctx.u {
            return false;
        }
        ctx.u = u;
        ctx.mode = self.sys.mode_for(&Self::core(y, ctx), u);
        true
    }
}
