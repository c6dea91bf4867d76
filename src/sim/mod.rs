//! The simulation engine: one hybrid model trait ([`hybrid::HybridModel`]), one event-driven
//! driver over it ([`driver::Simulation`]: exact event location, dense-output sampling, peaks on
//! the interpolant, advance by any interval, snapshot and restore), and the models that
//! plug into it: the paper-fidelity leg ([`paper_leg`], DOP853) and the compressible leg
//! ([`compressible_leg`], RODAS3 with an analytic Jacobian).

pub mod compressible_leg;
pub mod driver;
pub mod hybrid;
pub mod leg;
pub mod options;
pub mod outcome;
pub mod paper_leg;
pub mod peaks;
pub mod pressure_check;

use crate::params::table::ParamError;
use crate::sim::options::OptionError;

/// Event times are located to this absolute tolerance (s).
pub const EVENT_TIME_TOL: f64 = 1e-12;

/// Why a simulation could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error("invalid parameters: {0}")]
    InvalidParameters(#[from] ParamError),
    #[error("invalid options: {0}")]
    InvalidOptions(#[from] OptionError),
    #[error("the actuator cannot move the load: net push at rest is {0:.3} N")]
    NoMotion(f64),
    #[error("the load did not leave the piston within {0} s")]
    Timeout(f64),
    #[error("the integrator could not make progress at t = {t} s (step {h} s)")]
    StepFailure { t: f64, h: f64 },
}

impl SimError {
    /// A request the scenario cannot run (a target, a stop time, a search), as
    /// [`SimError::InvalidOptions`].
    pub fn scenario(message: impl Into<String>) -> SimError {
        SimError::InvalidOptions(OptionError::Scenario(message.into()))
    }

    /// The reason alone, without the "invalid parameters:" or "invalid options:" that
    /// says which: the text of a refusal where the caller names it (the live run, the
    /// FMU), as the parameter services give it.
    pub fn detail(&self) -> String {
        match self {
            SimError::InvalidParameters(e) => e.to_string(),
            SimError::InvalidOptions(e) => e.to_string(),
            e => e.to_string(),
        }
    }
}
