//! hopper_actuator: a hydraulic servo actuator with a miniature gas accumulator, after
//! "Work Amplification of the Hydraulic Servo Actuator with a Miniature Accumulator".
//!
//! The physics core (`params`, `model`, `numerics`, `sim`, `scenario`) is plain Rust: no
//! I/O, no clocks, no ROS. The simulator CLI and the ROS 2 node are adapters on top.

// The accuracy assertions the unit tests share with the integration tests.
#[cfg(test)]
#[path = "../tests/common/accuracy.rs"]
#[allow(dead_code)] // each test module uses part of it
mod accuracy;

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
