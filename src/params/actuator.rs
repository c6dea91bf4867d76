//! Plain parameter structs of the physical model (SI units), with the paper's Table II
//! as defaults. Optional serde so they can be written to JSON/YAML as they are.

use serde::{Deserialize, Serialize};

use crate::params::fidelity::FidelityParams;

/// 4-way flow servo valve rated by its nominal flow at a nominal pressure drop (eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValveParams {
    /// q_n: flow through one fully open metering edge at `rated_pressure_drop` (m^3/s).
    pub rated_flow: f64,
    /// p_n: pressure drop across one metering edge at which `rated_flow` is rated (Pa).
    pub rated_pressure_drop: f64,
}

/// Double-acting single-rod cylinder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderParams {
    /// D: piston diameter (m).
    pub piston_diameter: f64,
    /// d: rod diameter (m), on the chamber-B side.
    pub rod_diameter: f64,
    /// Usable stroke (m).
    pub stroke: f64,
    /// F_c: Coulomb force of the seal friction (N); 0 with `stribeck_friction` 0 = no seal
    /// friction (the paper). See [`crate::model::seal_friction`].
    #[serde(default)]
    pub coulomb_friction: f64,
    /// F_st: Stribeck excess of the seal friction, the breakaway force above
    /// `coulomb_friction` (N): breakaway = F_c + F_st.
    #[serde(default)]
    pub stribeck_friction: f64,
    /// v_s: Stribeck velocity over which the excess decays, exp(-(v/v_s)^2) (m/s).
    #[serde(default = "default_stribeck_velocity")]
    pub stribeck_velocity: f64,
    /// v_eps: smoothing velocity of the friction's sign, tanh(v/v_eps) (m/s).
    #[serde(default = "default_friction_smoothing_velocity")]
    pub friction_smoothing_velocity: f64,
}

/// The load pushed by the piston.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoadParams {
    /// m: load mass (kg).
    pub mass: f64,
    /// B: viscous friction coefficient, f = B*v (N/(m/s)).
    pub viscous_friction: f64,
}

/// Gas-charged accumulator on chamber A (eq. 9-12).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AccumulatorParams {
    /// Whether the accumulator is connected at all.
    pub enabled: bool,
    /// V0: gas volume at precharge, i.e. the accumulator's size (m^3).
    pub volume: f64,
    /// P0: gas precharge pressure (Pa).
    pub precharge_pressure: f64,
    /// n: polytropic index of the gas (1.0 isothermal .. 1.4 adiabatic nitrogen). With a
    /// `thermal_time_constant` it is the gas's heat capacity ratio kappa = c_p/c_v (> 1).
    pub polytropic_index: f64,
    /// tau: thermal time constant of the gas-to-shell heat exchange (s); 0 = off, the gas
    /// follows P*V^n = const (eq. 9). See [`crate::model::gas_heat`].
    #[serde(default)]
    pub thermal_time_constant: f64,
    /// T0: gas temperature at precharge, and the shell's (K); read with a time constant only.
    #[serde(default = "default_gas_temperature")]
    pub gas_temperature: f64,
}

/// Every physical setting of the actuator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ActuatorParams {
    /// p_s: supply pressure at the valve's P port (Pa).
    pub supply_pressure: f64,
    /// p_t: return pressure at the valve's T port (Pa).
    pub tank_pressure: f64,
    pub valve: ValveParams,
    pub cylinder: CylinderParams,
    pub load: LoadParams,
    pub accumulator: AccumulatorParams,
    /// Effects beyond the paper's equations; all off by default (paper fidelity).
    #[serde(default)]
    pub fidelity: FidelityParams,
}

// Defaults of the fields that parameter files written before them lack.
fn default_stribeck_velocity() -> f64 {
    0.01
}

fn default_friction_smoothing_velocity() -> f64 {
    1e-3
}

fn default_gas_temperature() -> f64 {
    293.15
}

impl Default for ActuatorParams {
    /// The paper's Table II, with the 40 mL accumulator at its optimal 92.3 bar.
    fn default() -> Self {
        ActuatorParams {
            supply_pressure: 210e5,
            tank_pressure: 0.0,
            valve: ValveParams {
                rated_flow: 30e-3 / 60.0,
                rated_pressure_drop: 210e5,
            },
            cylinder: CylinderParams {
                piston_diameter: 0.025,
                rod_diameter: 0.016,
                stroke: 0.1,
                coulomb_friction: 0.0,
                stribeck_friction: 0.0,
                stribeck_velocity: default_stribeck_velocity(),
                friction_smoothing_velocity: default_friction_smoothing_velocity(),
            },
            load: LoadParams {
                mass: 200.0,
                viscous_friction: 1000.0,
            },
            accumulator: AccumulatorParams {
                enabled: true,
                volume: 40e-6,
                precharge_pressure: 92.3e5,
                polytropic_index: 1.4,
                thermal_time_constant: 0.0,
                gas_temperature: default_gas_temperature(),
            },
            fidelity: FidelityParams::default(),
        }
    }
}

impl ActuatorParams {
    /// The same settings with the accumulator disconnected.
    pub fn without_accumulator(&self) -> Self {
        let mut p = *self;
        p.accumulator.enabled = false;
        p
    }

    /// The same settings with the accumulator at `volume` (m^3) and `precharge` (Pa).
    pub fn with_accumulator(&self, volume: f64, precharge: f64) -> Self {
        let mut p = *self;
        p.accumulator.enabled = true;
        p.accumulator.volume = volume;
        p.accumulator.precharge_pressure = precharge;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_written_before_heat_and_seal_friction_read_as_off() {
        let mut json = serde_json::to_value(ActuatorParams::default()).unwrap();
        for (part, keys) in [
            (
                "accumulator",
                &["thermal_time_constant", "gas_temperature"][..],
            ),
            (
                "cylinder",
                &[
                    "coulomb_friction",
                    "stribeck_friction",
                    "stribeck_velocity",
                    "friction_smoothing_velocity",
                ][..],
            ),
        ] {
            let m = json[part].as_object_mut().unwrap();
            for k in keys {
                assert!(m.remove(*k).is_some(), "{k}");
            }
        }
        let old: ActuatorParams = serde_json::from_value(json).unwrap();
        assert_eq!(old, ActuatorParams::default());
    }
}
