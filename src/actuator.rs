//! The actuator behind the node, as a trait (openrr style): the node talks to
//! [`Actuator`], and [`SimulatedActuator`] implements it with the physics core. A real
//! hydraulic leg would implement the same trait over its hardware interface.

use crate::jump::{simulate_with_baseline, JumpReport, SimOptions};
use crate::params::ActuatorParams;

/// Jump modes of `JumpCommand.mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JumpMode {
    /// The paper's jump: valve fully open from t = 0 until the load leaves.
    MaxEffort,
    /// Reach takeoff velocity `target` (m/s).
    TargetVelocity,
    /// Reach apex height `target` (m), vertical leg.
    TargetHeight,
}

impl JumpMode {
    /// From the message's `uint8 mode`.
    pub fn from_code(code: u8) -> Result<Self, String> {
        match code {
            0 => Ok(JumpMode::MaxEffort),
            1 => Ok(JumpMode::TargetVelocity),
            2 => Ok(JumpMode::TargetHeight),
            c => Err(format!(
                "unknown mode {c} (MODE_MAX_EFFORT=0, MODE_TARGET_VELOCITY=1, MODE_TARGET_HEIGHT=2)"
            )),
        }
    }
}

/// A validated jump request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JumpRequest {
    pub mode: JumpMode,
    /// m/s or m, by mode.
    pub target: f64,
    /// Hop cycles (1 = a single jump).
    pub hops: u32,
    pub auto_precharge: bool,
    /// Trace sample rate (Hz).
    pub sample_rate: f64,
}

impl JumpRequest {
    /// Checks a command's fields; the reason comes back to the user as it is.
    pub fn new(
        mode: u8,
        target: f64,
        hops: u32,
        auto_precharge: bool,
        sample_rate: f64,
    ) -> Result<Self, String> {
        let mode = JumpMode::from_code(mode)?;
        if !target.is_finite() {
            return Err(format!("target must be a finite number, got {target}"));
        }
        match mode {
            JumpMode::MaxEffort => {}
            JumpMode::TargetVelocity | JumpMode::TargetHeight => {
                return Err(format!(
                    "mode {mode:?} is not available yet: only MODE_MAX_EFFORT (0) is implemented"
                ));
            }
        }
        if hops > 1 {
            return Err(format!(
                "hops = {hops}: continuous hopping needs the vertical leg, which is not available yet; use 0 or 1"
            ));
        }
        if auto_precharge {
            return Err(
                "auto_precharge is not available on jump commands yet; call ~/optimize_precharge with apply=true"
                    .into(),
            );
        }
        Ok(JumpRequest {
            mode,
            target,
            hops: hops.max(1),
            auto_precharge,
            sample_rate,
        })
    }
}

/// Something that can jump.
pub trait Actuator: Send + Sync {
    /// Runs one jump with `params` and returns its sampled trace and result.
    fn jump(&self, params: &ActuatorParams, request: &JumpRequest) -> Result<JumpReport, String>;
}

/// The physics core as an actuator.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimulatedActuator {
    pub options: SimOptions,
}

impl Actuator for SimulatedActuator {
    fn jump(&self, params: &ActuatorParams, request: &JumpRequest) -> Result<JumpReport, String> {
        let opts = SimOptions {
            sample_rate: Some(request.sample_rate),
            ..self.options
        };
        simulate_with_baseline(params, &opts).map_err(|e| e.to_string())
    }
}
