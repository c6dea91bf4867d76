//! Numerical integration: Hairer's adaptive Dormand-Prince 8(5,3) stepper DOP853 with its
//! 7th-order dense output (the paper model), the Dormand-Prince 5(4) stepper it replaced
//! (kept as an independent check), a stiffly stable Rosenbrock RODAS3 stepper (the
//! compressible model), and event location on the dense output by Brent's method.
//!
//! Why hand-written: the hybrid jump needs to stop exactly at a switch (the accumulator
//! starts or stops holding oil, the load separates, the stroke ends), change the
//! right-hand side there and restart, thousands of times per second in the optimiser.
//! That needs the step, its dense polynomial and the restart under our control, on a
//! fixed-size stack state with no allocation per step. See docs/physics.md, "Numerics".

pub mod control;
pub mod dop853;
pub mod dopri5;
pub mod events;
pub mod rosenbrock;
pub mod search;
pub mod stepper;
