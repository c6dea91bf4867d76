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

/// Event times are located to this absolute tolerance (s).
pub const EVENT_TIME_TOL: f64 = 1e-12;

/// Why a simulation could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("invalid parameters: {0}")]
    InvalidParameters(String),
    #[error("invalid options: {0}")]
    InvalidOptions(String),
    #[error("the actuator cannot move the load: net push at rest is {0:.3} N")]
    NoMotion(f64),
    #[error("the load did not leave the piston within {0} s")]
    Timeout(f64),
    #[error("the integrator could not make progress at t = {t} s (step {h} s)")]
    StepFailure { t: f64, h: f64 },
}
