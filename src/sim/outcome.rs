//! What a run produces, shared by every model: the trace sample, the energy audit, the
//! located switches, why a push ended and the accumulator the run had.

use serde::Serialize;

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
