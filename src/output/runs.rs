//! The runs behind `hopper_sim hop` and `hopper_sim jump --velocity/--auto-precharge`,
//! from settings to results. [`json`](super::json) and [`report`](super::report) format
//! what they return.

use crate::params::actuator::ActuatorParams;
use crate::params::table::Settings;
use crate::scenario::actuator::{Actuator, JumpRequest, SimulatedActuator};
use crate::scenario::hop::{check_target, simulate_hops};
use crate::scenario::optimize::{optimal_precharge_for_motion, OptimizeOptions};
use crate::sim::leg::Target;
use crate::sim::options::SimOptions;
use crate::sim::outcome::Run;

/// `hops` cycles of the leg of `s` toward `target`; with `auto_precharge` the precharge
/// for the motion is picked first (the accumulator must be enabled). `opts.sample_rate`
/// sets the trace. The run and the settings' actuator it ran with (with the picked
/// precharge under `auto_precharge`).
pub fn hops(
    s: &Settings,
    target: Target,
    hops: u32,
    auto_precharge: bool,
    opts: &SimOptions,
) -> Result<(ActuatorParams, Run), String> {
    // The precharge search and the reach check run untraced.
    let untraced = SimOptions {
        sample_rate: None,
        ..*opts
    };
    let mut params = s.actuator;
    if auto_precharge {
        if !params.accumulator.enabled {
            return Err("auto precharge needs accumulator.enabled = true".into());
        }
        let best = optimal_precharge_for_motion(
            &params,
            &s.leg,
            target,
            &untraced,
            &OptimizeOptions::default(),
        )
        .map_err(|e| format!("auto precharge: {e}"))?;
        params.accumulator.precharge_pressure = best.precharge;
    }
    check_target(&params, &s.leg, target, &untraced)?;
    let run = simulate_hops(&params, &s.leg, target, hops, opts).map_err(|e| e.to_string())?;
    Ok((params, run))
}

/// A single jump as a JumpCommand asks for it: to a takeoff velocity, or at full effort,
/// optionally with the precharge picked first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Takeoff velocity (m/s); `None`: full effort.
    pub velocity: Option<f64>,
    pub auto_precharge: bool,
    /// Trace sample rate (Hz); `None`: a sparse trace, as the node's path needs one.
    pub rate: Option<f64>,
}

impl Command {
    /// JumpCommand's (mode, target).
    pub fn mode_target(&self) -> (u8, f64) {
        match self.velocity {
            Some(v) => (1, v), // JumpCommand.MODE_TARGET_VELOCITY
            None => (0, 0.0),  // MODE_MAX_EFFORT
        }
    }
}

/// Trace rate when the caller wants none (Hz).
const SPARSE_RATE: f64 = 100.0;

/// One commanded jump through the same [`Actuator`] the node drives, so its numbers are
/// the node's JumpResult for that command: a run of at least one hop.
pub fn commanded_jump(s: &Settings, opts: &SimOptions, c: Command) -> Result<Run, String> {
    let (mode, target) = c.mode_target();
    let request = JumpRequest::new(
        mode,
        target,
        1,
        c.auto_precharge,
        c.rate.unwrap_or(SPARSE_RATE),
    )?;
    let run = SimulatedActuator { options: *opts }
        .jump(s, &request)
        .map_err(|e| e.to_string())?;
    if run.hops.is_empty() {
        return Err("the jump produced no result".into());
    }
    Ok(run)
}
