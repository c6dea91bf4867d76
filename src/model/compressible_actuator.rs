//! The actuator with compressible oil (co-simulation grade; beyond the paper's Section II
//! assumptions 2 and 3). Chamber pressures are states; optional spool dynamics,
//! accumulator inlet throttle and internal leakage. Settings: [`crate::params::fidelity`].
//!
//! ```text
//! Oil with entrained air (mixture law, e.g. Merritt, "Hydraulic Control Systems" (1967)
//! sec. 2.5; Gholizadeh, Burton & Schoenau, "Fluid bulk modulus: a literature survey",
//! Int. J. Fluid Power 12(3) (2011)), p_abs = p + p_atm, R = X0/(1 - X0)*(p_atm/p_abs)^(1/n_air):
//!   beta_eff(p) = (1 + R) / (1/beta_l + R/(n_air*p_abs))          (X0 = 0: beta_l)
//! Chamber nodes (volumes V_A = V_dA + V_line + A_p*x, V_B = V_dB + alpha*A_p*(L - x)):
//!   C_A*dp_a/dt = q_v + q_c - q_l - A_p*v          C_A = V_A/beta_eff(p_a)
//!     (no throttle, holding: q_c = -C_gas*dp_a/dt, i.e. (C_A + C_gas)*dp_a/dt = q_v - q_l - A_p*v)
//!   C_B*dp_b/dt = q_l + alpha*A_p*v - q_bt         C_B = V_B/beta_eff(p_b)
//!   p >= 0 gauge, as the paper's p_t = 0 (cavitation: dp/dt is clipped at 0 while p <= 0)
//! Valve edges (eq. 1-3 with a laminar region of width p_lam around dp = 0):
//!   q = u*K_v*dp/(dp^2 + p_lam^2)^(1/4),  K_v = q_n/sqrt(p_n),  u = clamp(x_v/x_vmax, -1, 1)
//! Spool (optional): u'' = w_n^2*(u_cmd - u) - 2*zeta*w_n*u'; otherwise u = u_cmd.
//! Accumulator (eq. 9-12), while it holds oil (p_a > P0, or V_gas < V0 with a throttle):
//!   no throttle: V_gas = V0*(P0/p_a)^(1/n) exactly, C_gas = V_gas/(n*p_a),
//!                q_c = dV_gas/dt = -C_gas*dp_a/dt                   (eq. 10, 12)
//!   throttle:    q_c = dV_gas/dt = -K_t*dp/(dp^2 + p_lam^2)^(1/4), dp = p_a - P_gas(V_gas)
//!   empty (V_gas = V0 and p_a <= P0): q_c = 0
//! Leakage: q_l = c_l*(p_a - p_b).
//! Load (eq. 13, 14) with seal friction ([`super::seal_friction`], 0 when off):
//!   F = p_a*A_p - p_b*alpha*A_p,  F_net = F - B*v - F_f(v),  m*dv/dt = F_net while F_net > 0
//!   (the leg: F_net pushes body and foot apart in every phase).
//! Gas heat exchange ([`super::gas_heat`], accumulator.thermal_time_constant > 0): the gas
//!   temperature T is a state; P_gas = m_g*R*T/V_gas - p_atm replaces eq. 9, and
//!   no throttle: V_gas = m_g*R*T/p_abs(p_a), C_gas = V_gas/(kappa*p_abs),
//!                (C_A + C_gas)*dp_a/dt = q_v + q_th - q_l - A_p*v, q_c = -C_gas*dp_a/dt + q_th,
//!                dT/dt = (T_w - T)/(kappa*tau) + (kappa - 1)/kappa*T/p_abs*dp_a/dt
//!   throttle:    P_gas(V_gas, T), dT/dt = -(kappa - 1)*T/V_gas*q_c + (T_w - T)/tau
//!   empty:       V_gas = V0, dT/dt = (T_w - T)/tau; it takes oil again once p_a > P_gas(V0, T)
//!   Off, T is an inert state (held at 0: derivative, Jacobian row and column 0).
//! Energy: the oil's compression work is integrated as sum p*(V/beta_eff)*dp/dt, so
//!   supply = tank + valve + friction + inlet throttle + leakage + compression + gas
//!            + seal friction + gas heat + kinetic,
//!   friction = integral B*v^2 dt (viscous), seal friction = integral F_f(v)*v dt,
//!   gas heat = integral Q_w dt (to the shell), gas = [`crate::model::gas_heat::GasHeat::stored_energy`] with
//!   heat exchange (eq. 11 without).
//! ```

use nalgebra::SVector;

use crate::model::accumulator::Accumulator;
use crate::model::cylinder::Cylinder;
use crate::model::gas_heat::GasHeat;
use crate::model::load::Load;
use crate::model::paper_actuator::AccumulatorMode;
use crate::model::seal_friction::SealFriction;
use crate::model::valve::ServoValve;
use crate::model::P_ATM;
use crate::params::actuator::ActuatorParams;

/// Dynamic states (the Rosenbrock Jacobian's columns).
pub const ND: usize = 8;
/// Energy integrals, from [`idx::E_SUPPLY`].
pub const NE: usize = 9;
/// All states: dynamic + energy integrals.
pub const N: usize = ND + NE;
pub type State = SVector<f64, N>;

/// Indices into [`State`].
pub mod idx {
    pub const X: usize = 0;
    pub const V: usize = 1;
    pub const P_A: usize = 2;
    pub const P_B: usize = 3;
    /// Spool opening u = x_v/x_vmax (constant u_cmd without spool dynamics).
    pub const SPOOL: usize = 4;
    pub const SPOOL_RATE: usize = 5;
    /// V_gas; a state only with the inlet throttle (else it follows p_a).
    pub const GAS_VOLUME: usize = 6;
    /// Gas temperature T (K); a state only with heat exchange (else inert at 0).
    pub const TEMPERATURE: usize = 7;
    pub const E_SUPPLY: usize = 8;
    pub const E_TANK: usize = 9;
    pub const E_VALVE: usize = 10;
    /// Viscous friction B*v^2.
    pub const E_FRICTION: usize = 11;
    pub const E_INLET: usize = 12;
    pub const E_LEAKAGE: usize = 13;
    pub const E_COMPRESSION: usize = 14;
    /// Seal friction F_f(v)*v (0 when off).
    pub const E_SEAL: usize = 15;
    /// Heat from the gas to the accumulator shell, Q_w (0 without heat exchange).
    pub const E_HEAT: usize = 16;
}

/// Oil with optional entrained air.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oil {
    /// beta_l (Pa)
    pub bulk_modulus: f64,
    /// X0/(1 - X0): air-to-liquid volume ratio at p_atm (-)
    pub air_ratio: f64,
    /// n_air (-)
    pub air_index: f64,
}

impl Oil {
    /// R(p) = R0*(p_atm/p_abs)^(1/n_air): the air-to-liquid volume ratio at gauge pressure
    /// p >= 0 (0 without air).
    #[inline]
    pub fn air_ratio_at(&self, p: f64) -> f64 {
        if self.air_ratio == 0.0 {
            return 0.0;
        }
        self.air_ratio * super::pow_pos(P_ATM / (p + P_ATM), 1.0 / self.air_index)
    }

    /// beta_eff(p) (Pa) at gauge pressure p >= 0.
    #[inline]
    pub fn bulk_modulus_at(&self, p: f64) -> f64 {
        self.bulk_modulus_with_ratio(p, self.air_ratio_at(p))
    }

    /// beta_eff(p) with R(p) = `r` already known ([`Oil::air_ratio_at`]).
    #[inline]
    pub fn bulk_modulus_with_ratio(&self, p: f64, r: f64) -> f64 {
        if self.air_ratio == 0.0 {
            return self.bulk_modulus;
        }
        let p_abs = p + P_ATM;
        (1.0 + r) / (1.0 / self.bulk_modulus + r / (self.air_index * p_abs))
    }

    /// (beta_eff(p), d(beta_eff)/dp) at gauge pressure p >= 0. With D = 1/beta_l + R/(n*p_abs):
    /// ```text
    ///   dR/dp = -R/(n*p_abs),  dD/dp = -R*(1 + n)/(n^2*p_abs^2)
    ///   d(beta_eff)/dp = (dR/dp*D - (1 + R)*dD/dp)/D^2
    /// ```
    #[inline]
    pub fn bulk_modulus_with_slope(&self, p: f64) -> (f64, f64) {
        self.bulk_modulus_with_slope_from(p, self.air_ratio_at(p))
    }

