//! Code shared by the integration tests: `mod common;` in a test file, then e.g.
//! `common::golden::value("paper.accumulator_40ml.takeoff_velocity")`.
// Each test crate uses only part of this.
#![allow(dead_code)]

pub mod accuracy;
#[cfg(feature = "ros")]
pub mod bag;
pub mod golden;
