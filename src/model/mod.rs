//! The actuator's components, each with its own equations (paper Section II; beyond it:
//! [`compressible`], [`gas_heat`], [`seal_friction`]), and [`system::Actuator`], which
//! composes them into one hybrid ODE.

pub mod accumulator;
pub mod compressible_actuator;
pub mod cylinder;
pub mod gas_heat;
pub mod load;
pub mod paper_actuator;
pub mod seal_friction;
pub mod valve;

/// Atmospheric pressure (Pa): model pressures are gauge; the entrained-air law
/// ([`compressible`]) and the gas's absolute pressure ([`gas_heat`]) add it.
pub const P_ATM: f64 = 101_325.0;

/// x^y for x > 0 as exp(y*ln x): within about |y*ln x| ulp of `powf` (below 1e-15 relative
/// for the gas and air laws' ratios), at about two thirds of its cost. The polytropes
/// (eq. 9, the entrained air's) are the models' most frequent transcendental calls.
#[inline]
pub fn pow_pos(x: f64, y: f64) -> f64 {
    (y * x.ln()).exp()
}