    /// [`Oil::bulk_modulus_with_slope`] with R(p) = `r` already known (the outputs carry it,
    /// so the Jacobian needs no second power law).
    #[inline]
    pub fn bulk_modulus_with_slope_from(&self, p: f64, r: f64) -> (f64, f64) {
        if self.air_ratio == 0.0 {
            return (self.bulk_modulus, 0.0);
        }
        let n = self.air_index;
        let p_abs = p + P_ATM;
        let d = 1.0 / self.bulk_modulus + r / (n * p_abs);
        let dr = -r / (n * p_abs);
        let dd = -r * (1.0 + n) / (n * n * p_abs * p_abs);
        ((1.0 + r) / d, (dr * d - (1.0 + r) * dd) / (d * d))
    }
}

/// Orifice flow with a laminar region: K*dp/(dp^2 + p_lam^2)^(1/4); turbulent K*sqrt(|dp|)
/// for |dp| >> p_lam, linear with finite slope K/sqrt(p_lam) at dp = 0.
#[inline]
fn orifice(k: f64, dp: f64, p_lam: f64) -> f64 {
    k * dp / (dp * dp + p_lam * p_lam).sqrt().sqrt()
}

/// A chamber's pressure rate dp/dt at gauge pressure p, clipped at 0 while p <= 0 (the
/// oil cavitates: p >= 0, as the paper's p_t = 0), and whether it was.
#[inline(always)]
fn cavitation_clipped(p: f64, dp: f64) -> (f64, bool) {
    if p <= 0.0 && dp < 0.0 {
        (0.0, true)
    } else {
        (dp, false)
    }
}

/// (q, dq/d(dp)) of [`orifice`]: with w = (dp^2 + p_lam^2)^(-1/4),
/// q = K*dp*w and dq/d(dp) = K*w*(dp^2/2 + p_lam^2)/(dp^2 + p_lam^2).
#[inline]
fn orifice_with_slope(k: f64, dp: f64, p_lam: f64) -> (f64, f64) {
    let s = dp * dp + p_lam * p_lam;
    let kw = k / s.sqrt().sqrt();
    (kw * dp, kw * (0.5 * dp * dp + p_lam * p_lam) / s)
}

/// Second-order spool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spool {
    /// w_n (rad/s)
    pub omega: f64,
    /// zeta (-)
    pub zeta: f64,
}

/// Where [`CompressibleActuator::jacobian_columns`] writes: its own N x ND matrix, or
/// a composing model's larger one (the leg's, with its rows around these), which then
/// needs no scratch copy.
pub trait JacobianSink {
    /// Column `col` of the actuator's Jacobian, all N rows.
    fn set_column(&mut self, col: usize, c: &State);
    /// One entry (row and column in the actuator's indices).
    fn set(&mut self, row: usize, col: usize, v: f64);
}

impl JacobianSink for nalgebra::SMatrix<f64, N, ND> {
    #[inline]
    fn set_column(&mut self, col: usize, c: &State) {
        nalgebra::Matrix::set_column(self, col, c);
    }
    #[inline]
    fn set(&mut self, row: usize, col: usize, v: f64) {
        self[(row, col)] = v;
    }
}

/// The outputs a run's peaks are made of ([`CompressibleActuator::peak_outputs`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakOutputs {
    pub p_a: f64,
    pub p_b: f64,
    pub p_gas: f64,
    pub gas_volume: f64,
    pub force: f64,
}

impl PeakOutputs {
    pub fn of(o: &Outputs) -> Self {
        PeakOutputs {
            p_a: o.p_a,
            p_b: o.p_b,
            p_gas: o.p_gas,
            gas_volume: o.gas_volume,
            force: o.force,
        }
    }
}

/// Every algebraic quantity at one instant (SI; flows with the paper's signs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    pub p_a: f64,
    pub p_b: f64,
    /// P_gas (Pa); P0 while empty, 0 when disabled
    pub p_gas: f64,
    /// V_gas (m^3); 0 when disabled
    pub gas_volume: f64,
    /// Effective opening u (-)
    pub opening: f64,
    /// Valve flow into chamber A (m^3/s)
    pub q_v: f64,
    /// Accumulator flow, > 0 when it gives oil (m^3/s)
    pub q_c: f64,
    /// q_v + q_c: into chamber A's port (m^3/s)
    pub q_a: f64,
    /// Valve flow out of chamber B (m^3/s)
    pub q_b: f64,
    /// Leakage A -> B (m^3/s)
    pub q_leak: f64,
    pub force: f64,
    pub net_push: f64,
    pub acceleration: f64,
    pub dp_a: f64,
    pub dp_b: f64,
    pub supply_power: f64,
    pub tank_power: f64,
    pub valve_power: f64,
    pub friction_power: f64,
    pub inlet_power: f64,
    pub leakage_power: f64,
    pub compression_power: f64,
    /// Seal friction force F_f(v) (N, along v) and its power F_f*v (W).
    pub seal_force: f64,
    pub seal_power: f64,
    /// Heat flow from the gas to the shell Q_w (W), 0 without heat exchange.
    pub heat_flow: f64,
    /// dT/dt of the gas (K/s), 0 without heat exchange.
    pub temperature_rate: f64,
    /// Thermal flow q_th of the held gas (m^3/s; no throttle, holding), else 0.
    pub thermal_flow: f64,
    /// Gas compliance C_gas (m^3/Pa) of the throttle-free accumulator, 0 otherwise.
    pub gas_compliance: f64,
    /// Oil compliances V/beta_eff of chambers A and B (m^3/Pa).
    pub compliance_a: f64,
    pub compliance_b: f64,
    /// The entrained air's volume ratio R(p) in chambers A and B (-; 0 without air).
    pub air_ratio_a: f64,
    pub air_ratio_b: f64,
    /// Chamber A (B) is at the cavitation floor with dp/dt clipped to 0.
    pub cavitating_a: bool,
    pub cavitating_b: bool,
    pub cavitating: bool,
}

/// The compressible actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressibleActuator {
    pub supply_pressure: f64,
    pub tank_pressure: f64,
    pub valve: ServoValve,
    pub cylinder: Cylinder,
    pub load: Load,
    pub accumulator: Option<Accumulator>,
    pub oil: Oil,
    /// V_dA + V_line (m^3)
    pub dead_volume_a: f64,
    /// V_dB (m^3)
    pub dead_volume_b: f64,
    pub spool: Option<Spool>,
    /// K_t = q_r/sqrt(dp_r) (m^3/(s*Pa^0.5)) of the inlet throttle
    pub throttle: Option<f64>,
    /// c_l (m^3/(s*Pa)), 0 without leakage
    pub leakage: f64,
    /// Commanded opening u_cmd (-)
    pub command: f64,
    /// Piston seal friction (None: off).
    pub seal: Option<SealFriction>,
    /// Heat exchange of the accumulator gas (None: off, the polytrope of eq. 9).
    pub gas_heat: Option<GasHeat>,
    /// K_v = q_n/sqrt(p_n)
    k_valve: f64,
    /// Laminar transition of the valve edges (Pa)
    p_lam_valve: f64,
    /// Laminar transition of the inlet throttle (Pa)
    p_lam_throttle: f64,
}

/// Width p_lam of the orifices' laminar region (Pa): a short orifice turns laminar below
/// a critical Reynolds number, i.e. a drop of the order of 0.1 bar. It keeps the
/// Jacobian finite where a flow reverses (and the throttle's gas-chamber mode tame).
pub const LAMINAR_PRESSURE: f64 = 1e4;

impl CompressibleActuator {
    /// From the settings, with the valve commanded to `command` from t = 0.
    pub fn new(p: &ActuatorParams, command: f64) -> Self {
        let f = &p.fidelity;
        let accumulator = p
            .accumulator
            .enabled
            .then(|| Accumulator::from(&p.accumulator));
        let x0 = f.compressibility.air_fraction;
        let throttle = (f.accumulator_throttle.enabled && accumulator.is_some()).then(|| {
            f.accumulator_throttle.rated_flow / f.accumulator_throttle.rated_pressure_drop.sqrt()
        });
        CompressibleActuator {
            supply_pressure: p.supply_pressure,
            tank_pressure: p.tank_pressure,
            valve: ServoValve::from(&p.valve),
            cylinder: Cylinder::from(&p.cylinder),
            load: Load::from(&p.load),
            accumulator,
            oil: Oil {
                bulk_modulus: f.compressibility.bulk_modulus,
                air_ratio: x0 / (1.0 - x0),
                air_index: f.compressibility.air_polytropic_index,
            },
            dead_volume_a: f.dead_volume_a
                + if accumulator.is_some() {
                    f.line_volume
                } else {
                    0.0
                },
            dead_volume_b: f.dead_volume_b,
            spool: f.spool.enabled.then_some(Spool {
                omega: 2.0 * std::f64::consts::PI * f.spool.natural_frequency,
                zeta: f.spool.damping_ratio,
            }),
            throttle,
            leakage: if f.leakage.enabled {
                f.leakage.coefficient
            } else {
                0.0
            },
            command,
            seal: SealFriction::from_params(&p.cylinder),
            gas_heat: GasHeat::from_params(&p.accumulator),
            k_valve: p.valve.rated_flow / p.valve.rated_pressure_drop.sqrt(),
            p_lam_valve: LAMINAR_PRESSURE,
            p_lam_throttle: LAMINAR_PRESSURE,
        }
    }

