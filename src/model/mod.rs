//! The actuator's components, each with its own equations (paper Section II; beyond it:
//! [`compressible`], [`gas_heat`], [`seal_friction`]), and [`system::Actuator`], which
//! composes them into one hybrid ODE.

pub mod accumulator;
pub mod compressible;
pub mod cylinder;
pub mod gas_heat;
pub mod load;
pub mod seal_friction;
pub mod system;
pub mod valve;

pub use accumulator::Accumulator;
pub use cylinder::Cylinder;
pub use gas_heat::GasHeat;
pub use load::Load;
pub use seal_friction::SealFriction;
pub use system::{AccumulatorMode, Actuator, Outputs, State};
pub use valve::ServoValve;
