//! The actuator's components, each in its own file with its equations: the servo valve
//! ([`valve`]), the gas accumulator ([`accumulator`]), the cylinder ([`cylinder`]) and the
//! load ([`load`]) of the paper's Section II, and beyond it the gas heat exchange
//! ([`gas_heat`]) and the seal friction ([`seal_friction`]). Two composed actuators put
//! them together: [`paper_actuator::PaperActuator`] at the paper's fidelity (incompressible
//! oil, one hybrid ODE) and [`compressible_actuator::CompressibleActuator`] with
//! compressible oil, entrained air, the spool, the inlet throttle and leakage.

pub mod accumulator;
pub mod compressible_actuator;
pub mod cylinder;
pub mod gas_heat;
pub mod load;
pub mod paper_actuator;
pub mod seal_friction;
pub mod valve;

/// Atmospheric pressure (Pa): model pressures are gauge; the entrained-air law
/// ([`compressible_actuator`]) and the gas's absolute pressure ([`gas_heat`]) add it.
pub const P_ATM: f64 = 101_325.0;

/// x^y for x > 0 as exp(y*ln x): within about |y*ln x| ulp of `powf` (below 1e-15 relative
/// for the gas and air laws' ratios), at about two thirds of its cost. The polytropes
/// (eq. 9, the entrained air's) are the models' most frequent transcendental calls.
#[inline]
pub fn pow_pos(x: f64, y: f64) -> f64 {
    (y * x.ln()).exp()
}
