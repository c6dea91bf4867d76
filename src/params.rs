//! Plain parameter structs of the physical model (SI units), with the paper's Table II
//! as defaults. Optional serde so they can be written to JSON/YAML as they are.

use serde::{Deserialize, Serialize};

use crate::fidelity::FidelityParams;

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
    /// n: polytropic index of the gas (1.0 isothermal .. 1.4 adiabatic nitrogen).
    pub polytropic_index: f64,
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

    /// Checks that the model can be evaluated at all (finite, positive where it must be,
    /// rod narrower than piston, supply above tank). A precharge at or above supply is
    /// physically fine here (the accumulator then never takes oil); the stricter checks
    /// for user-facing settings live in [`crate::config`].
    pub fn check_physical(&self) -> Result<(), String> {
        let positive = [
            ("valve.rated_flow", self.valve.rated_flow),
            ("valve.rated_pressure_drop", self.valve.rated_pressure_drop),
            ("cylinder.piston_diameter", self.cylinder.piston_diameter),
            ("cylinder.stroke", self.cylinder.stroke),
            ("load.mass", self.load.mass),
            ("supply_pressure", self.supply_pressure),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a finite number > 0, got {v}"));
            }
        }
        let non_negative = [
            ("cylinder.rod_diameter", self.cylinder.rod_diameter),
            ("load.viscous_friction", self.load.viscous_friction),
            ("tank_pressure", self.tank_pressure),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        if self.cylinder.rod_diameter >= self.cylinder.piston_diameter {
            return Err(format!(
                "cylinder.rod_diameter ({} m) must be smaller than cylinder.piston_diameter ({} m)",
                self.cylinder.rod_diameter, self.cylinder.piston_diameter
            ));
        }
        if self.tank_pressure >= self.supply_pressure {
            return Err(format!(
                "tank_pressure ({} Pa) must be below supply_pressure ({} Pa)",
                self.tank_pressure, self.supply_pressure
            ));
        }
        if self.accumulator.enabled {
            let a = &self.accumulator;
            if !(a.volume.is_finite() && a.volume > 0.0) {
                return Err(format!(
                    "accumulator.volume must be a finite number > 0, got {}",
                    a.volume
                ));
            }
            if !(a.precharge_pressure.is_finite() && a.precharge_pressure > 0.0) {
                return Err(format!(
                    "accumulator.precharge_pressure must be a finite number > 0, got {}",
                    a.precharge_pressure
                ));
            }
            if !(a.polytropic_index.is_finite() && (1.0..=1.67).contains(&a.polytropic_index)) {
                return Err(format!(
                    "accumulator.polytropic_index must be in [1.0, 1.67], got {}",
                    a.polytropic_index
                ));
            }
        }
        self.fidelity.check()?;
        Ok(())
    }
}
