//! hopper_actuator as an FMI 3.0 co-simulation FMU, in two variants from one library:
//! the actuator with its load (`HopperActuator`) and the actuator as a force element
//! (`HopperActuatorForce`). Built into `target/fmu/` by `launch_scripts/build_fmu.sh`.
//!
//! - [`variables`]: value references, names, units and ranges (the parameter table's).
//! - [`instance`]: the FMI state machine around the engine, plain Rust.
//! - [`force`]: variant 2's hybrid model (held kinematics, integrated gas state).
//! - [`force_compressible`]: variant 2 on the compressible model (pressure states).
//! - [`abi`]: the exported `fmi3*` C functions.
//! - [`description`]: modelDescription.xml and the variable table of docs/fmu.md.

// The accuracy assertions of the tests (the main crate's tests/common/accuracy.rs).
#[cfg(test)]
#[path = "../../tests/common/accuracy.rs"]
#[allow(dead_code)] // each test module uses part of it
mod accuracy;

pub mod abi;
pub mod description;
pub mod force;
pub mod force_compressible;
pub mod instance;
pub mod variables;
