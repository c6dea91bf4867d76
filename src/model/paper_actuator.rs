//! The composed actuator at paper fidelity: valve + accumulator + cylinder + load, with
//! incompressible oil and no leakage (Section II assumptions 1-3).
//!
//! State (all SI): x_p, v, V_gas, and four energy integrals for the audit
//! (supply work, work into tank, valve throttling loss, friction loss).
//!
//! Chamber A pressure is algebraic and depends on the accumulator's mode:
//! - `Holding` (V_gas < V0): p_a = P_gas(V_gas) (eq. 9); the valve passes
//!   q_v = u*q_n*sqrt((p_s - p_a)/p_n) (eq. 4) and the accumulator gives
//!   q_c = q_a - q_v (eq. 7), so dV_gas/dt = q_c (eq. 10).
//! - `Empty` (V_gas = V0, chamber below P0): the valve alone feeds chamber A,
//!   q_v = q_a = A_p*v, so p_a = p_s - (q_a/(u*q_n))^2*p_n (eq. 4). Below zero the oil
//!   cavitates: p_a is held at 0 and the piston can no longer push (the load separates).
//! - `Disabled`: no accumulator, always as `Empty`.
//!
//! Chamber B always drains through the valve: p_b = p_t + (q_b/(u*q_n))^2*p_n (eq. 5).

use nalgebra::SVector;

use crate::model::accumulator::Accumulator;
use crate::model::cylinder::Cylinder;
use crate::model::load::Load;
use crate::model::valve::ServoValve;
use crate::params::actuator::ActuatorParams;

/// Number of state variables.
pub const N: usize = 7;
pub type State = SVector<f64, N>;

/// Indices into [`State`].
pub mod idx {
    pub const X: usize = 0;
    pub const V: usize = 1;
    pub const GAS_VOLUME: usize = 2;
    pub const E_SUPPLY: usize = 3;
    pub const E_TANK: usize = 4;
    pub const E_THROTTLE: usize = 5;
    pub const E_FRICTION: usize = 6;
}

/// Whether the accumulator is in the circuit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AccumulatorMode {
    /// No accumulator connected.
    Disabled,
    /// Gas at V0 and P0, holding no oil; chamber A below P0.
    Empty,
    /// Holding oil: chamber A pressure equals gas pressure.
    Holding,
}

/// Every algebraic quantity at one instant (SI; flows with the paper's signs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// p_a (Pa)
    pub p_a: f64,
    /// p_b (Pa)
    pub p_b: f64,
    /// P_gas (Pa); P0 while empty, 0 when disabled
    pub p_gas: f64,
    /// q_v: valve flow towards chamber A (m^3/s)
    pub q_v: f64,
    /// q_c: accumulator flow, > 0 when it gives oil (m^3/s)
    pub q_c: f64,
    /// q_a = q_v + q_c: into chamber A (m^3/s)
    pub q_a: f64,
    /// q_b: out of chamber B (m^3/s)
    pub q_b: f64,
    /// F (N)
    pub force: f64,
    /// F - f (N): the push of the piston on the load
    pub net_push: f64,
    /// load acceleration while pushed (m/s^2)
    pub acceleration: f64,
    /// p_s times the flow out of the supply port (W)
    pub supply_power: f64,
    /// p_t times the flow into the tank port (W)
    pub tank_power: f64,
    /// sum of dp*q over both metering edges (W)
    pub throttle_power: f64,
    /// B*v^2 (W)
    pub friction_power: f64,
}

/// The composed system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperActuator {
    pub supply_pressure: f64,
    pub tank_pressure: f64,
    pub valve: ServoValve,
    pub cylinder: Cylinder,
    pub load: Load,
    pub accumulator: Option<Accumulator>,
}

impl From<&ActuatorParams> for PaperActuator {
    fn from(p: &ActuatorParams) -> Self {
        PaperActuator {
            supply_pressure: p.supply_pressure,
            tank_pressure: p.tank_pressure,
            valve: ServoValve::from(&p.valve),
            cylinder: Cylinder::from(&p.cylinder),
            load: Load::from(&p.load),
            accumulator: p
                .accumulator
                .enabled
                .then(|| Accumulator::from(&p.accumulator)),
        }
    }
}

impl PaperActuator {
    /// Load at rest at x = 0, accumulator holding no oil (gas at P0, V0), zero energies.
    pub fn initial_state(&self) -> State {
        let mut y = State::zeros();
        y[idx::GAS_VOLUME] = self.accumulator.map_or(0.0, |a| a.volume);
        y
    }

    /// Chamber A pressure the valve alone would set for piston velocity v (Pa, may be < 0).
    #[inline]
    pub fn valve_only_chamber_a_pressure(&self, v: f64, u: f64) -> f64 {
        let q_a = self.cylinder.flow_a(v);
        if u == 0.0 {
            // Closed valve: chamber A is sealed. Pushing oil in or out of it is a lock
            // (+inf) or cavitation (-inf); at rest it sits at the tank reference.
            return if q_a > 0.0 {
                f64::NEG_INFINITY
            } else if q_a < 0.0 {
                f64::INFINITY
            } else {
                self.tank_pressure
            };
        }
        if u > 0.0 {
            self.supply_pressure - self.valve.edge_pressure_drop(u, q_a)
        } else {
            // A drains to tank: flow A->T is -q_a.
            self.tank_pressure + self.valve.edge_pressure_drop(u, -q_a)
        }
    }