    /// At rest at x = 0, both chambers at tank pressure, spool closed (or at u_cmd without
    /// spool dynamics), gas at V0, zero energies.
    pub fn initial_state(&self) -> State {
        let mut y = State::zeros();
        y[idx::P_A] = self.tank_pressure;
        y[idx::P_B] = self.tank_pressure;
        y[idx::SPOOL] = if self.spool.is_some() {
            0.0
        } else {
            self.command
        };
        y[idx::GAS_VOLUME] = self.accumulator.map_or(0.0, |a| {
            a.gas_volume_at(self.tank_pressure.max(a.precharge))
        });
        if let Some(h) = self.gas_heat {
            y[idx::TEMPERATURE] = h.initial_temperature();
            if self.tank_pressure > h.precharge {
                y[idx::GAS_VOLUME] = h.gas_volume_at(self.tank_pressure, h.temperature);
            }
        }
        y
    }

    /// The chamber pressure at which the accumulator is exactly empty (V_gas = V0) at gas
    /// temperature `temperature`: P0, or P_gas(V0, T) with heat exchange.
    #[inline]
    pub fn empty_pressure(&self, temperature: f64) -> f64 {
        match (self.gas_heat, self.accumulator) {
            (Some(h), _) => h.pressure(h.volume, temperature),
            (None, Some(a)) => a.precharge,
            (None, None) => 0.0,
        }
    }

    /// The accumulator's mode: holding while p_a > P0 (no throttle) or V_gas < V0.
    pub fn mode_for(&self, y: &State) -> AccumulatorMode {
        match self.accumulator {
            None => AccumulatorMode::Disabled,
            Some(a) => {
                let p_empty = self.empty_pressure(y[idx::TEMPERATURE]);
                let holding = if self.throttle.is_some() {
                    y[idx::GAS_VOLUME] < a.volume || y[idx::P_A] > p_empty
                } else {
                    y[idx::P_A] > p_empty
                };
                if holding {
                    AccumulatorMode::Holding
                } else {
                    AccumulatorMode::Empty
                }
            }
        }
    }

    /// The accumulator's switching function at chamber pressure `p_a`, gas volume
    /// `gas_volume` and gas temperature `temperature`: > 0 inside `mode`; it falls to 0
    /// when the accumulator starts holding oil (P_e - p_a) or gives back the last of it
    /// (p_a - P_e without throttle, V0 - V_gas with one), P_e =
    /// [`CompressibleActuator::empty_pressure`] (P0 without heat exchange).
    #[inline]
    pub fn accumulator_event(
        &self,
        p_a: f64,
        gas_volume: f64,
        temperature: f64,
        mode: AccumulatorMode,
    ) -> f64 {
        match (mode, self.accumulator) {
            (AccumulatorMode::Empty, Some(_)) => self.empty_pressure(temperature) - p_a,
            (AccumulatorMode::Holding, Some(a)) => {
                if self.throttle.is_some() {
                    a.volume - gas_volume
                } else {
                    p_a - self.empty_pressure(temperature)
                }
            }
            _ => 1.0,
        }
    }

    /// The accumulator's switch at its event ([`Self::accumulator_event`]) in a state
    /// whose first [`ND`] rows are this model's (the leg's state, the force element's):
    /// holding -> empty with the gas exactly back at V0 (and chamber A at P_e without
    /// throttle), else -> holding, starting to take oil at p_a = P_e with the gas at V0.
    /// Returns the new mode.
    pub fn switch_accumulator<const M: usize>(
        &self,
        y: &mut SVector<f64, M>,
        mode: AccumulatorMode,
    ) -> AccumulatorMode {
        let a = self
            .accumulator
            .expect("accumulator events need an accumulator");
        // P0, or P_gas(V0, T) with heat exchange.
        let p_empty = self.empty_pressure(y[idx::TEMPERATURE]);
        if mode == AccumulatorMode::Holding {
            if self.throttle.is_some() {
                y[idx::GAS_VOLUME] = a.volume;
            } else {
                y[idx::P_A] = p_empty;
            }
            AccumulatorMode::Empty
        } else {
            y[idx::P_A] = p_empty;
            y[idx::GAS_VOLUME] = a.volume;
            AccumulatorMode::Holding
        }
    }

    /// V_A(x), V_B(x) (m^3).
    #[inline]
    pub fn chamber_volumes(&self, x: f64) -> (f64, f64) {
        let c = &self.cylinder;
        (
            self.dead_volume_a + c.area_a * x,
            self.dead_volume_b + c.area_b() * (c.stroke - x),
        )
    }

    /// (P_gas, V_gas) at y in `mode`, as in [`CompressibleActuator::outputs`]: P0 and V0
    /// while empty, (0, 0) without an accumulator.
    /// ```text
    ///   throttle: P_gas = P0*(V0/V_gas)^n                     (V_gas a state)
    ///   none:     P_gas = max(p_a, 1e-3*P0), V_gas = V0*(P0/P_gas)^(1/n)
    /// ```
    #[inline]
    pub fn gas_state(&self, y: &State, mode: AccumulatorMode) -> (f64, f64) {
        let Some(acc) = self.accumulator else {
            return (0.0, 0.0);
        };
        let temp = y[idx::TEMPERATURE];
        if mode != AccumulatorMode::Holding {
            return (self.empty_pressure(temp), acc.volume);
        }
        match (self.throttle, self.gas_heat) {
            (Some(_), None) => {
                let gas_volume = y[idx::GAS_VOLUME];
                (acc.gas_pressure(gas_volume), gas_volume)
            }
            (Some(_), Some(h)) => {
                let gas_volume = y[idx::GAS_VOLUME];
                (h.pressure(gas_volume, temp), gas_volume)
            }
            (None, heat) => {
                // On the polytrope at p_a (eq. 9), or the gas law at T; a stage slightly
                // below P0 stays on its continuation.
                let pg = y[idx::P_A].max(0.0).max(1e-3 * acc.precharge);
                match heat {
                    None => (pg, acc.gas_volume_at(pg)),
                    Some(h) => (pg, h.gas_volume_at(pg, temp)),
                }
            }
        }
    }

    /// The chamber and gas pressures, the gas volume and the piston force alone, as
    /// [`CompressibleActuator::outputs`] computes them (the same bits).
    #[inline]
    pub fn peak_outputs(&self, y: &State, mode: AccumulatorMode) -> PeakOutputs {
        let p_a = y[idx::P_A].max(0.0);
        let p_b = y[idx::P_B].max(0.0);
        let (p_gas, gas_volume) = self.gas_state(y, mode);
        PeakOutputs {
            p_a,
            p_b,
            p_gas,
            gas_volume,
            force: self.cylinder.force(p_a, p_b),
        }
    }

    /// The time derivatives of [`PeakOutputs`]' p_a, p_b, p_gas (Pa/s) and V_gas (m^3/s)
    /// at y moving along `dy` (= dy/dt), `po` being the peak outputs there: the chamber
    /// pressures are states (0 while clamped at 0); the gas follows [`Self::gas_state`]
    /// differentiated: the polytrope -n p V'/V (eq. 9), the gas law
    /// p_abs (T'/T - V'/V), or V_gas on either as a function of p_a.
    #[inline]
    pub fn peak_output_rates(
        &self,
        y: &State,
        dy: &State,
        mode: AccumulatorMode,
        po: &PeakOutputs,
    ) -> (f64, f64, f64, f64) {
        let rate = |i: usize| if y[i] > 0.0 { dy[i] } else { 0.0 };
        let (dp_a, dp_b) = (rate(idx::P_A), rate(idx::P_B));
        let Some(acc) = self.accumulator else {
            return (dp_a, dp_b, 0.0, 0.0);
        };
        let (temp, d_temp) = (y[idx::TEMPERATURE], dy[idx::TEMPERATURE]);
        // T'/T, 0 without heat exchange (T inert).
        let heat_rate = if self.gas_heat.is_some() {
            d_temp / temp
        } else {
            0.0
        };
        let (p, v) = (po.p_gas, po.gas_volume);
        if mode != AccumulatorMode::Holding {
            return (dp_a, dp_b, (p + P_ATM) * heat_rate, 0.0);
        }
        let (dp_gas, dv_gas) = match (self.throttle, self.gas_heat) {
            (Some(_), None) => {
                let dv = dy[idx::GAS_VOLUME];
                (acc.gas_pressure_rate(v, p, dv), dv)
            }
            (Some(_), Some(_)) => {
                let dv = dy[idx::GAS_VOLUME];
                ((p + P_ATM) * (heat_rate - dv / v), dv)
            }
            (None, heat) => {
                let dp = if y[idx::P_A] > 1e-3 * acc.precharge {
                    dy[idx::P_A]
                } else {
                    0.0
                };
                let dv = match heat {
                    None => -v / (acc.polytropic_index * p) * dp,
                    Some(_) => v * (heat_rate - dp / (p + P_ATM)),
                };
                (dp, dv)
            }
        };
        (dp_a, dp_b, dp_gas, dv_gas)
    }

