//! Settings of the effects beyond the paper's equations (co-simulation grade): oil
//! compressibility with entrained air, chamber and line dead volumes, servo-valve spool
//! dynamics, accumulator inlet throttling and internal leakage. SI units.
//!
//! `FidelityParams::default()` switches every effect off, and then
//! [`crate::scenario::jump::simulate`] runs the paper-fidelity model exactly as without this
//! module. Each effect's physical values are the defaults used once it is switched on.
//! The model is in [`crate::model::compressible_actuator`].

use serde::{Deserialize, Serialize};

/// Oil compressibility (needed by every other effect: with incompressible oil they turn
/// the chamber pressures into implicit algebraic equations).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CompressibilityParams {
    pub enabled: bool,
    /// beta_l: bulk modulus of the air-free oil (Pa).
    pub bulk_modulus: f64,
    /// X0: volume fraction of entrained air in the mixture at atmospheric pressure (-).
    /// 0 = pure oil with a constant bulk modulus.
    pub air_fraction: f64,
    /// n_air: polytropic index of the entrained air (1.0 isothermal .. 1.4 adiabatic).
    pub air_polytropic_index: f64,
}

impl Default for CompressibilityParams {
    fn default() -> Self {
        CompressibilityParams {
            enabled: false,
            bulk_modulus: 1.4e9,
            air_fraction: 0.0,
            air_polytropic_index: 1.4,
        }
    }
}

/// Second-order servo-valve spool: u'' = w^2*(u_cmd - u) - 2*zeta*w*u'.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SpoolParams {
    pub enabled: bool,
    /// f_n: natural frequency (Hz); w = 2*pi*f_n.
    pub natural_frequency: f64,
    /// zeta: damping ratio (-).
    pub damping_ratio: f64,
}

impl Default for SpoolParams {
    fn default() -> Self {
        SpoolParams {
            enabled: false,
            natural_frequency: 150.0,
            damping_ratio: 0.7,
        }
    }
}

/// Turbulent orifice at the accumulator inlet, rated like the servo valve: it passes
/// `rated_flow` at `rated_pressure_drop`, q = q_r*sqrt(dp/dp_r).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ThrottleParams {
    pub enabled: bool,
    /// q_r (m^3/s)
    pub rated_flow: f64,
    /// dp_r (Pa)
    pub rated_pressure_drop: f64,
}

impl Default for ThrottleParams {
    fn default() -> Self {
        ThrottleParams {
            enabled: false,
            // 30 L/min at 5 bar: a short ~4 mm port.
            rated_flow: 5e-4,
            rated_pressure_drop: 5e5,
        }
    }
}

/// Laminar leakage across the piston, q_l = c_l*(p_a - p_b) from A to B.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LeakageParams {
    pub enabled: bool,
    /// c_l (m^3/(s*Pa))
    pub coefficient: f64,
}

impl Default for LeakageParams {
    fn default() -> Self {
        LeakageParams {
            enabled: false,
            // 0.06 L/min at 100 bar.
            coefficient: 1e-13,
        }
    }
}

/// Every effect beyond the paper. Default: all off (paper fidelity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FidelityParams {
    pub compressibility: CompressibilityParams,
    /// Oil volume of chamber A at x = 0, with the valve-to-cylinder passage (m^3).
    pub dead_volume_a: f64,
    /// Oil volume of chamber B at the stroke end, with its passage (m^3).
    pub dead_volume_b: f64,
    /// Oil in the line from chamber A to the accumulator (m^3); counts while the
    /// accumulator is connected.
    pub line_volume: f64,
    pub spool: SpoolParams,
    pub accumulator_throttle: ThrottleParams,
    pub leakage: LeakageParams,
}

impl Default for FidelityParams {
    fn default() -> Self {
        FidelityParams {
            compressibility: CompressibilityParams::default(),
            dead_volume_a: 2e-6,
            dead_volume_b: 2e-6,
            line_volume: 1e-6,
            spool: SpoolParams::default(),
            accumulator_throttle: ThrottleParams::default(),
            leakage: LeakageParams::default(),
        }
    }
}

impl FidelityParams {
    /// True when the compressible model runs instead of the paper's.
    pub fn any_enabled(&self) -> bool {
        self.compressibility.enabled
            || self.spool.enabled
            || self.accumulator_throttle.enabled
            || self.leakage.enabled
    }

    /// Compressibility on with the physical defaults (dead volumes as set).
    pub fn compressible() -> Self {
        let mut f = FidelityParams::default();
        f.compressibility.enabled = true;
        f
    }
}
