//! The load: a mass pushed (not attached) by the massless piston, with viscous friction
//! (paper eq. 14).
//!
//! ```text
//!   F - f = m*d^2x_p/dt^2,  f = B*dx_p/dt              (eq. 14)
//! ```
//! The piston can push but not pull: when the net push F - f would turn negative, the
//! load separates and keeps its velocity (the takeoff velocity).

use crate::params::actuator::LoadParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// m (kg)
    pub mass: f64,
    /// B (N/(m/s))
    pub viscous_friction: f64,
    /// 1/m (1/kg): eq. 14's division as a product (it is on the right-hand side's
    /// critical path).
    inv_mass: f64,
}

impl From<&LoadParams> for Load {
    fn from(p: &LoadParams) -> Self {
        Load::new(p.mass, p.viscous_friction)
    }
}

impl Load {
    pub fn new(mass: f64, viscous_friction: f64) -> Self {
        Load {
            mass,
            viscous_friction,
            inv_mass: 1.0 / mass,
        }
    }

    /// f = B*v (N)
    #[inline]
    pub fn friction(&self, v: f64) -> f64 {
        self.viscous_friction * v
    }

    /// Net push on the load, F - f (N); the contact force of the massless piston.
    #[inline]
    pub fn net_push(&self, force: f64, v: f64) -> f64 {
        force - self.friction(v)
    }

    /// Acceleration while pushed (m/s^2), eq. 14.
    #[inline]
    pub fn acceleration(&self, force: f64, v: f64) -> f64 {
        self.net_push(force, v) * self.inv_mass
    }

    /// 0.5*m*v^2 (J)
    #[inline]
    pub fn kinetic_energy(&self, v: f64) -> f64 {
        0.5 * self.mass * v * v
    }
}
