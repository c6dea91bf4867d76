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

    /// True when the settings need the compressible model (pressure states): any
    /// `fidelity` effect, the gas's heat exchange (a connected accumulator with
    /// `thermal_time_constant` > 0) or seal friction (`coulomb_friction` or
    /// `stribeck_friction` > 0). False for the defaults, the paper's model.
    pub fn needs_compressible_model(&self) -> bool {
        let a = &self.accumulator;
        let c = &self.cylinder;
        self.fidelity.any_enabled()
            || (a.enabled && a.thermal_time_constant > 0.0)
            || c.coulomb_friction > 0.0
            || c.stribeck_friction > 0.0
    }

    /// Checks that the model can be evaluated at all (finite, positive where it must be,
    /// rod narrower than piston, supply above tank). A precharge at or above supply is
    /// physically fine here (the accumulator then never takes oil); the stricter checks
    /// for user-facing settings live in [`crate::params::table`].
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
            if !(a.thermal_time_constant.is_finite() && a.thermal_time_constant >= 0.0) {
                return Err(format!(
                    "accumulator.thermal_time_constant must be a finite number >= 0, got {}",
                    a.thermal_time_constant
                ));
            }
            if !(a.gas_temperature.is_finite() && a.gas_temperature > 0.0) {
                return Err(format!(
                    "accumulator.gas_temperature must be a finite number > 0 K, got {}",
                    a.gas_temperature
                ));
            }
            if a.thermal_time_constant > 0.0 && a.polytropic_index <= 1.0 {
                return Err(format!(
                    "accumulator.polytropic_index must be above 1 while \
                     accumulator.thermal_time_constant > 0 ({} s): the heat exchange reads it as \
                     the gas's heat capacity ratio c_p/c_v (1.4 for nitrogen), got {}; for a \
                     nearly isothermal gas make the time constant short instead",
                    a.thermal_time_constant, a.polytropic_index
                ));
            }
        }
        let c = &self.cylinder;
        for (name, v) in [
            ("cylinder.coulomb_friction", c.coulomb_friction),
            ("cylinder.stribeck_friction", c.stribeck_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number >= 0 N, got {v}"));
            }
        }
        if c.coulomb_friction > 0.0 || c.stribeck_friction > 0.0 {
            for (name, v) in [
                ("cylinder.stribeck_velocity", c.stribeck_velocity),
                (
                    "cylinder.friction_smoothing_velocity",
                    c.friction_smoothing_velocity,
                ),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{name} must be a finite number > 0 m/s, got {v}"));
                }
            }
        }
        if c.stribeck_friction > 0.0 && c.friction_smoothing_velocity >= c.stribeck_velocity {
            return Err(format!(
                "cylinder.friction_smoothing_velocity ({} m/s) must be below \
                 cylinder.stribeck_velocity ({} m/s) while cylinder.stribeck_friction > 0: \
                 otherwise the Stribeck excess has decayed before the smoothed friction rises \
                 and the breakaway peak is lost (a tenth or less keeps 93 % of it)",
                c.friction_smoothing_velocity, c.stribeck_velocity
            ));
        }
        self.fidelity.check()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn which_settings_need_the_compressible_model() {
        let p = ActuatorParams::default();
        assert!(!p.needs_compressible_model());
        let mut f = p;
        f.fidelity.compressibility.enabled = true;
        assert!(f.needs_compressible_model());
        let mut t = p;
        t.accumulator.thermal_time_constant = 3.0;
        assert!(t.needs_compressible_model());
        // No gas, no heat exchange.
        assert!(!t.without_accumulator().needs_compressible_model());
        let seal: [fn(&mut ActuatorParams); 2] = [
            |p| p.cylinder.coulomb_friction = 50.0,
            |p| p.cylinder.stribeck_friction = 50.0,
        ];
        for set in seal {
            let mut s = p;
            set(&mut s);
            assert!(s.needs_compressible_model());
            assert!(s.check_physical().is_ok());
        }
        // The velocities alone switch nothing on.
        let mut v = p;
        v.cylinder.stribeck_velocity = 0.5;
        v.cylinder.friction_smoothing_velocity = 0.9;
        assert!(!v.needs_compressible_model());
        assert!(v.check_physical().is_ok());
    }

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
