//! What the simulator CLI writes, as library functions: CSV traces and grids ([`csv`]),
//! JSON objects ([`json`]), text reports ([`report`]), figures ([`figures`]) and the runs
//! behind its commands ([`runs`]). Nothing here prints: `hopper_sim` parses the arguments,
//! calls these and prints what they return.

pub mod csv;
pub mod figures;
pub mod json;
pub mod report;
pub mod runs;