    /// The accumulator's mode for state y: it holds oil while V_gas < V0, or at V0 when
    /// the valve alone would push chamber A above P0 (then oil starts to flow in).
    pub fn mode_for(&self, y: &State, u: f64) -> AccumulatorMode {
        match self.accumulator {
            None => AccumulatorMode::Disabled,
            Some(acc) => {
                if y[idx::GAS_VOLUME] < acc.volume
                    || self.valve_only_chamber_a_pressure(y[idx::V], u) > acc.precharge
                {
                    AccumulatorMode::Holding
                } else {
                    AccumulatorMode::Empty
                }
            }
        }
    }

    /// All algebraic quantities at state y in `mode` with valve opening u.
    #[inline]
    pub fn outputs(&self, y: &State, mode: AccumulatorMode, u: f64) -> Outputs {
        let v = y[idx::V];
        let (p_s, p_t) = (self.supply_pressure, self.tank_pressure);
        let q_a = self.cylinder.flow_a(v);
        let q_b = self.cylinder.flow_b(v);

        // Chamber A: pressure and the valve's share of its flow.
        let (p_a, p_gas, q_v) = match (mode, self.accumulator) {
            (AccumulatorMode::Holding, Some(acc)) => {
                let p = acc.gas_pressure_fast(y[idx::GAS_VOLUME]);
                let q_v = if u >= 0.0 {
                    self.valve.edge_flow(u, p_s, p)
                } else {
                    -self.valve.edge_flow(u, p, p_t)
                };
                (p, p, q_v)
            }
            _ => {
                let p = self.valve_only_chamber_a_pressure(v, u);
                let p_gas = self.accumulator.map_or(0.0, |a| a.precharge);
                (p.max(0.0), p_gas, q_a)
            }
        };
        let q_c = q_a - q_v;

        // Chamber B drains through the valve's other edge.
        let p_b_raw = if u == 0.0 {
            // Sealed chamber B: only met while the leg lands (piston retracting, the
            // chamber expands and holds vapour). Kept at 0 also for trial steps just past
            // the landing's bottom, so the right-hand side stays finite there.
            0.0
        } else if u > 0.0 {
            p_t + self.valve.edge_pressure_drop(u, q_b)
        } else {
            p_s + self.valve.edge_pressure_drop(u, q_b)
        };
        let p_b = p_b_raw.max(0.0);

        let force = self.cylinder.force(p_a, p_b);
        let net_push = self.load.net_push(force, v);
        // A closed valve (u = 0) passes nothing: chamber flows are then the accumulator's
        // or cavitation's, never the supply's or the tank's.
        let (q_supply, q_tank, throttle) = if u == 0.0 {
            (0.0, 0.0, 0.0)
        } else if u > 0.0 {
            (q_v, q_b, (p_s - p_a) * q_v + (p_b - p_t) * q_b)
        } else {
            (-q_b, -q_v, (p_s - p_b) * (-q_b) + (p_a - p_t) * (-q_v))
        };
        Outputs {
            p_a,
            p_b,
            p_gas,
            q_v,
            q_c,
            q_a,
            q_b,
            force,
            net_push,
            // eq. 14: (F - B*v)/m, the same operations as net_push / m.
            acceleration: self.load.acceleration(force, v),
            supply_power: p_s * q_supply,
            tank_power: p_t * q_tank,
            throttle_power: throttle,
            friction_power: self.load.friction(v) * v,
        }
    }

    /// The time derivatives (Pa/s) of [`Outputs`]'s p_a, p_b and p_gas at state y with
    /// outputs `o`, the piston accelerating at `acc` and the gas volume changing at
    /// `gas_rate` (the mode and the opening fixed): eq. 9 differentiated while the
    /// accumulator holds oil, eq. 4 and 5 differentiated for the valve's edges; 0 where
    /// a pressure is clamped at 0 or fixed (P0, a closed edge).
    #[inline]
    pub fn pressure_rates(
        &self,
        y: &State,
        o: &Outputs,
        mode: AccumulatorMode,
        u: f64,
        acc: f64,
        gas_rate: f64,
    ) -> (f64, f64, f64) {
        let v = y[idx::V];
        let (dq_a, dq_b) = (self.cylinder.flow_a(acc), self.cylinder.flow_b(acc));
        let (dp_a, dp_gas) = match (mode, self.accumulator) {
            (AccumulatorMode::Holding, Some(a)) => {
                let d = a.gas_pressure_rate(y[idx::GAS_VOLUME], o.p_gas, gas_rate);
                (d, d)
            }
            _ if u == 0.0 || o.p_a <= 0.0 => (0.0, 0.0),
            _ if u > 0.0 => (
                -self
                    .valve
                    .edge_pressure_drop_rate(u, self.cylinder.flow_a(v), dq_a),
                0.0,
            ),
            _ => (
                self.valve
                    .edge_pressure_drop_rate(u, -self.cylinder.flow_a(v), -dq_a),
                0.0,
            ),
        };
        let dp_b = if u == 0.0 || o.p_b <= 0.0 {
            0.0
        } else {
            self.valve
                .edge_pressure_drop_rate(u, self.cylinder.flow_b(v), dq_b)
        };
        (dp_a, dp_b, dp_gas)
    }

