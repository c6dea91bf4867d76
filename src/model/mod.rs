//! The actuator's components, each with its own equations (paper Section II), and
//! [`system::Actuator`], which composes them into one hybrid ODE.

pub mod accumulator;
pub mod compressible;
pub mod cylinder;
pub mod load;
pub mod system;
pub mod valve;

pub use accumulator::Accumulator;
pub use cylinder::Cylinder;
pub use load::Load;
pub use system::{AccumulatorMode, Actuator, Outputs, State};
pub use valve::ServoValve;
