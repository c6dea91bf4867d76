//! hopper_actuator: a hydraulic servo actuator with a miniature gas accumulator, after
//! "Work Amplification of the Hydraulic Servo Actuator with a Miniature Accumulator".
//!
//! The physics core (`params`, `model`, `integrator`, `jump`, `optimize`) is plain Rust:
//! no I/O, no clocks, no ROS. The simulator CLI and the ROS 2 node are adapters on top.

#[cfg(feature = "ros")]
pub mod interfaces;
pub mod model;
#[cfg(feature = "ros")]
pub mod node;
pub mod numerics;
pub mod output;
pub mod params;
pub mod record;
pub mod scenario;
pub mod sim;
pub mod units;