    /// dy/dt while the piston pushes the load.
    #[inline]
    pub fn derivative(&self, y: &State, mode: AccumulatorMode, u: f64) -> State {
        let o = self.outputs(y, mode, u);
        let mut d = State::zeros();
        d[idx::X] = y[idx::V];
        d[idx::V] = o.acceleration;
        if mode == AccumulatorMode::Holding {
            d[idx::GAS_VOLUME] = o.q_c;
        }
        d[idx::E_SUPPLY] = o.supply_power;
        d[idx::E_TANK] = o.tank_power;
        d[idx::E_THROTTLE] = o.throttle_power;
        d[idx::E_FRICTION] = o.friction_power;
        d
    }

    /// Gas energy stored relative to precharge (J).
    pub fn gas_energy(&self, y: &State) -> f64 {
        self.accumulator
            .map_or(0.0, |a| a.stored_energy(y[idx::GAS_VOLUME]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The valve-only chamber A pressure against eq. 4 and its mirror, written out with
    /// the paper's numbers (q_n = 5e-4 m^3/s, p_n = 210 bar, A_p = pi/4*25 mm^2), and a
    /// tank pressure that is not 0 so that it shows.
    #[test]
    fn valve_only_chamber_pressure_follows_the_orifice_law() {
        let p = ActuatorParams {
            tank_pressure: 3e5,
            ..ActuatorParams::default()
        };
        let sys = PaperActuator::from(&p);
        let a_p = std::f64::consts::PI / 4.0 * 0.025f64.powi(2);
        let (q_n, p_n, p_s, p_t) = (5e-4, 210e5, 210e5, 3e5);
        // The worst error over the cases, of the supply pressure.
        let mut worst: f64 = 0.0;
        let mut check = |got: f64, want: f64| worst = worst.max((got - want).abs() / p_s);
        // Extending with the valve open towards A: p_a = p_s - (A_p*v/(u*q_n))^2*p_n.
        for (v, u) in [(0.5, 1.0), (0.3, 0.6), (1.2, 1.0)] {
            let want = p_s - (a_p * v / (u * q_n)).powi(2) * p_n;
            check(sys.valve_only_chamber_a_pressure(v, u), want);
        }
        // Retracting with the valve reversed (A -> T): p_a = p_t + (A_p*|v|/(|u|*q_n))^2*p_n.
        for (v, u) in [(-0.5, -1.0), (-0.2, -0.4)] {
            let want = p_t + (a_p * v / (u * q_n)).powi(2) * p_n;
            check(sys.valve_only_chamber_a_pressure(v, u), want);
        }
        // Measured: exact.
        crate::accuracy::within("p_a against eq. 4 and its mirror (of p_s)", worst, 2e-15);
        // Closed: extending would cavitate, retracting locks, at rest the tank reference.
        assert_eq!(
            sys.valve_only_chamber_a_pressure(0.1, 0.0),
            f64::NEG_INFINITY
        );
        assert_eq!(sys.valve_only_chamber_a_pressure(-0.1, 0.0), f64::INFINITY);
        assert_eq!(sys.valve_only_chamber_a_pressure(0.0, 0.0), p_t);
    }

    /// The accumulator holds oil while its gas is compressed, or at V0 once the valve alone
    /// would push chamber A above the precharge.
    #[test]
    fn accumulator_mode_switches_at_the_precharge() {
        let p = ActuatorParams::default();
        let sys = PaperActuator::from(&p);
        let mut y = sys.initial_state();
        // At rest, open valve: chamber A would be at supply (210 bar) > P0: holding.
        assert_eq!(sys.mode_for(&y, 1.0), AccumulatorMode::Holding);
        // Fast enough that the valve alone leaves chamber A below P0: empty.
        y[idx::V] = 0.9;
        assert!(sys.valve_only_chamber_a_pressure(0.9, 1.0) < p.accumulator.precharge_pressure);
        assert_eq!(sys.mode_for(&y, 1.0), AccumulatorMode::Empty);
        // The same speed with oil in it: holding.
        y[idx::GAS_VOLUME] = 0.9 * p.accumulator.volume;
        assert_eq!(sys.mode_for(&y, 1.0), AccumulatorMode::Holding);
        // Without accumulator: disabled, whatever the state.
        let none = PaperActuator::from(&p.without_accumulator());
        assert_eq!(none.mode_for(&y, 1.0), AccumulatorMode::Disabled);
    }
}