    /// Valve edges (eq. 1-3 with the laminar region): u >= 0 P->A, B->T; u < 0 A->T,
    /// P->B, at opening u and chamber pressures (p_a, p_b). Returns (q_v into A, q_b out
    /// of B, supply flow, tank flow, the power the edges dissipate).
    #[inline(always)]
    fn valve_edges(&self, u: f64, p_a: f64, p_b: f64) -> (f64, f64, f64, f64, f64) {
        let (p_s, p_t) = (self.supply_pressure, self.tank_pressure);
        let (k, pl) = (self.k_valve, self.p_lam_valve);
        let au = u.abs();
        if u >= 0.0 {
            let q_v = au * orifice(k, p_s - p_a, pl);
            let q_b = au * orifice(k, p_b - p_t, pl);
            (q_v, q_b, q_v, q_b, (p_s - p_a) * q_v + (p_b - p_t) * q_b)
        } else {
            let q_at = au * orifice(k, p_a - p_t, pl);
            let q_pb = au * orifice(k, p_s - p_b, pl);
            (
                -q_at,
                -q_pb,
                q_pb,
                q_at,
                (p_a - p_t) * q_at + (p_s - p_b) * q_pb,
            )
        }
    }

    /// The accumulator's inlet while it holds oil (eq. 9-12), at chamber pressure p_a
    /// and the gas's pressure, volume and temperature: (q_c, the gas compliance C_gas, the
    /// throttle's power, the heat exchange's thermal flow q_th). All 0 when empty or
    /// absent; with no throttle q_c is set from dp_a/dt afterwards.
    #[inline(always)]
    fn accumulator_inlet(
        &self,
        mode: AccumulatorMode,
        p_a: f64,
        p_gas: f64,
        gas_volume: f64,
        temp: f64,
    ) -> (f64, f64, f64, f64) {
        let (mut q_c, mut c_gas, mut inlet_power, mut q_th) = (0.0, 0.0, 0.0, 0.0);
        if let Some(acc) = self.accumulator {
            if mode == AccumulatorMode::Holding {
                match (self.throttle, self.gas_heat) {
                    (Some(kt), _) => {
                        let q_in = orifice(kt, p_a - p_gas, self.p_lam_throttle);
                        q_c = -q_in;
                        inlet_power = (p_a - p_gas) * q_in;
                    }
                    (None, None) => c_gas = gas_volume / (acc.polytropic_index * p_gas),
                    (None, Some(h)) => {
                        let held = h.held(p_gas, temp);
                        c_gas = held.compliance;
                        q_th = held.thermal_flow;
                    }
                }
            }
        }
        (q_c, c_gas, inlet_power, q_th)
    }

    /// The net oil flow into chamber A (C_A*dp_a/dt, the chamber node in the module
    /// notes): valve flow, the throttled gas flow or the heat exchange's thermal flow,
    /// leakage and the piston's displacement at velocity v.
    #[inline(always)]
    fn net_inflow_a(&self, q_v: f64, q_c: f64, q_th: f64, q_leak: f64, v: f64) -> f64 {
        let area_a = self.cylinder.area_a;
        if self.throttle.is_some() {
            q_v + q_c - q_leak - area_a * v
        } else if q_th != 0.0 {
            q_v + q_th - q_leak - area_a * v
        } else {
            q_v - q_leak - area_a * v
        }
    }

    /// The gas's heat flow to the shell and its temperature rate (0, 0 with the heat
    /// exchange off), in `mode` at gas pressure, volume, inflow q_c, temperature and
    /// chamber A's pressure rate.
    #[inline(always)]
    fn gas_heat_rates(
        &self,
        mode: AccumulatorMode,
        p_gas: f64,
        gas_volume: f64,
        q_c: f64,
        temp: f64,
        dp_a: f64,
    ) -> (f64, f64) {
        let (mut heat_flow, mut temperature_rate) = (0.0, 0.0);
        if let Some(h) = self.gas_heat {
            heat_flow = h.heat_flow(temp);
            temperature_rate = match (mode, self.throttle) {
                (AccumulatorMode::Holding, None) => h.held_temperature_rate(p_gas, temp, dp_a),
                (AccumulatorMode::Holding, Some(_)) => h.temperature_rate(gas_volume, q_c, temp),
                _ => h.temperature_rate(h.volume, 0.0, temp),
            };
        }
        (heat_flow, temperature_rate)
    }

    /// The load (eq. 13, 14) at extension x, velocity v and chamber pressures: (piston
    /// force, seal friction force and power, net push, acceleration).
    #[inline(always)]
    fn load_forces(&self, x: f64, v: f64, p_a: f64, p_b: f64) -> (f64, f64, f64, f64, f64) {
        let force = self.cylinder.force(p_a, p_b);
        let (seal_force, seal_power) = match self.seal {
            Some(f) => (f.force(v), f.power(v)),
            None => (0.0, 0.0),
        };
        let net_push = if self.seal.is_some() {
            self.load.net_push(force, v) - seal_force
        } else {
            self.load.net_push(force, v)
        };
        // At rest on the end stop the piston cannot be pulled back.
        let acceleration = if x <= 0.0 && v <= 0.0 && net_push < 0.0 {
            0.0
        } else {
            net_push / self.load.mass
        };
        (force, seal_force, seal_power, net_push, acceleration)
    }

    /// All algebraic quantities at state y in accumulator `mode`.
    #[inline(always)]
    pub fn outputs(&self, y: &State, mode: AccumulatorMode) -> Outputs {
        let (x, v) = (y[idx::X], y[idx::V]);
        let (p_s, p_t) = (self.supply_pressure, self.tank_pressure);
        let p_a = y[idx::P_A].max(0.0);
        let p_b = y[idx::P_B].max(0.0);
        let u = y[idx::SPOOL].clamp(-1.0, 1.0);
        let (q_v, q_b, q_supply, q_tank, valve_power) = self.valve_edges(u, p_a, p_b);
        let q_leak = self.leakage * (p_a - p_b);

        let (v_a, v_b) = self.chamber_volumes(x);
        let (air_a, air_b) = (self.oil.air_ratio_at(p_a), self.oil.air_ratio_at(p_b));
        let c_oil_a = v_a / self.oil.bulk_modulus_with_ratio(p_a, air_a);
        let c_oil_b = v_b / self.oil.bulk_modulus_with_ratio(p_b, air_b);
        let area_b = self.cylinder.area_b();

        // Accumulator: gas pressure, volume, throttled flow and gas compliance.
        let (p_gas, gas_volume) = self.gas_state(y, mode);
        let temp = y[idx::TEMPERATURE];
        let (mut q_c, c_gas, inlet_power, q_th) =
            self.accumulator_inlet(mode, p_a, p_gas, gas_volume, temp);

        // Node pressures: chamber A over its oil and the gas, then the gas's inflow
        // (eq. 10, 12) that the chamber's rate sets when there is no throttle.
        let net_a = self.net_inflow_a(q_v, q_c, q_th, q_leak, v);
        let (dp_a, cav_a) = cavitation_clipped(y[idx::P_A], net_a / (c_oil_a + c_gas));
        if self.throttle.is_none() && c_gas > 0.0 {
            q_c = if self.gas_heat.is_some() {
                -c_gas * dp_a + q_th
            } else {
                -c_gas * dp_a
            };
        }
        let (heat_flow, temperature_rate) =
            self.gas_heat_rates(mode, p_gas, gas_volume, q_c, temp, dp_a);
        let (dp_b, cav_b) = cavitation_clipped(y[idx::P_B], (q_leak + area_b * v - q_b) / c_oil_b);

        let (force, seal_force, seal_power, net_push, acceleration) =
            self.load_forces(x, v, p_a, p_b);
        Outputs {
            p_a,
            p_b,
            p_gas,
            gas_volume,
            opening: u,
            q_v,
            q_c,
            q_a: q_v + q_c,
            q_b,
            q_leak,
            force,
            net_push,
            acceleration,
            dp_a,
            dp_b,
            supply_power: p_s * q_supply,
            tank_power: p_t * q_tank,
            valve_power,
            friction_power: self.load.friction(v) * v,
            inlet_power,
            leakage_power: (p_a - p_b) * q_leak,
            compression_power: p_a * c_oil_a * dp_a + p_b * c_oil_b * dp_b,
            seal_force,
            seal_power,
            heat_flow,
            temperature_rate,
            thermal_flow: q_th,
            gas_compliance: c_gas,
            compliance_a: c_oil_a,
            compliance_b: c_oil_b,
            air_ratio_a: air_a,
            air_ratio_b: air_b,
            cavitating_a: cav_a,
            cavitating_b: cav_b,
            cavitating: cav_a || cav_b,
        }
    }

