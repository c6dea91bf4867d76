//! hopper_actuator: a hydraulic servo actuator with a miniature gas accumulator, after
//! "Work Amplification of the Hydraulic Servo Actuator with a Miniature Accumulator".
//!
//! The physics core (`params`, `model`, `integrator`, `jump`, `optimize`) is plain Rust:
//! no I/O, no clocks, no ROS. The simulator CLI and the ROS 2 node are adapters on top.

pub mod actuator;
pub mod config;
pub mod fidelity;
pub mod golden;
pub mod hop;
mod hop_compressible;
pub mod integrator;
#[cfg(feature = "ros")]
pub mod interfaces;
pub mod io;
pub mod jump;
pub mod live;
pub mod model;
#[cfg(feature = "ros")]
pub mod node;
pub mod optimize;
pub mod params;
pub mod plot;
pub mod record;
pub mod search;
pub mod sim;
pub mod units;

pub use jump::{
    simulate, simulate_with_baseline, EndReason, Jump, JumpSummary, Sample, SimOptions,
};
pub use params::ActuatorParams;
