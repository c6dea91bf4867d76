//! What the simulator CLI writes, as library functions: CSV traces and grids ([`csv`]),
//! JSON objects ([`json`]), text reports ([`report`]), line charts and the paper's and
//! the hopping leg's figures ([`plot`], [`figures`]), a recorded bag's jumps as plot
//! series ([`bag_jumps`]) and the runs behind the CLI's commands ([`runs`]). Nothing here
//! prints: `hopper_sim` parses the arguments, calls these and prints or writes what they
//! return.

#[cfg(feature = "ros")]
pub mod bag_jumps;
pub mod csv;
pub mod figures;
pub mod json;
pub mod plot;
pub mod report;
pub mod runs;