    /// dy/dt while the piston pushes the load.
    #[inline]
    pub fn derivative(&self, y: &State, mode: AccumulatorMode) -> State {
        self.derivative_from(y, &self.outputs(y, mode), mode)
    }

    /// dy/dt from the outputs `o` at y.
    #[inline]
    pub fn derivative_from(&self, y: &State, o: &Outputs, mode: AccumulatorMode) -> State {
        self.derivative_commanded(y, o, mode, self.command)
    }

    /// [`Self::derivative_from`] with the valve commanded to `command` (the spool's
    /// input) instead of `self.command`.
    #[inline]
    pub fn derivative_commanded(
        &self,
        y: &State,
        o: &Outputs,
        mode: AccumulatorMode,
        command: f64,
    ) -> State {
        let mut d = State::zeros();
        d[idx::X] = y[idx::V];
        d[idx::V] = o.acceleration;
        d[idx::P_A] = o.dp_a;
        d[idx::P_B] = o.dp_b;
        if let Some(s) = self.spool {
            d[idx::SPOOL] = y[idx::SPOOL_RATE];
            d[idx::SPOOL_RATE] = s.omega * s.omega * (command - y[idx::SPOOL])
                - 2.0 * s.zeta * s.omega * y[idx::SPOOL_RATE];
        }
        if self.throttle.is_some() && mode == AccumulatorMode::Holding {
            d[idx::GAS_VOLUME] = o.q_c;
        }
        d[idx::E_SUPPLY] = o.supply_power;
        d[idx::E_TANK] = o.tank_power;
        d[idx::E_VALVE] = o.valve_power;
        d[idx::E_FRICTION] = o.friction_power;
        d[idx::E_INLET] = o.inlet_power;
        d[idx::E_LEAKAGE] = o.leakage_power;
        d[idx::E_COMPRESSION] = o.compression_power;
        if self.gas_heat.is_some() {
            d[idx::TEMPERATURE] = o.temperature_rate;
            d[idx::E_HEAT] = o.heat_flow;
        }
        if self.seal.is_some() {
            d[idx::E_SEAL] = o.seal_power;
        }
        d
    }

    /// Jacobian columns to form by finite differences: none, every column is analytic
    /// ([`CompressibleActuator::analytic_columns`]).
    pub fn fd_states(&self) -> [bool; ND] {
        [false; ND]
    }

    /// Writes the whole Jacobian (the ND dynamic columns) at y (outputs `o`) into `j`.
    /// x enters through the chamber volumes only, v through the piston flows and friction:
    /// ```text
    ///   d(dp_a)/dx = -dp_a*(A_p/beta_a)/C_A        d(dp_b)/dx = dp_b*alpha*A_p/V_B
    ///   d(dp_a)/dv = -A_p/C_A                       d(dp_b)/dv = alpha*A_p/C_B
    ///   d(a)/dv = -(B + dF_f/dv)/m,  d(B*v^2)/dv = 2*B*v,  d(F_f*v)/dv,
    ///   compression power by the product rule; the held gas's dT/dt = g(p_a, T, dp_a/dt)
    ///   by the chain rule through dp_a/dt
    /// ```
    /// p_a, p_b, the spool opening and V_gas: [`CompressibleActuator::pressure_columns`],
    /// in the accumulator mode [`CompressibleActuator::mode_for`] y; where the mode is
    /// known (it differs from that only on the boundary p_a = P0, V_gas = V0 with the
    /// throttle) [`CompressibleActuator::jacobian_columns`] takes it.
    pub fn analytic_columns(&self, y: &State, o: &Outputs, j: &mut nalgebra::SMatrix<f64, N, ND>) {
        self.jacobian_columns(y, o, self.mode_for(y), j);
    }

    /// The whole Jacobian at y (outputs `o`) in accumulator `mode` (see
    /// [`CompressibleActuator::analytic_columns`]).
    pub fn jacobian_columns(
        &self,
        y: &State,
        o: &Outputs,
        mode: AccumulatorMode,
        j: &mut impl JacobianSink,
    ) {
        let (x, v) = (y[idx::X], y[idx::V]);
        let (v_a, v_b) = self.chamber_volumes(x);
        let a_a = self.cylinder.area_a;
        let a_b = self.cylinder.area_b();
        let (ca, cb) = (o.compliance_a, o.compliance_b);
        let c_a = ca + o.gas_compliance;
        let dca_dx = a_a * ca / v_a;
        let dcb_dx = -a_b * cb / v_b;
        let (ddpa_dx, ddpa_dv) = if o.cavitating_a {
            (0.0, 0.0)
        } else {
            (-o.dp_a * dca_dx / c_a, -a_a / c_a)
        };
        let (ddpb_dx, ddpb_dv) = if o.cavitating_b {
            (0.0, 0.0)
        } else {
            (-o.dp_b * dcb_dx / cb, a_b / cb)
        };
        // The held gas's dT/dt reads dp_a/dt: dg/d(dp_a/dt).
        let g_rate = self
            .held_rate_partials(y, o, mode)
            .map_or(0.0, |r| r.pressure_rate);
        let mut cx = State::zeros();
        cx[idx::P_A] = ddpa_dx;
        cx[idx::P_B] = ddpb_dx;
        cx[idx::TEMPERATURE] = g_rate * ddpa_dx;
        cx[idx::E_COMPRESSION] =
            o.p_a * (dca_dx * o.dp_a + ca * ddpa_dx) + o.p_b * (dcb_dx * o.dp_b + cb * ddpb_dx);
        j.set_column(idx::X, &cx);
        let mut cv = State::zeros();
        cv[idx::X] = 1.0;
        let stopped = x <= 0.0 && v <= 0.0 && o.net_push < 0.0;
        let b = self.load.viscous_friction;
        let (seal_slope, seal_power_slope) = match self.seal {
            Some(f) => (f.force_with_slope(v).1, f.power_with_slope(v).1),
            None => (0.0, 0.0),
        };
        cv[idx::V] = if stopped {
            0.0
        } else if self.seal.is_some() {
            -(b + seal_slope) / self.load.mass
        } else {
            -b / self.load.mass
        };
        cv[idx::P_A] = ddpa_dv;
        cv[idx::P_B] = ddpb_dv;
        cv[idx::TEMPERATURE] = g_rate * ddpa_dv;
        cv[idx::E_FRICTION] = 2.0 * b * v;
        cv[idx::E_SEAL] = seal_power_slope;
        cv[idx::E_COMPRESSION] = o.p_a * ca * ddpa_dv + o.p_b * cb * ddpb_dv;
        j.set_column(idx::V, &cv);
        if let Some(sp) = self.spool {
            // Only the spool equations read the spool rate (linear).
            j.set(idx::SPOOL, idx::SPOOL_RATE, 1.0);
            j.set(idx::SPOOL_RATE, idx::SPOOL_RATE, -2.0 * sp.zeta * sp.omega);
        }
        self.pressure_columns(y, o, mode, j);
    }

    /// The partials of the held gas's dT/dt (heat exchange, no throttle, holding), else None.
    #[inline]
    fn held_rate_partials(
        &self,
        y: &State,
        o: &Outputs,
        mode: AccumulatorMode,
    ) -> Option<super::gas_heat::HeldRatePartials> {
        match (self.gas_heat, self.throttle, mode) {
            (Some(h), None, AccumulatorMode::Holding) => {
                Some(h.held_temperature_rate_partials(o.p_gas, y[idx::TEMPERATURE], o.dp_a))
            }
            _ => None,
        }
    }

