//! The leg's settings: how the cylinder is mounted, and the controller's flight and
//! landing settings (SI units), with the defaults the node declares.

use serde::Serialize;

/// How the cylinder is mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    /// The paper's set-up: the load is pushed horizontally, no gravity, no flight.
    Horizontal,
    /// A hopping leg: gravity on the body, a ground contact, flight and landing.
    Vertical,
}

/// Settings of the leg and its controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct LegParams {
    pub orientation: Orientation,
    /// g (m/s^2), used when vertical.
    pub gravity: f64,
    /// Leg extension the controller sets during flight, ready to land (m).
    pub landing_extension: f64,
    /// |u| used to move the leg during flight (-).
    pub reposition_opening: f64,
    /// m_f: moving mass below the cylinder, piston + rod + foot (kg). Compressible model
    /// only: the paper-fidelity leg is massless.
    pub foot_mass: f64,
    /// K_x: gain of the flight position loop, u_cmd = K_x*(x_ref - x) limited to
    /// `reposition_opening` (1/m). Compressible model only: the paper-fidelity leg moves
    /// at full `reposition_opening` and stops dead.
    pub position_gain: f64,
    /// Rest rule of the vertical leg (m/s): a bounce (the valve closed or reversed, or on
    /// the top stop; the paper leg's open-valve creep is left alone) slower than this ends in contact,
    /// at rest (its kinetic energy booked as an impact loss), instead of a hop. Such a
    /// hop's flight, 2*v/g, and apex, v^2/(2*g), are below what a rigid ground and foot
    /// can stand for: at the default 0.05 m/s a 10 ms flight to 0.13 mm, less than a
    /// real foot pad's compliance, where the foot would not leave the ground. Without it
    /// a bouncing leg (the closed valve's gas spring) makes ever shorter micro-hops
    /// without end, as a ball does without a restitution threshold. 0 switches it off.
    pub rest_velocity: f64,
}

impl Default for LegParams {
    fn default() -> Self {
        LegParams {
            orientation: Orientation::Horizontal,
            gravity: 9.80665,
            landing_extension: 0.08,
            reposition_opening: 1.0,
            foot_mass: 0.5,
            position_gain: 200.0,
            rest_velocity: 0.05,
        }
    }
}