    /// Writes the Jacobian columns of p_a, p_b and (when they are states) the spool
    /// opening u and V_gas at y (outputs `o`) into `j`. The partials below are with
    /// respect to the clipped p_a = max(y_pa, 0), p_b and u = clamp(y_u, -1, 1); each
    /// column is then scaled by its clip's slope (1 inside, 0 outside).
    /// ```text
    ///   valve, u >= 0: q_v = u*Q(p_s - p_a),  q_b = u*Q(p_b - p_t)
    ///          u < 0:  q_v = u*Q(p_a - p_t),  q_b = u*Q(p_s - p_b)    (Q: orifice law)
    ///   dC/dp = -C*beta'/beta            (oil, C = V/beta_eff(p))
    ///   dC_gas/dp_a = -C_gas*(1 + n)/(n*p_a)     (no throttle: C_gas = V_gas/(n*p_a))
    ///   throttle: q_c = -Q_t(p_a - P_gas),  dP_gas/dV_gas = -n*P_gas/V_gas
    ///   dp_a/dt = net_A/C_tot:  d(dp_a/dt)/dz = (d(net_A)/dz - dp_a/dt*dC_tot/dz)/C_tot
    ///   dp_b/dt = (q_l + alpha*A_p*v - q_b)/C_B, likewise; 0 rows while cavitating
    ///   a = (p_a*A_p - p_b*alpha*A_p - B*v)/m,  P_comp = sum p*C*dp/dt (product rule)
    /// ```
    pub fn pressure_columns(
        &self,
        y: &State,
        o: &Outputs,
        mode: AccumulatorMode,
        j: &mut impl JacobianSink,
    ) {
        let (p_s, p_t) = (self.supply_pressure, self.tank_pressure);
        let (p_a, p_b, u) = (o.p_a, o.p_b, o.opening);
        let (k, pl) = (self.k_valve, self.p_lam_valve);
        let au = u.abs();

        // Valve flows q_v(p_a, u), q_b(p_b, u) and the supply, tank, valve power partials
        // (_a: d/dp_a, _b: d/dp_b, _u: d/du).
        let (dqv_a, dqv_u, dqb_b, dqb_u);
        let (supply_a, supply_b, supply_u, tank_a, tank_b, tank_u);
        let (valve_a, valve_b, valve_u);
        if u >= 0.0 {
            // supply = p_s*q_v, tank = p_t*q_b, valve = (p_s - p_a)*q_v + (p_b - p_t)*q_b
            let (qa, sa) = orifice_with_slope(k, p_s - p_a, pl);
            let (qb, sb) = orifice_with_slope(k, p_b - p_t, pl);
            (dqv_a, dqv_u, dqb_b, dqb_u) = (-au * sa, qa, au * sb, qb);
            (supply_a, supply_b, supply_u) = (p_s * dqv_a, 0.0, p_s * dqv_u);
            (tank_a, tank_b, tank_u) = (0.0, p_t * dqb_b, p_t * dqb_u);
            valve_a = -o.q_v + (p_s - p_a) * dqv_a;
            valve_b = o.q_b + (p_b - p_t) * dqb_b;
            valve_u = (p_s - p_a) * dqv_u + (p_b - p_t) * dqb_u;
        } else {
            // supply = -p_s*q_b, tank = -p_t*q_v, valve = -(p_a - p_t)*q_v - (p_s - p_b)*q_b
            let (qa, sa) = orifice_with_slope(k, p_a - p_t, pl);
            let (qb, sb) = orifice_with_slope(k, p_s - p_b, pl);
            (dqv_a, dqv_u, dqb_b, dqb_u) = (-au * sa, qa, au * sb, qb);
            (supply_a, supply_b, supply_u) = (0.0, -p_s * dqb_b, -p_s * dqb_u);
            (tank_a, tank_b, tank_u) = (-p_t * dqv_a, 0.0, -p_t * dqv_u);
            valve_a = -o.q_v - (p_a - p_t) * dqv_a;
            valve_b = o.q_b - (p_s - p_b) * dqb_b;
            valve_u = -(p_a - p_t) * dqv_u - (p_s - p_b) * dqb_u;
        }
        // Leakage q_l = c_l*(p_a - p_b), its power c_l*(p_a - p_b)^2.
        let c_l = self.leakage;

        // Oil compliances C = V/beta_eff(p).
        let (ca, cb) = (o.compliance_a, o.compliance_b);
        let dca_a = if self.oil.air_ratio == 0.0 {
            0.0
        } else {
            let (beta, slope) = self.oil.bulk_modulus_with_slope_from(p_a, o.air_ratio_a);
            -ca * slope / beta
        };
        let dcb_b = if self.oil.air_ratio == 0.0 {
            0.0
        } else {
            let (beta, slope) = self.oil.bulk_modulus_with_slope_from(p_b, o.air_ratio_b);
            -cb * slope / beta
        };

        // Accumulator: gas compliance (no throttle) or throttled flow q_c(p_a, V_gas).
        // With heat exchange (_t: d/dT): the held gas's C_gas(p_a, T) and q_th(p_a, T), or
        // the throttle's P_gas(V_gas, T).
        let (mut dcg_a, mut dqc_a, mut dqc_g, mut inlet_a, mut inlet_g) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut dqth_a, mut dcg_t, mut dqth_t, mut dqc_t, mut inlet_t) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let throttled = self.throttle.is_some() && mode == AccumulatorMode::Holding;
        let temp = y[idx::TEMPERATURE];
        if let Some(acc) = self.accumulator {
            match self.throttle {
                Some(kt) if throttled => {
                    // inlet = dp*Q_t(dp), dp = p_a - P_gas
                    let dp = p_a - o.p_gas;
                    let (q_in, s_t) = orifice_with_slope(kt, dp, self.p_lam_throttle);
                    let (dpg_g, dpg_t) = match self.gas_heat {
                        Some(h) => {
                            let (_, d_t, d_v) = h.pressure_with_partials(o.gas_volume, temp);
                            (d_v, d_t)
                        }
                        None => (-acc.polytropic_index * o.p_gas / o.gas_volume, 0.0),
                    };
                    (dqc_a, dqc_g, dqc_t) = (-s_t, s_t * dpg_g, s_t * dpg_t);
                    let di = q_in + dp * s_t;
                    (inlet_a, inlet_g, inlet_t) = (di, -di * dpg_g, -di * dpg_t);
                }
                None if o.gas_compliance > 0.0 => {
                    let unclipped = p_a > 1e-3 * acc.precharge;
                    match self.gas_heat {
                        Some(h) => {
                            let held = h.held(o.p_gas, temp);
                            if unclipped {
                                (dcg_a, dqth_a) = (held.compliance_dp, held.thermal_flow_dp);
                            }
                            (dcg_t, dqth_t) = (held.compliance_dt, held.thermal_flow_dt);
                        }
                        None if unclipped => {
                            dcg_a = -o.gas_compliance * (1.0 + acc.polytropic_index)
                                / (acc.polytropic_index * p_a);
                        }
                        None => {}
                    }
                }
                _ => {}
            }
        }

        // Chamber A: dp_a/dt = net_A/C_tot.
        let c_tot = ca + o.gas_compliance;
        let (ddpa_a, ddpa_b, ddpa_u, ddpa_g, ddpa_t) = if o.cavitating_a {
            (0.0, 0.0, 0.0, 0.0, 0.0)
        } else {
            (
                (dqv_a + dqc_a + dqth_a - c_l - o.dp_a * (dca_a + dcg_a)) / c_tot,
                c_l / c_tot,
                dqv_u / c_tot,
                dqc_g / c_tot,
                (dqc_t + dqth_t - o.dp_a * dcg_t) / c_tot,
            )
        };
        // dT/dt: held gas g(p_a, T, dp_a/dt); throttled f(V_gas, q_c, T); empty
        // (T_w - T)/tau. Rows of the p_a, p_b, u, V_gas and T columns (_a, _b, _u, _g, _t).
        let (mut dtr_a, mut dtr_b, mut dtr_u, mut dtr_g, mut dtr_t) = (0.0, 0.0, 0.0, 0.0, 0.0);
        if let Some(h) = self.gas_heat {
            if let Some(r) = self.held_rate_partials(y, o, mode) {
                let gp = if p_a > 1e-3 * h.precharge {
                    r.pressure
                } else {
                    0.0
                };
                dtr_a = gp + r.pressure_rate * ddpa_a;
                dtr_b = r.pressure_rate * ddpa_b;
                dtr_u = r.pressure_rate * ddpa_u;
                dtr_t = r.temperature + r.pressure_rate * ddpa_t;
            } else if throttled {
                let f = h.temperature_rate_partials(o.gas_volume, o.q_c, temp);
                dtr_a = f.volume_rate * dqc_a;
                dtr_g = f.volume + f.volume_rate * dqc_g;
                dtr_t = f.temperature + f.volume_rate * dqc_t;
            } else {
                dtr_t = h.temperature_rate_partials(h.volume, 0.0, temp).temperature;
            }
        }
        // Chamber B: dp_b/dt = (q_l + alpha*A_p*v - q_b)/C_B.
        let (ddpb_a, ddpb_b, ddpb_u) = if o.cavitating_b {
            (0.0, 0.0, 0.0)
        } else {
            (c_l / cb, (-c_l - dqb_b - o.dp_b * dcb_b) / cb, -dqb_u / cb)
        };
        let stopped = y[idx::X] <= 0.0 && y[idx::V] <= 0.0 && o.net_push < 0.0;
        let (acc_a, acc_b) = if stopped {
            (0.0, 0.0)
        } else {
            let m = self.load.mass;
            (self.cylinder.area_a / m, -self.cylinder.area_b() / m)
        };
        // P_comp = p_a*C_A*dp_a/dt + p_b*C_B*dp_b/dt
        let (ea, eb) = (p_a * ca, p_b * cb);
        let comp_a = (ca + p_a * dca_a) * o.dp_a + ea * ddpa_a + eb * ddpb_a;
        let comp_b = ea * ddpa_b + (cb + p_b * dcb_b) * o.dp_b + eb * ddpb_b;

        // Clip slopes: p = max(y_p, 0), u = clamp(y_u, -1, 1).
        let sa = if y[idx::P_A] >= 0.0 { 1.0 } else { 0.0 };
        let sb = if y[idx::P_B] >= 0.0 { 1.0 } else { 0.0 };

        let mut c = State::zeros();
        c[idx::V] = sa * acc_a;
        c[idx::P_A] = sa * ddpa_a;
        c[idx::P_B] = sa * ddpb_a;
        if throttled {
            c[idx::GAS_VOLUME] = sa * dqc_a;
        }
        c[idx::TEMPERATURE] = sa * dtr_a;
        c[idx::E_SUPPLY] = sa * supply_a;
        c[idx::E_TANK] = sa * tank_a;
        c[idx::E_VALVE] = sa * valve_a;
        c[idx::E_INLET] = sa * inlet_a;
        c[idx::E_LEAKAGE] = sa * 2.0 * o.q_leak;
        c[idx::E_COMPRESSION] = sa * comp_a;
        j.set_column(idx::P_A, &c);

        let mut c = State::zeros();
        c[idx::V] = sb * acc_b;
        c[idx::P_A] = sb * ddpa_b;
        c[idx::P_B] = sb * ddpb_b;
        c[idx::TEMPERATURE] = sb * dtr_b;
        c[idx::E_SUPPLY] = sb * supply_b;
        c[idx::E_TANK] = sb * tank_b;
        c[idx::E_VALVE] = sb * valve_b;
        c[idx::E_LEAKAGE] = -sb * 2.0 * o.q_leak;
        c[idx::E_COMPRESSION] = sb * comp_b;
        j.set_column(idx::P_B, &c);

        {
            // The opening's column. Without spool dynamics u is a constant state (its row
            // is 0), but a caller that makes the command a function of the state (the
            // leg's position loop) needs d f/du for the chain rule.
            let yu = y[idx::SPOOL];
            let su = if (-1.0..1.0).contains(&yu) { 1.0 } else { 0.0 };
            let mut c = State::zeros();
            c[idx::P_A] = su * ddpa_u;
            c[idx::P_B] = su * ddpb_u;
            c[idx::TEMPERATURE] = su * dtr_u;
            // u'' = w_n^2*(u_cmd - u) - 2*zeta*w_n*u' reads the unclamped state.
            if let Some(sp) = self.spool {
                c[idx::SPOOL_RATE] = -sp.omega * sp.omega;
            }
            c[idx::E_SUPPLY] = su * supply_u;
            c[idx::E_TANK] = su * tank_u;
            c[idx::E_VALVE] = su * valve_u;
            c[idx::E_COMPRESSION] = su * (ea * ddpa_u + eb * ddpb_u);
            j.set_column(idx::SPOOL, &c);
        }
        if throttled {
            let mut c = State::zeros();
            c[idx::P_A] = ddpa_g;
            c[idx::GAS_VOLUME] = dqc_g;
            c[idx::TEMPERATURE] = dtr_g;
            c[idx::E_INLET] = inlet_g;
            c[idx::E_COMPRESSION] = ea * ddpa_g;
            j.set_column(idx::GAS_VOLUME, &c);
        } else if self.throttle.is_some() {
            j.set_column(idx::GAS_VOLUME, &State::zeros());
        }
        // The gas temperature's column (zero without heat exchange: an inert state).
        let mut c = State::zeros();
        if let Some(h) = self.gas_heat {
            c[idx::P_A] = ddpa_t;
            if throttled {
                c[idx::GAS_VOLUME] = dqc_t;
            }
            c[idx::TEMPERATURE] = dtr_t;
            c[idx::E_INLET] = inlet_t;
            c[idx::E_COMPRESSION] = ea * ddpa_t;
            c[idx::E_HEAT] = h.heat_flow_slope();
        }
        j.set_column(idx::TEMPERATURE, &c);
    }

    /// Gas energy relative to precharge (J) in `mode`.
    /// With heat exchange [`GasHeat::stored_energy`] (also while empty, where the gas
    /// cools at V0), so that gas + the heat integral is the oil's work on the gas.
    pub fn gas_energy(&self, y: &State, mode: AccumulatorMode) -> f64 {
        match (self.accumulator, self.gas_heat, mode) {
            (Some(_), Some(h), AccumulatorMode::Holding) => {
                h.stored_energy(self.outputs(y, mode).gas_volume, y[idx::TEMPERATURE])
            }
            (Some(_), Some(h), AccumulatorMode::Empty) => {
                h.stored_energy(h.volume, y[idx::TEMPERATURE])
            }
            (Some(a), None, AccumulatorMode::Holding) => {
                a.stored_energy(self.outputs(y, mode).gas_volume)
            }
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, rel_err, within};
    use crate::sim::peaks::fd_error;

    #[test]
    fn air_lowers_the_bulk_modulus_most_at_low_pressure() {
        let pure = Oil {
            bulk_modulus: 1.4e9,
            air_ratio: 0.0,
            air_index: 1.4,
        };
        assert_eq!(pure.bulk_modulus_at(1e7), 1.4e9);
        let airy = Oil {
            air_ratio: 0.005 / 0.995,
            ..pure
        };
        let (b0, b100) = (airy.bulk_modulus_at(0.0), airy.bulk_modulus_at(100e5));
        assert!(b0 < 0.1 * 1.4e9, "{b0}");
        assert!(b100 > 0.8 * 1.4e9 && b100 < 1.4e9, "{b100}");
        // The law is -V*dp/dV of oil + polytropic air: check by finite differences.
        let vol = |p: f64| {
            let v_air = 0.005 / 0.995 * (P_ATM / (p + P_ATM)).powf(1.0 / 1.4);
            let v_liq = (-p / 1.4e9).exp();
            v_air + v_liq
        };
        let p = 20e5;
        let dp = 1.0;
        let beta_fd = -vol(p) * 2.0 * dp / (vol(p + dp) - vol(p - dp));
        close(
            "air-laden bulk modulus at 20 bar against -V*dp/dV",
            airy.bulk_modulus_at(p),
            beta_fd,
            5e-3,
        );
    }

    /// The analytic x, v and spool-rate columns agree with central differences.
    #[test]
    fn analytic_columns_match_finite_differences() {
        let mut p = ActuatorParams {
            fidelity: crate::params::fidelity::FidelityParams::compressible(),
            ..ActuatorParams::default()
        };
        p.fidelity.compressibility.air_fraction = 0.005;
        p.fidelity.spool.enabled = true;
        let mut worst: f64 = 0.0;
        for throttle in [false, true] {
            p.fidelity.accumulator_throttle.enabled = throttle;
            let sys = CompressibleActuator::new(&p, 1.0);
            let mut y = sys.initial_state();
            y[idx::X] = 0.03;
            y[idx::V] = 0.8;
            y[idx::P_A] = 120e5;
            y[idx::P_B] = 40e5;
            y[idx::SPOOL] = 0.9;
            y[idx::SPOOL_RATE] = 50.0;
            y[idx::GAS_VOLUME] = 30e-6;
            for mode in [AccumulatorMode::Holding, AccumulatorMode::Empty] {
                let mut j = nalgebra::SMatrix::<f64, N, ND>::zeros();
                sys.analytic_columns(&y, &sys.outputs(&y, mode), &mut j);
                for (c, h) in [(idx::X, 1e-7), (idx::V, 1e-6), (idx::SPOOL_RATE, 1e-3)] {
                    let (mut yp, mut ym) = (y, y);
                    yp[c] += h;
                    ym[c] -= h;
                    let fd = (sys.derivative(&yp, mode) - sys.derivative(&ym, mode)) / (2.0 * h);
                    let f0 = sys.derivative(&y, mode);
                    for r in 0..N {
                        // Round-off of the central difference: ~eps*|f|/h.
                        let noise = 1e3 * f64::EPSILON * f0[r].abs() / h;
                        worst = worst.max(fd_error(fd[r], j[(r, c)], noise));
                    }
                }
            }
        }
        // Every entry within its round-off (measured: none beyond it).
        within(
            "x, v, u' columns against central differences (relative)",
            worst,
            2e-15,
        );
    }

    /// Every analytic Jacobian column (x, v, p_a, p_b, spool opening and rate, V_gas, T)
    /// agrees with central differences: both accumulator modes, throttle, spool, air,
    /// leakage, gas heat exchange and seal friction on and off, u > 0 and u < 0, a laminar
    /// valve edge, a cavitating chamber, an overshooting spool (clamped u) and a piston
    /// inside the seal's smoothing and Stribeck zone.
    #[test]
    fn all_columns_match_central_differences() {
        // (x, v, p_a, p_b, u, u', V_gas, T)
        let states = [
            [0.03, 0.8, 120e5, 40e5, 0.9, 50.0, 30e-6, 330.0],
            [0.02, -0.3, 60e5, 150e5, -0.4, -20.0, 35e-6, 280.0],
            // Laminar edges: p_s - p_a and p_b - p_t within p_lam; throttle drop too.
            [0.01, 0.2, 210e5 - 4e3, 3e3, 0.2, 5.0, 39.9e-6, 293.15],
            // Throttle near its laminar region: P_gas(V_gas) ~ p_a.
            [0.04, 0.5, 100e5, 20e5, 0.5, 0.0, 37.775e-6, 300.0],
            // Chamber A cavitating (A -> T with the piston moving out).
            [0.02, 0.5, -100.0, 50e5, -0.5, 0.0, 38e-6, 310.0],
            // Spool overshoot: u clamped at 1.
            [0.03, 0.6, 150e5, 30e5, 1.2, -40.0, 25e-6, 360.0],
            // Slow piston: inside the seal's tanh and Stribeck zone.
            [0.03, 2e-3, 130e5, 30e5, 0.7, 10.0, 28e-6, 340.0],
        ];
        let steps = [1e-7, 1e-6, 10.0, 10.0, 1e-6, 1e-3, 1e-11, 1e-4];
        let mut worst: f64 = 0.0;
        for (air, heat, seal) in [
            (0.0, false, false),
            (0.005, false, false),
            (0.0, true, false),
            (0.0, false, true),
            (0.005, true, true),
        ] {
            for throttle in [false, true] {
                for spool in [false, true] {
                    for leak in [false, true] {
                        let mut p = ActuatorParams {
                            fidelity: crate::params::fidelity::FidelityParams::compressible(),
                            ..ActuatorParams::default()
                        };
                        p.fidelity.compressibility.air_fraction = air;
                        p.fidelity.accumulator_throttle.enabled = throttle;
                        p.fidelity.spool.enabled = spool;
                        p.fidelity.leakage.enabled = leak;
                        if heat {
                            p.accumulator.thermal_time_constant = 1.5;
                        }
                        if seal {
                            p.cylinder.coulomb_friction = 150.0;
                            p.cylinder.stribeck_friction = 100.0;
                            p.cylinder.stribeck_velocity = 0.01;
                            p.cylinder.friction_smoothing_velocity = 1e-3;
                        }
                        for st in &states {
                            let cmd = if spool { 1.0 } else { st[4] };
                            let sys = CompressibleActuator::new(&p, cmd);
                            let mut y = sys.initial_state();
                            for (c, v) in st.iter().enumerate() {
                                if c == idx::SPOOL && !spool {
                                    // Without spool dynamics u is fixed at u_cmd.
                                    continue;
                                }
                                y[c] = *v;
                            }
                            for mode in [AccumulatorMode::Holding, AccumulatorMode::Empty] {
                                let mut j = nalgebra::SMatrix::<f64, N, ND>::zeros();
                                sys.jacobian_columns(&y, &sys.outputs(&y, mode), mode, &mut j);
                                let f0 = sys.derivative(&y, mode);
                                for (c, &h) in steps.iter().enumerate() {
                                    // Columns of states that are constants here are zero
                                    // (but the opening's, which the leg's loop needs).
                                    let live = match c {
                                        idx::SPOOL_RATE => spool,
                                        idx::GAS_VOLUME => throttle,
                                        idx::TEMPERATURE => heat,
                                        _ => true,
                                    };
                                    let (mut yp, mut ym) = (y, y);
                                    yp[c] += h;
                                    ym[c] -= h;
                                    let fd = if live {
                                        (sys.derivative(&yp, mode) - sys.derivative(&ym, mode))
                                            / (2.0 * h)
                                    } else {
                                        State::zeros()
                                    };
                                    for r in 0..N {
                                        // Round-off of the central difference: ~eps*|f|/h.
                                        let noise = 1e3 * f64::EPSILON * f0[r].abs() / h;
                                        worst = worst.max(fd_error(fd[r], j[(r, c)], noise));
                                    }
                                }
                                // Without a known mode the columns follow mode_for(y).
                                let m = sys.mode_for(&y);
                                let (mut ja, mut jm) = (j, j);
                                sys.analytic_columns(&y, &sys.outputs(&y, m), &mut ja);
                                sys.jacobian_columns(&y, &sys.outputs(&y, m), m, &mut jm);
                                assert_eq!(ja, jm);
                            }
                        }
                    }
                }
            }
        }
        // Beyond the round-off: measured 6.4e-7 at most.
        within(
            "every column against central differences (relative)",
            worst,
            6e-6,
        );
        let p = ActuatorParams {
            fidelity: crate::params::fidelity::FidelityParams::compressible(),
            ..ActuatorParams::default()
        };
        assert_eq!(CompressibleActuator::new(&p, 1.0).fd_states(), [false; ND]);
        // Off, the temperature and the seal and heat integrals are inert.
        let sys = CompressibleActuator::new(&p, 1.0);
        let mut y = sys.initial_state();
        y[idx::V] = 0.5;
        y[idx::P_A] = 120e5;
        for mode in [AccumulatorMode::Holding, AccumulatorMode::Empty] {
            let d = sys.derivative(&y, mode);
            let mut j = nalgebra::SMatrix::<f64, N, ND>::zeros();
            sys.jacobian_columns(&y, &sys.outputs(&y, mode), mode, &mut j);
            for i in [idx::TEMPERATURE, idx::E_SEAL, idx::E_HEAT] {
                assert_eq!(d[i], 0.0);
                assert!(j.row(i).iter().all(|&x| x == 0.0));
            }
            assert!(j.column(idx::TEMPERATURE).iter().all(|&x| x == 0.0));
        }
        assert_eq!(y[idx::TEMPERATURE], 0.0);
    }

    #[test]
    fn bulk_modulus_slope_matches_central_differences() {
        let oil = Oil {
            bulk_modulus: 1.4e9,
            air_ratio: 0.005 / 0.995,
            air_index: 1.4,
        };
        let mut worst: f64 = 0.0;
        for p in [0.0, 1e5, 20e5, 200e5] {
            let (beta, slope) = oil.bulk_modulus_with_slope(p);
            assert_eq!(beta, oil.bulk_modulus_at(p));
            let h = 1.0;
            let fd = (oil.bulk_modulus_at(p + h) - oil.bulk_modulus_at(p - h)) / (2.0 * h);
            worst = worst.max(rel_err(slope, fd));
        }
        // Measured 3.0e-8.
        within(
            "d beta/dp against central differences (relative)",
            worst,
            3e-7,
        );
    }

    #[test]
    fn orifice_is_turbulent_far_from_zero_and_smooth_at_zero() {
        let k = 5e-4 / 210e5f64.sqrt();
        let pl = LAMINAR_PRESSURE;
        let q = orifice(k, 210e5, pl);
        close(
            "orifice flow at 210 bar against the turbulent law",
            q,
            5e-4,
            1e-6,
        );
        assert_eq!(orifice(k, 0.0, pl), 0.0);
        let slope = (orifice(k, 1.0, pl) - orifice(k, -1.0, pl)) / 2.0;
        // Measured 5.7e-8 and 2.5e-9 (the laminar region's share at 210 bar; the central
        // difference over +-1 Pa).
        close(
            "orifice slope at 0 against k/sqrt(p_lam)",
            slope,
            k / pl.sqrt(),
            3e-8,
        );
    }
}
